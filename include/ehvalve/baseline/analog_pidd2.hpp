// The industrial analogue PIDD² position controller of docs/MODEL.md §3 (eq. 10-12, resolved):
// feedforward, piecewise-linear K_p(·), integral, and a filtered double derivative on the filtered
// measurement, then the ±13 V op-amp saturation and the voltage-to-current stage (eq. 11).
// Simulated in continuous time at the plant step (exact discretisation for inputs held over the
// step).
#pragma once
#include <concepts>

#include <Eigen/Core>
#include <unsupported/Eigen/MatrixFunctions>

#include <ehvalve/control/two_slope_gain.hpp>
#include <ehvalve/numeric.hpp>
#include <ehvalve/plant/valve_params.hpp>
#include <ehvalve/status.hpp>

namespace ehvalve {

// Table 1 gains and the time constants the paper omits, chosen in baseline/analog_design.hpp so
// that the linear loop with the nominal valve at the outer K_p slope has PM ≥ 35° and GM ≥ 6 dB.
// The valve-side values (I_0, I_max, the nominal K_s and b_0) come from ValveParams' defaults.
template <std::floating_point S>
struct AnalogPidd2Params {
  S feedforward_gain = S(0.3);           // K_r, V/V
  TwoSlopeGainParams<S> proportional{};  // K_p(·): 40 to 16.7 mV, 4 beyond
  S integral_gain = S(0.5);              // K_i, V/V (Table 1: 0.4…0.6)
  S derivative_gain = S(4);              // K_d, V/V
  S measurement_gain = S(1);             // K_m (docs/MODEL.md §7: 1, else the integral biases x)
  S resistance_ohm = S(4);               // R of eq. 11
  S output_limit_v = S(13);              // ΔV_c,max, the op-amp rails
  S integral_time_s = S(20e-3);          // tau_i
  S derivative_lag_s = S(50e-6);         // tau_d
  S derivative_lag1_s = S(50e-6);        // tau_d1
  S derivative_lag2_s = S(50e-6);        // tau_d2
  S derivative_lead1_s = S(0.75e-3);     // tau_z1: the derivative time, K_d·tau_z1·s
  S derivative_lead2_s = S(2.65e-3);     // tau_z2: the double-derivative zero
  S measurement_lag_s = S(50e-6);        // tau_m
  S bias_current_a = ValveParams<S>{}.spool.bias_current_a;      // I_0
  S max_current_a = ValveParams<S>{}.current.max_current_a;      // I_max
  S sensor_gain_v_per_m = ValveParams<S>{}.sensor.gain_v_per_m;  // nominal K_s: V_r = K_s·r
  S sensor_bias_v = ValveParams<S>{}.sensor.bias_v;              // nominal b_0, removed from V_m

  [[nodiscard]] constexpr Validation validate() const noexcept;
};

template <std::floating_point S>
constexpr Validation AnalogPidd2Params<S>::validate() const noexcept {
  if (const Validation v = proportional.validate(); !v) return v;
  struct Rule {
    S value;
    bool positive;
    const char* name;
  };  // positive, else non-negative
  const Rule rules[] = {
      {feedforward_gain, false, "feedforward_gain"},
      {integral_gain, true, "integral_gain"},
      {derivative_gain, false, "derivative_gain"},
      {measurement_gain, true, "measurement_gain"},
      {resistance_ohm, true, "resistance_ohm"},
      {output_limit_v, true, "output_limit_v"},
      {integral_time_s, true, "integral_time_s"},
      {derivative_lag_s, true, "derivative_lag_s"},
      {derivative_lag1_s, true, "derivative_lag1_s"},
      {derivative_lag2_s, true, "derivative_lag2_s"},
      {derivative_lead1_s, false, "derivative_lead1_s"},
      {derivative_lead2_s, false, "derivative_lead2_s"},
      {measurement_lag_s, true, "measurement_lag_s"},
      {bias_current_a, false, "bias_current_a"},
      {max_current_a, true, "max_current_a"},
      {sensor_gain_v_per_m, true, "sensor_gain_v_per_m"},
  };
  for (const Rule& r : rules) {
    if (!is_finite(r.value)) return reject(Status::not_finite, r.name);
    if (r.positive ? !(r.value > S(0)) : !(r.value >= S(0)))
      return reject(Status::out_of_range, r.name);
  }
  if (!is_finite(sensor_bias_v)) return reject(Status::not_finite, "sensor_bias_v");
  if (bias_current_a > max_current_a) return reject(Status::out_of_range, "bias_current_a");
  return {};
}

// The linear part of eq. 10, states [x_i, x_d, x_d1, x_d2, x_m], inputs [V_r, V_m]:
//   ẋ_i = (V_r - x_m)/τ_i,  ẋ_d = -(x_d + x_m)/τ_d,  ẋ_d1 = (x_d - x_d1)/τ_d1,
//   ẋ_d2 = τ_z1·(x_d - x_d1)/(τ_d1·τ_d2) - x_d2/τ_d2,  ẋ_m = (K_m·V_m - x_m)/τ_m,
//   y_lin = K_i·x_i + K_d·[τ_z1·τ_z2/(τ_d1·τ_d2)·(x_d - x_d1) + (1 - τ_z2/τ_d2)·x_d2] + K_r·V_r,
// so that y_c = y_lin + K_p(V_r - V_m).
template <std::floating_point S>
struct Pidd2StateSpace {
  static constexpr int integral = 0, measurement = 4;
  Eigen::Matrix<S, 5, 5> A;
  Eigen::Matrix<S, 5, 2> B;
  Eigen::Matrix<S, 1, 5> C;
  Eigen::Matrix<S, 1, 2> D;
};

template <std::floating_point S>
[[nodiscard]] Pidd2StateSpace<S> pidd2_state_space(const AnalogPidd2Params<S>& p) noexcept {
  Pidd2StateSpace<S> m;
  const S ti = p.integral_time_s, td = p.derivative_lag_s, td1 = p.derivative_lag1_s,
          td2 = p.derivative_lag2_s, tz1 = p.derivative_lead1_s, tz2 = p.derivative_lead2_s,
          tm = p.measurement_lag_s;
  m.A.setZero();
  m.B.setZero();
  m.A(0, 4) = -S(1) / ti;
  m.B(0, 0) = S(1) / ti;
  m.A(1, 1) = -S(1) / td;
  m.A(1, 4) = -S(1) / td;
  m.A(2, 1) = S(1) / td1;
  m.A(2, 2) = -S(1) / td1;
  m.A(3, 1) = tz1 / (td1 * td2);
  m.A(3, 2) = -tz1 / (td1 * td2);
  m.A(3, 3) = -S(1) / td2;
  m.A(4, 4) = -S(1) / tm;
  m.B(4, 1) = p.measurement_gain / tm;
  const S k = p.derivative_gain * tz1 * tz2 / (td1 * td2);
  m.C << p.integral_gain, k, -k, p.derivative_gain * (S(1) - tz2 / td2), S(0);
  m.D << p.feedforward_gain, S(0);
  return m;
}

// The state at rest with constant inputs V_r, V_m and the integral chosen so that
// y_c = control_v (x_d = -x_m, x_d1 = x_d, x_d2 = 0: the derivative output is zero).
template <std::floating_point S>
[[nodiscard]] Eigen::Matrix<S, 5, 1> pidd2_rest_state(const AnalogPidd2Params<S>& p, S reference_v,
                                                      S measurement_v, S control_v) noexcept {
  const PiecewiseGain<S> kp(p.proportional);
  const S xm = p.measurement_gain * measurement_v;
  const S xi = (control_v - p.feedforward_gain * reference_v - kp(reference_v - measurement_v)) /
               p.integral_gain;
  Eigen::Matrix<S, 5, 1> x;
  x << xi, -xm, -xm, S(0), xm;
  return x;
}

// The analogue controller of docs/MODEL.md §3 as a SubstepController: substep(r, V_m) once per
// plant step of length step_s, with the inputs held over the step (exact: x⁺ = e^{Ah}·x +
// ∫e^{As}ds·B·u). The integrator is bounded by the op-amp rails, |K_i·x_i| ≤ ΔV_c,max (a physical
// limit, not a designed anti-windup). I_ref = clamp(sat(y_c, ±13 V)/R + I_0, 0, I_max) (eq. 11).
template <std::floating_point S>
class AnalogPidd2 {
 public:
  using Params = AnalogPidd2Params<S>;
  using State = Eigen::Matrix<S, 5, 1>;

  // Call params.validate() first; step_s is the plant step h (5 µs by default).
  explicit AnalogPidd2(const Params& params = {}, S step_s = ValveParams<S>{}.step_s())
      : p_(params), kp_(params.proportional) {
    const Pidd2StateSpace<S> m = pidd2_state_space(params);
    // Van Loan: exp([[A, B], [0, 0]]·h) = [[Φ, Γ], [0, I]].
    Eigen::Matrix<S, 7, 7> M = Eigen::Matrix<S, 7, 7>::Zero();
    M.template block<5, 5>(0, 0) = m.A * step_s;
    M.template block<5, 2>(0, 5) = m.B * step_s;
    const Eigen::Matrix<S, 7, 7> E = M.exp();
    Phi_ = E.template block<5, 5>(0, 0);
    Gamma_ = E.template block<5, 2>(0, 5);
    C_ = m.C;
    D_ = m.D;
    integral_limit_ = params.output_limit_v / params.integral_gain;
    reset();
  }

  // All states zero (eq. 10's initial condition).
  void reset() noexcept { x_.setZero(); }

  // At rest with constant r and V_m, the first output equal to current_a (docs/MODEL.md §4.4).
  void reset_bumpless(S reference_m, S sensor_voltage_v, S current_a) noexcept {
    const S control_v = (current_a - p_.bias_current_a) * p_.resistance_ohm;
    x_ = pidd2_rest_state(p_, reference_v(reference_m), measurement_v(sensor_voltage_v), control_v);
    x_(0) = clamp_or_low(x_(0), -integral_limit_, integral_limit_);
  }

  // One plant step: I_ref from the present state and inputs, then the state advanced over h.
  [[nodiscard]] S substep(S reference_m, S sensor_voltage_v) noexcept {
    const S vr = reference_v(reference_m);
    const S vm = measurement_v(sensor_voltage_v);
    const Eigen::Matrix<S, 2, 1> u(vr, vm);
    control_v_ = clamp_or_low((C_ * x_)(0, 0) + (D_ * u)(0, 0) + kp_(vr - vm), -p_.output_limit_v,
                              p_.output_limit_v);
    x_ = Phi_ * x_ + Gamma_ * u;
    x_(0) = clamp_or_low(x_(0), -integral_limit_, integral_limit_);
    return clamp_or_low(control_v_ / p_.resistance_ohm + p_.bias_current_a, S(0), p_.max_current_a);
  }

  [[nodiscard]] const State& state() const noexcept { return x_; }
  // ΔV_c of the last substep, V.
  [[nodiscard]] S control_voltage_v() const noexcept { return control_v_; }
  [[nodiscard]] const Params& params() const noexcept { return p_; }

 private:
  [[nodiscard]] S reference_v(S reference_m) const noexcept {
    return p_.sensor_gain_v_per_m * reference_m;
  }
  [[nodiscard]] S measurement_v(S sensor_voltage_v) const noexcept {
    return sensor_voltage_v - p_.sensor_bias_v;
  }

  Params p_;
  PiecewiseGain<S> kp_;
  Eigen::Matrix<S, 5, 5> Phi_;
  Eigen::Matrix<S, 5, 2> Gamma_;
  Eigen::Matrix<S, 1, 5> C_;
  Eigen::Matrix<S, 1, 2> D_;
  S integral_limit_ = S(0);
  State x_;
  S control_v_ = S(0);
};

}  // namespace ehvalve
