// The check of the full sampled linear loop of the digital controller (docs/MODEL.md §4.3):
// check_digital_loop() closes the exact sampled valve (design/linear_valve.hpp: current delay,
// lag, spool, LVDT, tick mean) with the predictor and the law and reports the spectral radius and
// the gain and phase margins. Host-side design maths (libm, Eigen fixed-size).
#pragma once
#include <algorithm>
#include <cmath>
#include <complex>
#include <concepts>
#include <cstddef>
#include <limits>
#include <numbers>

#include <Eigen/Core>

#include <ehvalve/control/position_controller.hpp>
#include <ehvalve/design/digital_response.hpp>
#include <ehvalve/design/linear_valve.hpp>
#include <ehvalve/design/predictor_response.hpp>
#include <ehvalve/design/small_matrix.hpp>

namespace ehvalve {

template <std::floating_point S>
struct LoopCheck {
  S spectral_radius;  // the largest |eigenvalue| of the closed loop (< 1: stable; inf if unsolved)
  S gain_margin_db;   // at the worst phase crossover (inf when there is none)
  S gain_margin_frequency_hz;
  S phase_margin_deg;  // at the worst gain crossover
  S crossover_frequency_hz;
  [[nodiscard]] bool stable() const noexcept { return spectral_radius < S(1); }
};

// The closed loop's state matrix: sampled valve (ξ, y in volts), predictor (s) and integral x_i,
// with u = -b·[k_p·x̂ + K_dv·v̂ + K_da·â - K_di·x_i] (the reference set to zero).
template <std::floating_point S, std::size_t Order, class... Blocks>
[[nodiscard]] DesignMatrix<S> closed_loop_matrix(
    const LinearValve<S>& v, const PositionControllerParams<S, Order, Blocks...>& p,
    ProportionalSlope at = ProportionalSlope::outer) {
  static_assert(SampledValve<S>::max_states + int(Order) + 1 <= design_capacity,
                "the closed loop must fit a DesignMatrix");
  using M = DesignMatrix<S>;
  const auto plant = sample(v);
  const auto pred = predictor_state_space(p.predictor);
  const int np = plant.states();
  const int nq = int(Order);
  const int n = np + nq + 1;
  const S b = p.law.length_to_current_a_per_m;
  const S kin = S(1) / p.input.sensor_gain_v_per_m;
  // u = F·[x̂ v̂ â]ᵀ + b·K_di·x_i, [x̂ v̂ â] = C s + D·kin·y.
  Eigen::Matrix<S, 1, 3> f;
  f << -b * proportional_slope(p, at), -b * p.law.rate, -b * p.law.acceleration;
  const DesignRow<S> u_plant = (f * pred.D) * kin * plant.C;
  const Eigen::Matrix<S, 1, int(Order)> u_pred = f * pred.C;
  const S u_int = b * p.law.integral;
  M a = M::Zero(n, n);
  a.topLeftCorner(np, np) = plant.A + plant.B * u_plant;
  a.block(0, np, np, nq) = plant.B * u_pred;
  a.block(0, np + nq, np, 1) = plant.B * u_int;
  a.block(np, 0, nq, np) = pred.L * kin * plant.C;
  a.block(np, np, nq, nq) = pred.A;
  // x_i ← x_i - x̂ (r = 0), x̂ = C_0 s + D_0·kin·y.
  a.block(np + nq, 0, 1, np) = -pred.D(0) * kin * plant.C;
  a.block(np + nq, np, 1, nq) = -pred.C.row(0);
  a(np + nq, np + nq) = S(1);
  return a;
}

// Spectral radius of the closed loop and the margins of L(z) = K(z)·P(z) over a log grid from
// 0.5 Hz to just below Nyquist (K from digital_response.hpp, P the exact sampled valve).
template <std::floating_point S, std::size_t Order, class... Blocks>
[[nodiscard]] LoopCheck<S> check_digital_loop(
    const LinearValve<S>& v, const PositionControllerParams<S, Order, Blocks...>& p,
    ProportionalSlope at = ProportionalSlope::outer) {
  const auto poles = eigenvalues(closed_loop_matrix(v, p, at));
  // Unsolved, or a sampled valve at another tick than the loop's: reported unstable.
  const bool same_tick = !(v.tick_s < p.tick_s || v.tick_s > p.tick_s);
  S radius = poles.validation && same_tick ? S(0) : std::numeric_limits<S>::infinity();
  for (const auto& z : poles.values) radius = std::max(radius, std::abs(z));

  const auto plant = sample(v);
  const S f_max = S(0.5) / v.tick_s;
  constexpr int points = 4000;
  const S f_lo = S(0.5), f_hi = S(0.999) * f_max;
  LoopCheck<S> out{radius, std::numeric_limits<S>::infinity(), S(0),
                   std::numeric_limits<S>::infinity(), S(0)};
  std::complex<S> prev{};
  S prev_f = S(0);
  for (int i = 0; i <= points; ++i) {
    const S f = f_lo * std::pow(f_hi / f_lo, S(i) / S(points));
    const std::complex<S> l =
        digital_feedback_response(p, f, at) * sampled_response(plant, f, v.tick_s);
    if (!is_finite(l.real()) || !is_finite(l.imag())) {
      // A degenerate model (a lag of 1e-300 s) has no frequency response: no verdict, unstable.
      out.spectral_radius = std::numeric_limits<S>::infinity();
      return out;
    }
    if (i > 0) {
      const S m0 = std::abs(prev), m1 = std::abs(l);
      if ((m0 - S(1)) * (m1 - S(1)) <= S(0)) {  // gain crossover
        const S pm = S(180) + std::arg(l) * S(180) / std::numbers::pi_v<S>;
        const S pm_wrapped = std::remainder(pm, S(360));
        if (std::abs(pm_wrapped) < std::abs(out.phase_margin_deg)) {
          out.phase_margin_deg = pm_wrapped;
          out.crossover_frequency_hz = f;
        }
      }
      // Phase crossover: L crosses the negative real axis.
      if (prev.imag() * l.imag() <= S(0) && (prev.real() + l.real()) < S(0)) {
        const S gm = -S(20) * std::log10(S(0.5) * (m0 + m1));
        if (gm < out.gain_margin_db) {
          out.gain_margin_db = gm;
          out.gain_margin_frequency_hz = S(0.5) * (prev_f + f);
        }
      }
    }
    prev = l;
    prev_f = f;
  }
  return out;
}

}  // namespace ehvalve
