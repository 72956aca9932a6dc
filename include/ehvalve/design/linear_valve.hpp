// The linearised valve seen by the position loop, for gain design and loop analysis: the current
// delay (eq. 1), the dead band taken as unit gain, the lag (eq. 6), the spool in sliding motion
// (eq. 2: spring plus flow stiffness, viscous plus flow damping) and the LVDT low-pass (eq. 7).
#pragma once
#include <cmath>
#include <complex>
#include <concepts>
#include <numbers>

#include <Eigen/Core>
#include <unsupported/Eigen/MatrixFunctions>

#include <ehvalve/control/current_regulator.hpp>
#include <ehvalve/design/small_matrix.hpp>
#include <ehvalve/plant/valve_params.hpp>

namespace ehvalve {

// Linear valve parameters (SI). Build it from the plant's parameters with `linearise`.
template <std::floating_point S>
struct LinearValve {
  S mass_kg;
  S stiffness_n_per_m;          // spring, plus the steady flow stiffness beyond the lap
  S damping_n_s_per_m;          // viscous friction plus the transient flow damping
  S force_per_current_n_per_a;  // phi
  S lag_time_constant_s;        // tau_a
  S current_delay_s;            // tau
  S sensor_gain_v_per_m;        // the sensor's true gain K_s*(1 + dK_s)
  S sensor_time_constant_s;     // tau_s = 1/(2 pi f_s)
  S tick_s;                     // T, the hold and averaging interval of the sampled model
};

// Whether the linear model includes the flow stiffness, which acts only beyond the lap.
enum class FlowRegion { inside_lap, beyond_lap };

// The delay the position loop sees from I_ref to the coil current: eq. 1's τ for the ideal loop;
// for the regulated coil its closed loop (current_regulator.hpp's inner_loop_model: a first-order
// τ_c behind a pure delay D) taken as the delay D + τ_c, close to it in phase and gain up to
// 100 Hz, the position loop's band (docs/MODEL.md §2.1 gives how close).
template <std::floating_point S>
[[nodiscard]] constexpr S inner_loop_delay_s(const ValveParams<S>& p) noexcept {
  if (p.inner_loop == InnerLoop::ideal) return p.current.delay_s;
  const auto m = inner_loop_model(p.regulator);
  return m.delay_s + m.time_constant_s;
}

// The linear model of a plant (Coulomb friction and the dead band, being nonlinear, drop out).
template <std::floating_point S>
[[nodiscard]] LinearValve<S> linearise(const ValveParams<S>& p,
                                       FlowRegion region = FlowRegion::beyond_lap) noexcept {
  const S flow_stiffness =
      region == FlowRegion::beyond_lap ? p.flow.steady_stiffness_n_per_m() : S(0);
  return LinearValve<S>{
      p.spool.mass_kg,
      p.spool.spring_stiffness_n_per_m() + flow_stiffness,
      p.friction.viscous_n_s_per_m + p.flow.damping_n_s_per_m(),
      p.spool.force_per_current_n_per_a,
      p.hysteresis.lag_time_constant_s,
      inner_loop_delay_s(p),
      p.sensor.gain_v_per_m * (S(1) + p.sensor.gain_error),
      S(1) / (S(2) * std::numbers::pi_v<S> * p.sensor.bandwidth_hz),
      p.tick_s,
  };
}

// Continuous response from the current reference to the spool position, m/A, at s = j*2*pi*f.
template <std::floating_point S>
[[nodiscard]] std::complex<S> current_to_position(const LinearValve<S>& v,
                                                  S frequency_hz) noexcept {
  const std::complex<S> s(S(0), S(2) * std::numbers::pi_v<S> * frequency_hz);
  return std::exp(-s * v.current_delay_s) * v.force_per_current_n_per_a /
         ((S(1) + s * v.lag_time_constant_s) *
          (v.mass_kg * s * s + v.damping_n_s_per_m * s + v.stiffness_n_per_m));
}

// Continuous response from the current reference to the sensor voltage, V/A.
template <std::floating_point S>
[[nodiscard]] std::complex<S> current_to_sensor_voltage(const LinearValve<S>& v,
                                                        S frequency_hz) noexcept {
  const std::complex<S> s(S(0), S(2) * std::numbers::pi_v<S> * frequency_hz);
  return current_to_position(v, frequency_hz) * v.sensor_gain_v_per_m /
         (S(1) + s * v.sensor_time_constant_s);
}

// The valve sampled at the control tick, exactly: u(k) = I_ref(k) held over [t_k, t_k+1)
// (zero-order hold), delayed by tau (whole ticks plus a fraction), and y(k) = the mean of the
// sensor voltage over [t_k-1, t_k) (integrate-and-dump). xi(k+1) = A xi(k) + B u(k),
// y(k) = C xi(k); the state is [c, x, v, x_s, y, u(k-1) ... u(k-d-1)].
template <std::floating_point S>
struct SampledValve {
  static constexpr int plant_states = 4;
  static constexpr int max_delay_ticks = 8;
  static constexpr int max_states = plant_states + 1 + max_delay_ticks + 1;
  static_assert(max_states <= design_capacity);
  using Matrix = DesignMatrix<S>;  // the design maths' one size: one LU and one eigensolver
  using Column = DesignVector<S>;
  using Row = DesignRow<S>;
  Matrix A;
  Column B;
  Row C;
  Validation status;  // out_of_range when the delay exceeds max_delay_ticks

  [[nodiscard]] int states() const noexcept { return static_cast<int>(A.rows()); }
};

namespace detail {
// Over an interval h with the input held: x(h) = Phi x + Gamma u, and the integral of the
// sensor voltage over it, int_0^h x_s = Psi x + Lambda u, from one exponential (Van Loan).
template <std::floating_point S>
struct HeldInterval {
  Eigen::Matrix<S, 4, 4> Phi;
  Eigen::Matrix<S, 4, 1> Gamma;
  Eigen::Matrix<S, 1, 4> Psi;
  S Lambda;
};

template <std::floating_point S>
HeldInterval<S> held_interval(const LinearValve<S>& v, S h) {
  // Continuous model, states [c, x, v, x_s], input u = current reference (after the delay).
  Eigen::Matrix<S, 6, 6> M = Eigen::Matrix<S, 6, 6>::Zero();
  M(0, 0) = -S(1) / v.lag_time_constant_s;
  M(0, 5) = S(1) / v.lag_time_constant_s;
  M(1, 2) = S(1);
  M(2, 0) = v.force_per_current_n_per_a / v.mass_kg;
  M(2, 1) = -v.stiffness_n_per_m / v.mass_kg;
  M(2, 2) = -v.damping_n_s_per_m / v.mass_kg;
  M(3, 1) = v.sensor_gain_v_per_m / v.sensor_time_constant_s;
  M(3, 3) = -S(1) / v.sensor_time_constant_s;
  M(4, 3) = S(1);  // the running integral of x_s
  // Balanced first, exp(D⁻¹MhD) = D⁻¹·exp(Mh)·D: in natural units the entries span ten decades
  // (K_s/τ_s ~ 1e7 against 1), and float's scaling and squaring then loses whole percent.
  // D scales each state to its size per ampere: x by φ/K, v by φ/K·ω_o, x_s by K_s·φ/K, its
  // integral by that times h.
  const S x_per_a = v.force_per_current_n_per_a / v.stiffness_n_per_m;
  const S w0 = std::sqrt(v.stiffness_n_per_m / v.mass_kg);
  const S d[6] = {S(1),
                  x_per_a,
                  x_per_a * w0,
                  v.sensor_gain_v_per_m * x_per_a,
                  v.sensor_gain_v_per_m * x_per_a * (h > S(0) ? h : S(1)),
                  S(1)};
  Eigen::Matrix<S, 6, 6> balanced;
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 6; ++j) balanced(i, j) = M(i, j) * h * d[j] / d[i];
  const Eigen::Matrix<S, 6, 6> Eb = balanced.exp();
  Eigen::Matrix<S, 6, 6> E;
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 6; ++j) E(i, j) = Eb(i, j) * d[i] / d[j];
  return {E.template block<4, 4>(0, 0), E.template block<4, 1>(0, 5), E.template block<1, 4>(4, 0),
          E(4, 5)};
}
}  // namespace detail

template <std::floating_point S>
[[nodiscard]] SampledValve<S> sample(const LinearValve<S>& v) {
  using SV = SampledValve<S>;
  SV out;
  const S ticks = v.current_delay_s / v.tick_s;
  // Whole ticks of delay; a delay within 1e-6 ticks of an integer counts as that integer. The
  // range is tested before the conversion, which a huge count would make undefined.
  const bool fits = ticks >= S(0) && ticks < S(SV::max_delay_ticks + 1);
  int d = fits ? static_cast<int>(std::floor(ticks + S(1e-6))) : 0;
  S theta = v.current_delay_s - static_cast<S>(d) * v.tick_s;
  if (theta < S(0)) theta = S(0);
  if (!fits || d > SV::max_delay_ticks || !(v.current_delay_s >= S(0))) {
    out.status = reject(Status::out_of_range, "current_delay_s");
    d = 0;
    theta = S(0);
  }
  const int n = SV::plant_states + 1 + d + 1;
  const int iy = SV::plant_states;
  const int iw = iy + 1;  // w_j = u(k-j) at state iw + j - 1
  out.A = SV::Matrix::Zero(n, n);
  out.B = SV::Column::Zero(n);
  out.C = SV::Row::Zero(n);
  out.C(iy) = S(1);

  // During tick k the plant sees u(k-d-1) for theta, then u(k-d) for T - theta.
  const auto first = detail::held_interval(v, theta);
  const auto second = detail::held_interval(v, v.tick_s - theta);
  const int old_input = iw + d;  // u(k-d-1)
  // u(k-d) is a delay state, or the new input itself when the delay is under one tick.
  auto add_new_input = [&](int row, S gain) {
    if (d == 0)
      out.B(row) += gain;
    else
      out.A(row, iw + d - 1) += gain;
  };
  const Eigen::Matrix<S, 4, 4> Phi = second.Phi * first.Phi;
  const Eigen::Matrix<S, 4, 1> Gamma_old = second.Phi * first.Gamma;
  out.A.template block<4, 4>(0, 0) = Phi;
  out.A.template block<4, 1>(0, old_input) += Gamma_old;
  for (int r = 0; r < 4; ++r) add_new_input(r, second.Gamma(r));

  const Eigen::Matrix<S, 1, 4> Psi = (first.Psi + second.Psi * first.Phi) / v.tick_s;
  out.A.template block<1, 4>(iy, 0) = Psi;
  out.A(iy, old_input) += (first.Lambda + (second.Psi * first.Gamma)(0, 0)) / v.tick_s;
  add_new_input(iy, second.Lambda / v.tick_s);

  out.B(iw) = S(1);  // w_1 <- u(k)
  for (int j = 1; j <= d; ++j) out.A(iw + j, iw + j - 1) = S(1);
  // Extreme valves that validate (a denormal mass, a sensor at 1e22 Hz) overflow the exponential.
  if (out.status.ok() && !(out.A.allFinite() && out.B.allFinite()))
    out.status = reject(Status::not_finite, "sampled valve");
  return out;
}

// Sampled response from I_ref(k) to y(k), V/A, at z = exp(j*2*pi*f*T): C (zI - A)^-1 B.
template <std::floating_point S>
[[nodiscard]] std::complex<S> sampled_response(const SampledValve<S>& m, S frequency_hz, S tick_s) {
  using C = std::complex<S>;
  const C z = std::polar(S(1), S(2) * std::numbers::pi_v<S> * frequency_hz * tick_s);
  const DesignVector<C> x = solve_resolvent(m.A, z, DesignVector<C>(m.B.template cast<C>()));
  return (m.C.template cast<C>() * x)(0, 0);
}

// Convenience: the sampled response of a linear valve at one frequency.
template <std::floating_point S>
[[nodiscard]] std::complex<S> sampled_current_to_measurement(const LinearValve<S>& v,
                                                             S frequency_hz) {
  return sampled_response(sample(v), frequency_hz, v.tick_s);
}

}  // namespace ehvalve
