// LVDT position sensor (eq. 7, docs/MODEL.md §2.4): tau_s*dx_s/dt = -x_s + K_s*(1 + dK_s)*x + e_s,
// V_m = sat(x_s + b_0, ±V_m,max), e_s = white noise + sum_k E_k*sin(2 pi k f_s t + phi_k).
#pragma once
#include <algorithm>
#include <array>
#include <cmath>
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <numbers>

#include <ehvalve/plant/first_order_lag.hpp>
#include <ehvalve/plant/noise.hpp>
#include <ehvalve/plant/valve_params.hpp>

namespace ehvalve {

// As eq. 7 says, the noise and the ripple enter before the 500 Hz output filter (exact, with the
// input held over each step), so the ripple reaches V_m attenuated by the filter. The white noise
// has the one-sided density A_n*K_s: per step sigma = A_n*K_s*sqrt(1/(2h)). The ripple phases are
// drawn from the seed; the carrier is a unit phasor rotated each step (no sin in the step) and
// renormalised to first order, the harmonics are its powers.
template <std::floating_point S>
class Lvdt {
 public:
  static constexpr std::size_t harmonics = SensorParams<S>::ripple_harmonics;

  Lvdt(const SensorParams<S>& params, S step_s, std::uint64_t seed) noexcept
      : gain_v_per_m_(params.gain_v_per_m * (S(1) + params.gain_error)),
        bias_v_(params.bias_v),
        saturation_v_(params.saturation_v),
        noise_sigma_v_(params.noise_density_m_per_sqrt_hz * params.gain_v_per_m *
                       std::sqrt(S(1) / (S(2) * step_s))),
        filter_(S(1) / (S(2) * std::numbers::pi_v<S> * params.bandwidth_hz), step_s),
        noise_(seed) {
    const S increment = S(2) * std::numbers::pi_v<S> * params.excitation_frequency_hz * step_s;
    rotation_cos_ = std::cos(increment);
    rotation_sin_ = std::sin(increment);
    for (std::size_t k = 0; k < harmonics; ++k) {
      const S phase = S(2) * std::numbers::pi_v<S> * noise_.uniform();
      ripple_sin_weight_v_[k] = params.ripple_amplitude_v[k] * std::cos(phase);
      ripple_cos_weight_v_[k] = params.ripple_amplitude_v[k] * std::sin(phase);
      has_ripple_ = has_ripple_ || params.ripple_amplitude_v[k] > S(0);
    }
    reset(S(0));
  }

  // One plant step with the position `position_m` held over it; returns V_m at its end.
  S step(S position_m) noexcept {
    S input_v = gain_v_per_m_ * position_m;
    if (noise_sigma_v_ > S(0)) input_v += noise_sigma_v_ * noise_.gaussian();
    if (has_ripple_) input_v += ripple_v();
    output_v_ = std::clamp(filter_.step(input_v) + bias_v_, -saturation_v_, saturation_v_);
    return output_v_;
  }

  // Steady state at `position_m` (the filter settled, the ripple's clock kept).
  void reset(S position_m) noexcept {
    filter_.reset(gain_v_per_m_ * position_m);
    output_v_ = std::clamp(filter_.output() + bias_v_, -saturation_v_, saturation_v_);
  }

  [[nodiscard]] constexpr S output_v() const noexcept { return output_v_; }
  // The true gain K_s*(1 + dK_s), V/m, and the filter's discrete gain 1 - e^{-h/tau_s}.
  [[nodiscard]] constexpr S gain_v_per_m() const noexcept { return gain_v_per_m_; }
  [[nodiscard]] constexpr S filter_gain() const noexcept { return filter_.gain(); }

 private:
  // The ripple at the present sample, then the carrier phasor advanced by one step.
  S ripple_v() noexcept {
    S ripple = S(0);
    S power_cos = carrier_cos_, power_sin = carrier_sin_;
    for (std::size_t k = 0; k < harmonics; ++k) {
      ripple += ripple_sin_weight_v_[k] * power_sin + ripple_cos_weight_v_[k] * power_cos;
      const S next_cos = power_cos * carrier_cos_ - power_sin * carrier_sin_;
      power_sin = power_sin * carrier_cos_ + power_cos * carrier_sin_;
      power_cos = next_cos;
    }
    const S c = carrier_cos_ * rotation_cos_ - carrier_sin_ * rotation_sin_;
    const S s = carrier_sin_ * rotation_cos_ + carrier_cos_ * rotation_sin_;
    const S renormalise = S(1.5) - S(0.5) * (c * c + s * s);  // ~1/|z|, keeps |z| = 1 for ever
    carrier_cos_ = c * renormalise;
    carrier_sin_ = s * renormalise;
    return ripple;
  }

  S gain_v_per_m_;
  S bias_v_;
  S saturation_v_;
  S noise_sigma_v_;
  FirstOrderLag<S> filter_;
  Noise<S> noise_;
  S rotation_cos_ = S(1), rotation_sin_ = S(0);
  S carrier_cos_ = S(1), carrier_sin_ = S(0);
  std::array<S, harmonics> ripple_sin_weight_v_{};
  std::array<S, harmonics> ripple_cos_weight_v_{};
  bool has_ripple_ = false;
  S output_v_ = S(0);
};

}  // namespace ehvalve
