// The traditional conversion (docs/MODEL.md §4.4): the analogue PIDD² of docs/MODEL.md §3
// discretised at the tick T by Tustin's rule, a TickController with the digital controller's
// interface. Firmware block: no heap, no virtual, bounded work per tick (libm only at construction,
// for the prewarp).
#pragma once
#include <cmath>
#include <concepts>
#include <numbers>

#include <Eigen/Core>
#include <Eigen/LU>

#include <ehvalve/baseline/analog_pidd2.hpp>
#include <ehvalve/numeric.hpp>
#include <ehvalve/plant/valve_params.hpp>
#include <ehvalve/status.hpp>

namespace ehvalve {

// The analogue design, the tick and the prewarp frequency. Tustin, s = (z - 1)/(α·(z + 1)), maps
// f_a to f_d = atan(π·f_a·T)/(π·T) for α = T/2; α = tan(π·f_p·T)/(2π·f_p) makes K(z) = K(s)
// exactly at f_p.
// The default f_p is the loop's crossover (baseline/analog_design.hpp), where the phase margin is
// decided; below it warping is negligible, and the 3 kHz derivative filters are warped in any case.
template <std::floating_point S>
struct TustinPidd2Params {
  AnalogPidd2Params<S> analog{};
  S tick_s = ValveParams<S>{}.tick_s;  // T
  S prewarp_hz = S(145);               // f_p, the crossover; 0 for plain Tustin (α = T/2)

  // α of s = (z - 1)/(α·(z + 1)), s.
  [[nodiscard]] S tustin_step_s() const noexcept {
    if (!(prewarp_hz > S(0))) return tick_s / S(2);
    const S w = std::numbers::pi_v<S> * prewarp_hz;
    return std::tan(w * tick_s) / (S(2) * w);
  }

  [[nodiscard]] constexpr Validation validate() const noexcept {
    if (const Validation v = analog.validate(); !v) return v;
    if (!is_finite(tick_s)) return reject(Status::not_finite, "tick_s");
    if (!(tick_s > S(0))) return reject(Status::out_of_range, "tick_s");
    if (!is_finite(prewarp_hz)) return reject(Status::not_finite, "prewarp_hz");
    // Below Nyquist, where tan(π·f_p·T) is finite and positive.
    if (!(prewarp_hz >= S(0)) || !(prewarp_hz * tick_s < S(0.5)))
      return reject(Status::out_of_range, "prewarp_hz");
    return {};
  }
};

// Tustin's PIDD²: with u = [V_r, V_m], x_k = P·x_{k-1} + Q·(u_{k-1} + u_k) (the trapezoidal rule,
// P = (I - αA)⁻¹(I + αA), Q = α(I - αA)⁻¹B), y_c = C·x_k + D·u_k + K_p(V_r - V_m), then as eq. 11.
// Anti-windup by conditional integration: the integral x_i keeps its previous value on a tick
// where the output is clamped (I_ref at 0 or I_max, or ΔV_c at ±13 V) and the integral's
// increment would push it further into the clamp; it resumes as soon as either stops.
template <std::floating_point S>
class TustinPidd2 {
 public:
  using Params = TustinPidd2Params<S>;
  using State = Eigen::Matrix<S, 5, 1>;

  // Call params.validate() first.
  explicit TustinPidd2(const Params& params = {})
      : p_(params.analog), kp_(params.analog.proportional) {
    const Pidd2StateSpace<S> m = pidd2_state_space(p_);
    const S alpha = params.tustin_step_s();
    const Eigen::Matrix<S, 5, 5> I = Eigen::Matrix<S, 5, 5>::Identity();
    const Eigen::Matrix<S, 5, 5> inverse = (I - alpha * m.A).inverse();
    P_ = inverse * (I + alpha * m.A);
    Q_ = alpha * inverse * m.B;
    C_ = m.C;
    D_ = m.D;
    reset();
  }

  // All states and the remembered input zero.
  void reset() noexcept {
    x_.setZero();
    u_.setZero();
  }

  // At rest with constant r and V_m, the first I_ref equal to current_a (docs/MODEL.md §4.4).
  void reset_bumpless(S reference_m, S measurement_v, S current_a) noexcept {
    u_ << reference_v(reference_m), input_v(measurement_v);
    x_ = pidd2_rest_state(p_, u_(0), u_(1), (current_a - p_.bias_current_a) * p_.resistance_ohm);
    // The first step's trapezoid moves only x_i (the rest is at rest): start it that much earlier.
    x_(0) -= (P_.row(0) * x_)(0, 0) + (Q_.row(0) * (u_ + u_))(0, 0) - x_(0);
  }

  // One tick: measurement_v is the tick-mean sensor voltage; returns I_ref, A.
  [[nodiscard]] S step(S reference_m, S measurement_v) noexcept {
    const Eigen::Matrix<S, 2, 1> u(reference_v(reference_m), input_v(measurement_v));
    State x = P_ * x_ + Q_ * (u_ + u);
    S y = (C_ * x)(0, 0) + (D_ * u)(0, 0) + kp_(u(0) - u(1));
    const S increment = x(0) - x_(0);
    const S unclamped_a =
        clamp_or_low(y, -p_.output_limit_v, p_.output_limit_v) / p_.resistance_ohm +
        p_.bias_current_a;
    const bool high = y > p_.output_limit_v || unclamped_a > p_.max_current_a;
    const bool low = y < -p_.output_limit_v || unclamped_a < S(0);
    if ((high && increment > S(0)) || (low && increment < S(0))) {
      y -= C_(0) * increment;
      x(0) = x_(0);
    }
    x_ = x;
    u_ = u;
    control_v_ = clamp_or_low(y, -p_.output_limit_v, p_.output_limit_v);
    return clamp_or_low(control_v_ / p_.resistance_ohm + p_.bias_current_a, S(0), p_.max_current_a);
  }

  [[nodiscard]] const State& state() const noexcept { return x_; }
  // ΔV_c of the last tick, V.
  [[nodiscard]] S control_voltage_v() const noexcept { return control_v_; }
  [[nodiscard]] const AnalogPidd2Params<S>& params() const noexcept { return p_; }

 private:
  [[nodiscard]] S reference_v(S reference_m) const noexcept {
    return p_.sensor_gain_v_per_m * reference_m;
  }
  [[nodiscard]] S input_v(S measurement_v) const noexcept {
    return measurement_v - p_.sensor_bias_v;
  }

  AnalogPidd2Params<S> p_;
  PiecewiseGain<S> kp_;
  Eigen::Matrix<S, 5, 5> P_;
  Eigen::Matrix<S, 5, 2> Q_;
  Eigen::Matrix<S, 1, 5> C_;
  Eigen::Matrix<S, 1, 2> D_;
  State x_;
  Eigen::Matrix<S, 2, 1> u_;
  S control_v_ = S(0);
};

}  // namespace ehvalve
