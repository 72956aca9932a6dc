// The reference response of the digital controller's sampled linear loop and the fit of its
// reference feedforward (docs/MODEL.md §4.3, §5): r → x with the reference filter, by terms, and
// the least-squares fit of K_rv, K_ra, K_rj that makes r_x → x a pure delay over a band
// (FeedforwardFitBand, 1-100 Hz unless given).
// Host-side design maths (libm, Eigen fixed-size; nothing allocates).
#pragma once
#include <algorithm>
#include <array>
#include <cmath>
#include <complex>
#include <concepts>
#include <cstddef>
#include <limits>
#include <numbers>

#include <Eigen/Core>

#include <ehvalve/control/position_controller.hpp>
#include <ehvalve/control/reference_filter.hpp>
#include <ehvalve/design/digital_response.hpp>
#include <ehvalve/design/linear_valve.hpp>
#include <ehvalve/design/loop_check.hpp>
#include <ehvalve/design/small_matrix.hpp>
#include <ehvalve/numeric.hpp>
#include <ehvalve/status.hpp>

namespace ehvalve {

// The reference filter's response (trapezoidal rule: s = (2/T)(z - 1)/(z + 1), and the input
// stage).
template <std::floating_point S>
[[nodiscard]] std::complex<S> reference_filter_response(const ReferenceFilterParams<S>& f,
                                                        S frequency_hz, S tick_s) noexcept {
  const std::complex<S> z = std::polar(S(1), S(2) * std::numbers::pi_v<S> * frequency_hz * tick_s);
  const std::complex<S> s = S(2) / tick_s * (z - S(1)) / (z + S(1));
  const S w = f.angular_frequency_rad_per_s();
  const S g = f.input_gain(tick_s);  // the input stage r_s(k) = r_s(k-1) + g·(r(k) - r_s(k-1))
  return g * z / (z - (S(1) - g)) * w * w / (s * s + S(2) * f.damping_ratio * w * s + w * w);
}

// The linear closed loop from the reference filter's output r_x to the true spool position x(t_k),
// by terms: u/b enters as to_u·r_x with to_u = K_dr + K_rv·T·s_T + K_ra·T²·s_T² + K_rj·T³·j_T
// + k_p·shift (s_T the trapezoid's s, j_T the backward difference of r̈_x, shift the error's delay
// 1 - d·s_T + (d·s_T)²/2) and the integral as shift·r_x, so x = to_u·per_current +
// shift·per_integral.
template <std::floating_point S>
struct ReferenceResponseTerms {
  std::complex<S> per_current;   // x per unit of u/b (through b and the valve)
  std::complex<S> per_integral;  // x per unit of the integral's input
  std::complex<S> rate;          // T·s_T: ṙ_x·T per r_x
  std::complex<S> acceleration;  // T²·s_T²
  std::complex<S> jerk;          // T³·j_T
  std::complex<S> shift;         // the delayed reference the error compares x̂ with, per r_x
};

template <std::floating_point S, std::size_t Order, class... Blocks>
[[nodiscard]] ReferenceResponseTerms<S> reference_response_terms(
    const LinearValve<S>& v, const PositionControllerParams<S, Order, Blocks...>& p,
    const DesignMatrix<S>& loop, const SampledValve<S>& plant, S frequency_hz) {
  using C = std::complex<S>;
  using CV = DesignVector<C>;
  const int np = plant.states();
  const int n = int(loop.rows());
  const C z = std::polar(S(1), S(2) * std::numbers::pi_v<S> * frequency_hz * v.tick_s);
  const C st = S(2) / v.tick_s * (z - S(1)) / (z + S(1));
  const S t = v.tick_s, d = p.law.error_delay_s;
  CV to_current = CV::Zero(n), to_integral = CV::Zero(n);
  for (int k = 0; k < np; ++k) to_current(k) = plant.B(k) * p.law.length_to_current_a_per_m;
  to_integral(n - 1) = S(1);
  return {solve_resolvent(loop, z, to_current)(1),  // state 1 is x
          solve_resolvent(loop, z, to_integral)(1),
          t * st,
          t * t * st * st,
          t * t * st * st * (S(1) - S(1) / z),
          S(1) - d * st + S(0.5) * d * d * st * st};
}

// What docs/MODEL.md §5's small-signal frequency response measures: r → x with the reference
// filter.
template <std::floating_point S, std::size_t Order, class... Blocks>
[[nodiscard]] std::complex<S> reference_to_position_response(
    const LinearValve<S>& v, const PositionControllerParams<S, Order, Blocks...>& p, S frequency_hz,
    ProportionalSlope at = ProportionalSlope::outer) {
  const auto q =
      reference_response_terms(v, p, closed_loop_matrix(v, p, at), sample(v), frequency_hz);
  const auto& l = p.law;
  const std::complex<S> to_u = l.feedforward + l.reference_rate * q.rate +
                               l.reference_acceleration * q.acceleration +
                               l.reference_jerk * q.jerk + proportional_slope(p, at) * q.shift;
  return (to_u * q.per_current + q.shift * q.per_integral) *
         reference_filter_response(p.reference, frequency_hz, p.tick_s);
}

// The band and delay range of fit_reference_feedforward.
template <std::floating_point S>
struct FeedforwardFitBand {
  S min_frequency_hz = S(1);
  S max_frequency_hz = S(100);  // docs/MODEL.md §5's small-signal band
  S max_delay_s = S(2e-3);      // the delays tried, 0 to this in 5 µs steps
};

// What the fit found: the delay of the pure-delay target and the largest |r → x / (R_f·e^{-sτ_d})|
// error on the grid, in dB; validation is not ok (and the gains untouched) when the fit failed.
template <std::floating_point S>
struct FeedforwardFit {
  S delay_s = S(0);
  S max_error_db = S(0);
  Validation validation{};
};

// Fits K_rv, K_ra, K_rj of p (K_dr = 1 and the feedback fixed, so r_x → x is affine in them) by
// linear least squares over 40 log-spaced frequencies, real and imaginary parts stacked, so that
// r_x → x is e^{-j2πfτ_d}; τ_d is scanned and the best fit kept (one QR for all). It acts on
// the exact sampled loop of `v` (reference_response_terms), so the predictor's dynamics, the hold,
// the tick mean and the LVDT are in it, unlike in the reduced model of place_digital_gains.
template <std::floating_point S, std::size_t Order, class... Blocks>
FeedforwardFit<S> fit_reference_feedforward(const LinearValve<S>& v,
                                            PositionControllerParams<S, Order, Blocks...>& p,
                                            const FeedforwardFitBand<S>& band = {}) {
  using C = std::complex<S>;
  constexpr int points = 40;
  FeedforwardFit<S> out;
  if (v.tick_s < p.tick_s || v.tick_s > p.tick_s) {  // the sampled valve's hold is the loop's tick
    out.validation = reject(Status::out_of_range, "tick_s");
    return out;
  }
  if (!(band.min_frequency_hz > S(0) && band.max_frequency_hz > band.min_frequency_hz &&
        band.max_frequency_hz * v.tick_s < S(0.5) && band.max_delay_s >= S(0))) {
    out.validation = reject(Status::out_of_range, "band");
    return out;
  }
  const auto loop = closed_loop_matrix(v, p, ProportionalSlope::outer);
  const auto plant = sample(v);
  const S kp = proportional_slope(p, ProportionalSlope::outer);
  // Columns scaled to comparable size (T·s_T is ~ωT, its powers spread by orders of magnitude).
  const S w_max = S(2) * std::numbers::pi_v<S> * band.max_frequency_hz * v.tick_s;
  const S scale[3] = {S(1) / w_max, S(1) / (w_max * w_max), S(1) / (w_max * w_max * w_max)};
  Eigen::Matrix<S, 2 * points, 3> a;
  std::array<C, points> fixed{};
  std::array<S, points> omega{};
  for (int k = 0; k < points; ++k) {
    const S f = band.min_frequency_hz *
                std::pow(band.max_frequency_hz / band.min_frequency_hz, S(k) / S(points - 1));
    const auto q = reference_response_terms(v, p, loop, plant, f);
    const C cols[3] = {q.rate * q.per_current, q.acceleration * q.per_current,
                       q.jerk * q.per_current};
    for (int j = 0; j < 3; ++j) {
      a(2 * k, j) = cols[j].real() * scale[j];
      a(2 * k + 1, j) = cols[j].imag() * scale[j];
    }
    fixed[std::size_t(k)] =
        (p.law.feedforward + kp * q.shift) * q.per_current + q.shift * q.per_integral;
    omega[std::size_t(k)] = S(2) * std::numbers::pi_v<S> * f;
  }
  // a = Q·R by modified Gram-Schmidt (3 columns; no Eigen decomposition, so nothing allocates
  // on a target that designs at start-up); then each delay's fit is R⁻¹·Qᵀ·y.
  Eigen::Matrix<S, 2 * points, 3> q = a;
  Eigen::Matrix<S, 3, 3> upper = Eigen::Matrix<S, 3, 3>::Zero();
  for (int j = 0; j < 3; ++j) {
    for (int i = 0; i < j; ++i) {
      upper(i, j) = q.col(i).dot(q.col(j));
      q.col(j) -= upper(i, j) * q.col(i);
    }
    upper(j, j) = q.col(j).norm();
    if (!(upper(j, j) > S(1e-6) * a.col(j).norm())) {  // dependent columns: no unique fit
      out.validation = reject(Status::unstable, "feedforward");
      return out;
    }
    q.col(j) /= upper(j, j);
  }
  Eigen::Matrix<S, 2 * points, 1> y;
  Eigen::Matrix<S, 3, 1> best = Eigen::Matrix<S, 3, 1>::Zero();
  S best_residual = std::numeric_limits<S>::infinity();
  const int delays = int(band.max_delay_s / S(5e-6));
  for (int i = 0; i <= delays; ++i) {
    const S tau = S(i) * S(5e-6);
    for (int k = 0; k < points; ++k) {
      const C r = std::polar(S(1), -omega[std::size_t(k)] * tau) - fixed[std::size_t(k)];
      y(2 * k) = r.real();
      y(2 * k + 1) = r.imag();
    }
    Eigen::Matrix<S, 3, 1> c = q.transpose() * y;
    for (int row = 2; row >= 0; --row) {
      for (int col = row + 1; col < 3; ++col) c(row) -= upper(row, col) * c(col);
      c(row) /= upper(row, row);
    }
    const S residual = (a * c - y).squaredNorm();
    if (residual < best_residual) {
      best_residual = residual;
      best = c;
      out.delay_s = tau;
    }
  }
  const S rate = best(0) * scale[0], acceleration = best(1) * scale[1], jerk = best(2) * scale[2];
  if (!(is_finite(rate) && is_finite(acceleration) && is_finite(jerk))) {
    out.validation = reject(Status::not_finite, "feedforward");
    return out;
  }
  p.law.reference_rate = rate;
  p.law.reference_acceleration = acceleration;
  p.law.reference_jerk = jerk;
  S worst = S(0);
  for (int k = 0; k < points; ++k) {
    const C fit = fixed[std::size_t(k)] + C(a(2 * k, 0), a(2 * k + 1, 0)) * best(0) +
                  C(a(2 * k, 1), a(2 * k + 1, 1)) * best(1) +
                  C(a(2 * k, 2), a(2 * k + 1, 2)) * best(2);
    worst = std::max(worst, std::abs(S(20) * std::log10(std::abs(fit))));
  }
  out.max_error_db = worst;
  return out;
}

}  // namespace ehvalve
