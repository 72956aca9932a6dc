// The reference response of the digital controller's sampled linear loop and the fit of its
// reference feedforward (docs/MODEL.md §4.3, §5): r → x with the reference filter, by terms, and
// the least-squares fit of K_rv, K_ra, K_rj that makes r_x → x a pure delay over a band
// (FeedforwardFitBand, 1-100 Hz unless given), optionally with the coil's back-EMF as the
// regulated coil passes it to the spool (BackEmfLoad).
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

#include <ehvalve/control/current_regulator.hpp>
#include <ehvalve/control/position_controller.hpp>
#include <ehvalve/control/reference_filter.hpp>
#include <ehvalve/design/digital_response.hpp>
#include <ehvalve/design/linear_valve.hpp>
#include <ehvalve/design/loop_check.hpp>
#include <ehvalve/design/small_matrix.hpp>
#include <ehvalve/numeric.hpp>
#include <ehvalve/plant/valve_params.hpp>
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

// The coil's back-EMF as the position loop sees it through the regulated coil (docs/MODEL.md
// §2.1, §4.3). The coil's voltage φ·ẋ is a disturbance the current regulator rejects only in
// part, so the current falls by H_d(s)·φ·ẋ and, through the magnetic lag, the spool feels the
// force -Z(s)·x with Z(s) = φ²·s·H_d(s)/(1 + s·τ_a). In continuous form, with the loop's
// proportional gain K_p (R_l = R̂ + K_p), the embedded model's disturbance estimate a first-order
// low-pass at ω_d, or the PI's integral K_I per PWM period T_p (k_I = K_I/T_p):
//   H_d(s) = s / ((s + ω_d)·(L̂·s + R_l) + k_I)
// (embedded model: k_I = 0; PI: ω_d = 0). The regulator is given no velocity (its own
// back-EMF compensation is off by default), and the ideal inner loop (eq. 1) has no coil: Z = 0.
// The linear valve of linearise() leaves it out; the fit takes it in through loaded_valve(), a
// valve whose spring and damping carry Re Z and Im Z/ω at one frequency.
template <std::floating_point S>
struct BackEmfLoad {
  S force_squared_n_per_a_v_s_per_m = S(0);  // φ·φ: the force per current times the back-EMF
  S lag_time_constant_s = S(0);              // τ_a
  S inductance_h = S(0);                     // L̂
  S loop_resistance_ohm = S(0);              // R_l = R̂ + K_p
  S disturbance_bandwidth_rad_per_s = S(0);  // ω_d (embedded model), 0 for the PI
  S integral_ohm_per_s = S(0);               // k_I (PI), 0 for the embedded model

  [[nodiscard]] constexpr bool none() const noexcept {
    return !(force_squared_n_per_a_v_s_per_m > S(0));
  }
  // Z(j2πf), the force per unit of x (N/m, complex).
  [[nodiscard]] std::complex<S> stiffness(S frequency_hz) const noexcept {
    const std::complex<S> s(S(0), S(2) * std::numbers::pi_v<S> * frequency_hz);
    const std::complex<S> hd =
        s / ((s + disturbance_bandwidth_rad_per_s) * (inductance_h * s + loop_resistance_ohm) +
             integral_ohm_per_s);
    return force_squared_n_per_a_v_s_per_m * s * hd / (S(1) + s * lag_time_constant_s);
  }
};

// The back-EMF load of a valve from what the drive knows: φ, τ_a and the regulator's R̂, L̂ and
// design (none for the ideal inner loop).
template <std::floating_point S>
[[nodiscard]] BackEmfLoad<S> back_emf_load(const ValveParams<S>& valve) noexcept {
  BackEmfLoad<S> e;
  if (valve.inner_loop != InnerLoop::regulated_coil) return e;
  const auto d = design_current_regulator(valve.regulator);
  const S phi = valve.spool.force_per_current_n_per_a;
  e.force_squared_n_per_a_v_s_per_m = phi * phi;
  e.lag_time_constant_s = valve.hysteresis.lag_time_constant_s;
  e.inductance_h = valve.regulator.inductance_h;
  e.loop_resistance_ohm = valve.regulator.resistance_ohm + d.proportional_v_per_a;
  if (valve.regulator.law == CurrentRegulatorLaw::embedded_model)
    e.disturbance_bandwidth_rad_per_s =
        S(2) * std::numbers::pi_v<S> * valve.regulator.disturbance_bandwidth_hz;
  else
    e.integral_ohm_per_s = d.integral_v_per_a / d.period_s;
  return e;
}

// The linear valve with the back-EMF's force at one frequency folded into its spring and damping
// (exact at that frequency: K + Re Z, β + Im Z/ω).
template <std::floating_point S>
[[nodiscard]] LinearValve<S> loaded_valve(LinearValve<S> v, const BackEmfLoad<S>& e,
                                          S frequency_hz) noexcept {
  if (e.none() || !(frequency_hz > S(0))) return v;
  const std::complex<S> z = e.stiffness(frequency_hz);
  v.stiffness_n_per_m += z.real();
  v.damping_n_s_per_m += z.imag() / (S(2) * std::numbers::pi_v<S> * frequency_hz);
  return v;
}

// The linear closed loop from the reference filter's output r_x to the true spool position x(t_k),
// by terms: u/b enters as to_u·r_x with to_u = K_dr + K_rv·T·s_T + K_ra·T²·s_T² + K_rj·T³·j_T
// + k_p·shift (s_T the trapezoid's s, j_T the backward difference of r̈_x with the filter's jerk
// lead 1 + (t_j/T)(1 - z⁻¹), its bound left out as a small signal never reaches it, shift the
// error's delay 1 - d·s_T + (d·s_T)²/2) and the integral as shift·r_x, so x = to_u·per_current +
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
          t * t * st * st * (S(1) - S(1) / z) *
              (S(1) + p.reference.jerk_lead_s / t * (S(1) - S(1) / z)),
          S(1) - d * st + S(0.5) * d * d * st * st};
}

// What docs/MODEL.md §5's small-signal frequency response measures: r → x with the reference
// filter (and the back-EMF's load when given).
template <std::floating_point S, std::size_t Order, class... Blocks>
[[nodiscard]] std::complex<S> reference_to_position_response(
    const LinearValve<S>& valve, const PositionControllerParams<S, Order, Blocks...>& p,
    S frequency_hz, ProportionalSlope at = ProportionalSlope::outer,
    const BackEmfLoad<S>& emf = {}) {
  const auto v = loaded_valve(valve, emf, frequency_hz);
  const auto q =
      reference_response_terms(v, p, closed_loop_matrix(v, p, at), sample(v), frequency_hz);
  const auto& l = p.law;
  const std::complex<S> to_u = l.feedforward + l.reference_rate * q.rate +
                               l.reference_acceleration * q.acceleration +
                               l.reference_jerk * q.jerk + proportional_slope(p, at) * q.shift;
  return (to_u * q.per_current + q.shift * q.per_integral) *
         reference_filter_response(p.reference, frequency_hz, p.tick_s);
}

// The band and delay range of fit_reference_feedforward, and what it fits (docs/MODEL.md §4.3):
// - full_weight_max_hz, upper_weight: frequencies above the first count with the second in the
//   least squares (1: all alike), so that a wide band can be fitted with its low part first;
// - through_filter: the target is r → x = e^{-j2πfτ_d} (the reference filter's own response in
//   it) instead of r_x → x;
// - jerk_lead: a fourth term, the jerk's own difference T⁴·j_T·(1 - z⁻¹), fitted with the other
//   three and set as the reference filter's jerk_lead_s = T·K_r4/K_rj, so that the law's one jerk
//   gain carries it; lead_only fits that term alone, K_rv, K_ra, K_rj kept as p has them (a second
//   stage after a fit of the three: the lead, bounded by the filter's max_jerk_lead_m_per_s3,
//   then acts on small signals only, and a triangle's corner sees the three).
template <std::floating_point S>
struct FeedforwardFitBand {
  S min_frequency_hz = S(1);
  S max_frequency_hz = S(100);  // docs/MODEL.md §5's small-signal band
  S max_delay_s = S(2e-3);      // the delays tried, 0 to this in 5 µs steps
  S full_weight_max_hz = S(100);
  S upper_weight = S(1);
  bool through_filter = false;
  bool jerk_lead = false;
  bool lead_only = false;
};

// What the fit found: the delay of the pure-delay target and the largest |r → x / (R_f·e^{-sτ_d})|
// error on the grid (through_filter: |r → x / e^{-sτ_d}|), in dB; validation is not ok (and the
// gains untouched) when the fit failed.
template <std::floating_point S>
struct FeedforwardFit {
  S delay_s = S(0);
  S max_error_db = S(0);
  Validation validation{};
};

// Fits K_rv, K_ra, K_rj of p (K_dr = 1 and the feedback fixed, so r_x → x is affine in them) by
// linear least squares over 40 log-spaced frequencies, real and imaginary parts stacked, so that
// r_x → x is e^{-j2πfτ_d}; τ_d is scanned and the best fit kept (one QR for all); the band's
// options weight it, take the filter in or fit the jerk lead (FeedforwardFitBand). It acts on
// the exact sampled loop of `v` (reference_response_terms), so the predictor's dynamics, the hold,
// the tick mean and the LVDT are in it, unlike in the reduced model of place_digital_gains; with
// `emf` the loop at each frequency is that of loaded_valve(v, emf, f).
template <std::floating_point S, std::size_t Order, class... Blocks>
FeedforwardFit<S> fit_reference_feedforward(const LinearValve<S>& v,
                                            PositionControllerParams<S, Order, Blocks...>& p,
                                            const FeedforwardFitBand<S>& band = {},
                                            const BackEmfLoad<S>& emf = {}) {
  using C = std::complex<S>;
  constexpr int points = 40;
  FeedforwardFit<S> out;
  if (v.tick_s < p.tick_s || v.tick_s > p.tick_s) {  // the sampled valve's hold is the loop's tick
    out.validation = reject(Status::out_of_range, "tick_s");
    return out;
  }
  if (!(band.min_frequency_hz > S(0) && band.max_frequency_hz > band.min_frequency_hz &&
        band.max_frequency_hz * v.tick_s < S(0.5) && band.max_delay_s >= S(0) &&
        band.upper_weight > S(0) && is_finite(band.upper_weight) &&
        !(band.full_weight_max_hz < S(0)))) {
    out.validation = reject(Status::out_of_range, "band");
    return out;
  }
  // With a jerk lead to fit, the terms are those of the plain jerk, and the fourth column is its
  // difference.
  auto base = p;
  if (band.jerk_lead) base.reference.jerk_lead_s = S(0);
  const int nc = band.jerk_lead ? (band.lead_only ? 1 : 4) : 3;
  const int first = band.jerk_lead && band.lead_only ? 3 : 0;  // the first fitted column
  const auto loop = closed_loop_matrix(v, base, ProportionalSlope::outer);
  const auto plant = sample(v);
  const S kp = proportional_slope(base, ProportionalSlope::outer);
  // Columns scaled to comparable size (T·s_T is ~ωT, its powers spread by orders of magnitude).
  const S w_max = S(2) * std::numbers::pi_v<S> * band.max_frequency_hz * v.tick_s;
  const S scale[4] = {S(1) / w_max, S(1) / (w_max * w_max), S(1) / (w_max * w_max * w_max),
                      S(1) / (w_max * w_max * w_max * w_max)};
  Eigen::Matrix<S, 2 * points, 4> a = Eigen::Matrix<S, 2 * points, 4>::Zero();
  std::array<C, points> fixed{};
  std::array<S, points> omega{};
  std::array<S, points> weight{};
  for (int k = 0; k < points; ++k) {
    const S f = band.min_frequency_hz *
                std::pow(band.max_frequency_hz / band.min_frequency_hz, S(k) / S(points - 1));
    const auto q = [&] {
      if (emf.none()) return reference_response_terms(v, base, loop, plant, f);
      const auto vf = loaded_valve(v, emf, f);
      return reference_response_terms(
          vf, base, closed_loop_matrix(vf, base, ProportionalSlope::outer), sample(vf), f);
    }();
    const S wk = f > band.full_weight_max_hz ? band.upper_weight : S(1);
    const C rf =
        band.through_filter ? reference_filter_response(base.reference, f, p.tick_s) : C(1);
    const C zk = std::polar(S(1), S(2) * std::numbers::pi_v<S> * f * v.tick_s);
    const C m = q.per_current * rf * wk;
    const C cols[4] = {q.rate * m, q.acceleration * m, q.jerk * m, q.jerk * (S(1) - S(1) / zk) * m};
    for (int j = 0; j < nc; ++j) {
      a(2 * k, j) = cols[first + j].real() * scale[first + j];
      a(2 * k + 1, j) = cols[first + j].imag() * scale[first + j];
    }
    fixed[std::size_t(k)] =
        ((p.law.feedforward + kp * q.shift) * q.per_current + q.shift * q.per_integral) * rf * wk;
    if (first == 3)
      fixed[std::size_t(k)] += p.law.reference_rate * cols[0] +
                               p.law.reference_acceleration * cols[1] +
                               p.law.reference_jerk * cols[2];
    weight[std::size_t(k)] = wk;
    omega[std::size_t(k)] = S(2) * std::numbers::pi_v<S> * f;
  }
  // a = Q·R by modified Gram-Schmidt (3 or 4 columns; no Eigen decomposition, so nothing
  // allocates on a target that designs at start-up); then each delay's fit is R⁻¹·Qᵀ·y.
  Eigen::Matrix<S, 2 * points, 4> q = a;
  Eigen::Matrix<S, 4, 4> upper = Eigen::Matrix<S, 4, 4>::Identity();
  for (int j = 0; j < nc; ++j) {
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
  Eigen::Matrix<S, 4, 1> best = Eigen::Matrix<S, 4, 1>::Zero();
  S best_residual = std::numeric_limits<S>::infinity();
  const int delays = int(band.max_delay_s / S(5e-6));
  for (int i = 0; i <= delays; ++i) {
    const S tau = S(i) * S(5e-6);
    for (int k = 0; k < points; ++k) {
      const C r =
          std::polar(weight[std::size_t(k)], -omega[std::size_t(k)] * tau) - fixed[std::size_t(k)];
      y(2 * k) = r.real();
      y(2 * k + 1) = r.imag();
    }
    Eigen::Matrix<S, 4, 1> c = q.transpose() * y;
    for (int row = nc; row < 4; ++row) c(row) = S(0);
    for (int row = nc - 1; row >= 0; --row) {
      for (int col = row + 1; col < nc; ++col) c(row) -= upper(row, col) * c(col);
      c(row) /= upper(row, row);
    }
    const S residual = (a * c - y).squaredNorm();
    if (residual < best_residual) {
      best_residual = residual;
      best = c;
      out.delay_s = tau;
    }
  }
  const S rate = first == 3 ? p.law.reference_rate : best(0) * scale[0];
  const S acceleration = first == 3 ? p.law.reference_acceleration : best(1) * scale[1];
  const S jerk = first == 3 ? p.law.reference_jerk : best(2) * scale[2];
  const S snap = first == 3 ? best(0) * scale[3] : best(3) * scale[3];
  const S lead = band.jerk_lead ? v.tick_s * snap / jerk : p.reference.jerk_lead_s;
  if (!(is_finite(rate) && is_finite(acceleration) && is_finite(jerk) && is_finite(lead))) {
    out.validation = reject(Status::not_finite, "feedforward");
    return out;
  }
  p.law.reference_rate = rate;
  p.law.reference_acceleration = acceleration;
  p.law.reference_jerk = jerk;
  p.reference.jerk_lead_s = lead;
  S worst = S(0);
  for (int k = 0; k < points; ++k) {
    C fit = fixed[std::size_t(k)];
    for (int j = 0; j < nc; ++j) fit += C(a(2 * k, j), a(2 * k + 1, j)) * best(j);
    worst = std::max(worst, std::abs(S(20) * std::log10(std::abs(fit) / weight[std::size_t(k)])));
  }
  out.max_error_db = worst;
  return out;
}

}  // namespace ehvalve
