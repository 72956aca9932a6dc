// The digital controller's linearised feedback transfer function K(z) (Fig. 6, docs/MODEL.md §4.4):
// from the measured position in volts to the current reference, built from the predictor's
// responses V_px, V_pv, V_pa (eq. 23) and the law's gains (eq. 31). Host-side design maths.
#pragma once
#include <cmath>
#include <complex>
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <numbers>

#include <ehvalve/control/position_controller.hpp>
#include <ehvalve/design/predictor_response.hpp>
#include <ehvalve/plant/valve_params.hpp>

namespace ehvalve {

// Where K_dp is linearised: its outer slope (docs/MODEL.md §4.4's default) or its inner one at e =
// 0.
enum class ProportionalSlope : std::uint8_t { outer, inner };

// The slope of the law's K_dp (after the dead-band policy's reshaping at the input stage's K_s),
// V/V.
template <std::floating_point S, std::size_t Order, class DeadBand, class... Compensations>
[[nodiscard]] constexpr S proportional_slope(
    const PositionControllerParams<S, Order, DeadBand, Compensations...>& p,
    ProportionalSlope at = ProportionalSlope::outer) noexcept {
  const auto& law = p.law;
  const auto kp = DeadBand::proportional_gain(
      law.dead_band, law.proportional, law.length_to_current_a_per_m, p.input.sensor_gain_v_per_m);
  return at == ProportionalSlope::outer ? kp.outer_slope : kp.inner_slope;
}

// K(z) = -dI_ref/dV_m, A/V, at z = e^(j2πfT) with δ = z - 1 (the minus sign makes the loop
// I_ref = -K·V_m a negative feedback):
//   K = (b/K_s_in)·[(k_p + K_di/δ)·V_px + K_dv·V_pv + K_da·V_pa]
// K_s_in the input stage's gain, k_p the K_dp slope (outer by default). The dead-band and
// friction compensation and the clamp are left out (a linearisation about a sliding motion).
template <std::floating_point S, std::size_t Order, class... Blocks>
[[nodiscard]] std::complex<S> digital_feedback_response(
    const PositionControllerParams<S, Order, Blocks...>& p, S frequency_hz,
    ProportionalSlope at = ProportionalSlope::outer) noexcept {
  const auto v = predictor_response(p.predictor, frequency_hz, p.tick_s);
  const std::complex<S> delta = delta_at(frequency_hz, p.tick_s);
  const S kp = proportional_slope(p, at);
  const std::complex<S> k = (kp + p.law.integral / delta) * v.position + p.law.rate * v.rate +
                            p.law.acceleration * v.acceleration;
  return p.law.length_to_current_a_per_m / p.input.sensor_gain_v_per_m * k;
}

// What white LVDT noise puts on I_ref through K(z) (the design's noise-to-current gain): the noise
// is input-referred, one-sided density A_n (m/√Hz), passes the LVDT's first-order lag (f_s) and the
// tick mean (sinc(fT), every alias folded onto [0, 1/(2T)]) and the input stage's K_s. The drive's
// ADC step q on the tick mean adds white noise of q²/12 per tick (the signal busy over many
// steps). `rms_a` is the whole RMS current; `chatter_rms_a` what remains of it after subtracting
// the centred mean of `window_ticks` ticks (the chatter figure of sim/current_metrics.hpp, 10
// ticks = 1 ms).
template <std::floating_point S>
struct NoiseCurrent {
  S rms_a;
  S chatter_rms_a;
};

template <std::floating_point S, std::size_t Order, class... Blocks>
[[nodiscard]] NoiseCurrent<S> noise_to_current(
    const PositionControllerParams<S, Order, Blocks...>& p, S noise_density_m_per_sqrt_hz,
    S sensor_bandwidth_hz, unsigned window_ticks = 10, S resolution_v = S(0)) noexcept {
  const S t = p.tick_s;
  const S rounding_v2_per_hz = resolution_v * resolution_v * t / S(6);  // q²/12 over 1/(2T)
  const S nyquist = S(0.5) / t;
  const S density_v = noise_density_m_per_sqrt_hz * p.input.sensor_gain_v_per_m;
  constexpr int points = 1000, images = 12;
  const S df = nyquist / S(points);
  S total = S(0), chatter = S(0);
  for (int k = 0; k < points; ++k) {
    const S f = (S(k) + S(0.5)) * df;  // midpoints: never 0 (the integral's pole) nor Nyquist
    S folded = S(0);
    for (int m = -images; m <= images; ++m) {
      const S fa = std::abs(f + S(m) / t);
      const S x = std::numbers::pi_v<S> * fa * t;
      const S sinc = std::sin(x) / x;
      const S lag = fa / sensor_bandwidth_hz;
      folded += density_v * density_v * sinc * sinc / (S(1) + lag * lag);
    }
    const S power = std::norm(digital_feedback_response(p, f)) * (folded + rounding_v2_per_hz) * df;
    // 1 - (centred mean over the window): the mean of z^j, j = -window/2 … window/2 - 1.
    std::complex<S> mean(S(0), S(0));
    const int half = static_cast<int>(window_ticks / 2);
    for (int j = -half; j < static_cast<int>(window_ticks) - half; ++j)
      mean += std::polar(S(1), S(2) * std::numbers::pi_v<S> * f * t * S(j));
    mean /= static_cast<S>(window_ticks);
    total += power;
    chatter += std::norm(S(1) - mean) * power;
  }
  return {std::sqrt(total), std::sqrt(chatter)};
}

// The same for a valve's sensor as the drive reads it: its LVDT's noise density and lag, and the
// drive's ADC step.
template <std::floating_point S, std::size_t Order, class... Blocks>
[[nodiscard]] NoiseCurrent<S> noise_to_current(
    const PositionControllerParams<S, Order, Blocks...>& p, const SensorParams<S>& sensor,
    unsigned window_ticks = 10) noexcept {
  return noise_to_current(p, sensor.noise_density_m_per_sqrt_hz, sensor.bandwidth_hz, window_ticks,
                          sensor.resolution_v);
}

}  // namespace ehvalve
