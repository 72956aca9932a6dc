// The eq. 31 gains of the EMC digital position controller (docs/MODEL.md §4.3): b and the
// feedback gains by pole placement from the linearised valve and a closed-loop target, the
// reference feedforward's analytic model inverse, and the emulation of the analogue gains as a
// labelled second option. Host-side design maths (libm).
//
// Method (pole placement on a reduced continuous model, then a check on the full sampled loop,
// design/loop_check.hpp).
// With b = K_e/φ the law in continuous form is u = b·(k_r·r + k_i∫e + k_p·e - k_v·ẋ - k_a·ẍ),
// e = r - x, and the plant is τ_L·ċ + c = u, m·ẍ + β·ẋ + K_e·x = φ·c, where τ_L is the lag τ_a
// plus, when fold_delays is set, the loop's other small delays (current delay τ, the LVDT's τ_s,
// half a tick of hold and half a tick of averaging) taken as one lag. With a4 = τ_L·m/K_e the
// closed loop's characteristic equation is
//   a4 s⁴ + ((m + τ_L β)/K_e + k_a) s³ + (β/K_e + τ_L + k_v) s² + (1 + k_p) s + k_i = 0,
// and matching it with a4·Π(s - p_k) gives the four gains in closed form:
//   k_a = a4·p3 - (m + τ_L·β)/K_e,  k_v = a4·p2 - β/K_e - τ_L,  k_p = a4·p1 - 1,  k_i = a4·p0.
// The feedback poles are placed as a Bessel-like set (maximally flat delay) by default. In the
// sampled law K_di = k_i·T, K_dv = k_v/T, K_da = k_a/T² (v̂ per tick, â per tick²), and the K_dp
// slope is k_p. The reference then enters in one of three ways (ReferenceFeedforward):
// - integral_zero (eq. 31 as printed): r → x is ((k_r + k_p)s + k_i)/(a4 Π(s - p_k)), and
//   k_r = K_dr = k_i/|p_i| - k_p cancels the integral pole; tracking is then only as fast as the
//   feedback, which the loop's delays cap (docs/MODEL.md §4.3 gives its response);
// - model_inverse: K_dr = 1 and rate, acceleration and jerk feedforward that invert the lag and
//   the spool, the feedback comparing x̂ with the reference delayed by τ + T + τ_s; r → x is then
//   the reference filter times e^(-sτ) up to what the model misses (the predictor's lag on v̂
//   and â, which the feedforward then no longer cancels);
// - fitted (the default): the same three feedforward gains fitted by least squares on the exact
//   sampled loop so that r → x is the reference filter times a pure delay over a band
//   (fit_reference_feedforward in design/feedforward_fit.hpp; the default design fits 1-55 Hz;
//   how flat it gets: docs/MODEL.md §4.3).
#pragma once
#include <array>
#include <cmath>
#include <complex>
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <numbers>

#include <ehvalve/design/linear_valve.hpp>
#include <ehvalve/numeric.hpp>
#include <ehvalve/status.hpp>

namespace ehvalve {

// How the reference enters (the feedback is the same):
// - integral_zero: eq. 31 as printed, K_dr only, chosen so that the reference zero cancels the
//   integral pole (r → x is then the three dynamic poles);
// - model_inverse: the law's extension, K_dr = 1, K_rv, K_ra the inverse of the lag and the
//   spool (and of the rate and acceleration feedback), and the error taken against the
//   reference delayed by τ + T + τ_s, so that tracking is left to the model and the feedback
//   only rejects what the model misses (r → x is then about the reference filter times e^(-sτ));
// - fitted (the default): model_inverse's K_rv, K_ra, K_rj refined by least squares on the exact
//   sampled linear loop (fit_reference_feedforward), which also holds what the reduced model
//   leaves out: the predictor's own dynamics, the hold, the tick mean and the LVDT.
enum class ReferenceFeedforward : std::uint8_t { integral_zero, model_inverse, fitted };

// The closed-loop target: a complex pair of natural frequency ω_n and damping ζ, a real pole at
// real_pole_ratio·ω_n and the integral pole at integral_pole_ratio·ω_n. The defaults put the three
// dynamic poles at a third-order Bessel set (ζ = 0.7236, ratio 0.9138); ω_n = 2π·43.4 Hz is the
// fastest with GM ≥ 6 dB and PM ≥ 35° at 20 and 100 bar for the nominal valve with the default
// predictor (docs/MODEL.md §4.3; design_for_margins() finds it for another valve).
template <std::floating_point S>
struct DigitalGainTarget {
  S natural_frequency_hz = S(43.4);
  S damping_ratio = S(0.7236);
  S real_pole_ratio = S(0.9138);
  S integral_pole_ratio = S(0.7);
  bool fold_delays = true;  // fold τ, τ_s and one tick into the lag of the design model
  ReferenceFeedforward feedforward = ReferenceFeedforward::fitted;
  // The low-noise predictor's complementary eigenvalues scaled by this, in [0.2, 1]: below 1 a
  // slower predictor, which passes less LVDT noise to I_ref and costs phase margin.
  S predictor_speed = S(1);

  [[nodiscard]] constexpr Validation validate() const noexcept {
    if (!is_finite(natural_frequency_hz)) return reject(Status::not_finite, "natural_frequency_hz");
    if (!is_finite(damping_ratio)) return reject(Status::not_finite, "damping_ratio");
    if (!is_finite(real_pole_ratio)) return reject(Status::not_finite, "real_pole_ratio");
    if (!is_finite(integral_pole_ratio)) return reject(Status::not_finite, "integral_pole_ratio");
    if (!(natural_frequency_hz > S(0))) return reject(Status::out_of_range, "natural_frequency_hz");
    if (!(damping_ratio > S(0) && damping_ratio <= S(1)))
      return reject(Status::out_of_range, "damping_ratio");
    if (!(real_pole_ratio > S(0))) return reject(Status::out_of_range, "real_pole_ratio");
    if (!(integral_pole_ratio > S(0))) return reject(Status::out_of_range, "integral_pole_ratio");
    if (!(predictor_speed >= S(0.2) && predictor_speed <= S(1)))
      return reject(is_finite(predictor_speed) ? Status::out_of_range : Status::not_finite,
                    "predictor_speed");
    return {};
  }
};

// The eq. 31 gains a design produced, with b; validation names the first gain that came out
// non-positive (the target is then too slow for the valve: the plant alone is faster).
template <std::floating_point S>
struct DigitalGains {
  S length_to_current_a_per_m = S(0);  // b
  S feedforward = S(0);                // K_dr
  S reference_rate = S(0);             // K_rv, per (m/tick)
  S reference_acceleration = S(0);     // K_ra, per (m/tick²)
  S reference_jerk = S(0);             // K_rj, per (m/tick³)
  S error_delay_s = S(0);              // d of Pidd2Params
  S proportional_slope = S(0);         // slope of K_dp, V/V (its outer slope)
  S integral = S(0);                   // K_di, per tick
  S rate = S(0);                       // K_dv, per (m/tick)
  S acceleration = S(0);               // K_da, per (m/tick²)
  S predictor_speed = S(1);            // the target's, for the predictor of the parameters
  Validation validation{};
};

// The lag of the design model: τ_a, plus τ + τ_s + T when the delays are folded in.
template <std::floating_point S>
[[nodiscard]] constexpr S design_lag_s(const LinearValve<S>& v, bool fold_delays) noexcept {
  return v.lag_time_constant_s +
         (fold_delays ? v.current_delay_s + v.sensor_time_constant_s + v.tick_s : S(0));
}

// Pole placement (method above) for the four closed-loop poles given as s-plane values; the
// integral pole is poles[3] (real, negative), cancelled by K_dr under integral_zero.
template <std::floating_point S>
[[nodiscard]] DigitalGains<S> place_digital_gains(
    const LinearValve<S>& v, const std::array<std::complex<S>, 4>& poles, bool fold_delays = true,
    ReferenceFeedforward feedforward = ReferenceFeedforward::model_inverse) noexcept {
  using C = std::complex<S>;
  // Monic Π(s - p_k) = s⁴ + p3 s³ + p2 s² + p1 s + p0 (real for conjugate-closed sets).
  std::array<C, 5> c{C(1), C(0), C(0), C(0), C(0)};  // c[k] multiplies s^(4-k)
  for (std::size_t k = 0; k < 4; ++k)
    for (std::size_t j = k + 1; j > 0; --j) c[j] -= poles[k] * c[j - 1];
  const S p3 = c[1].real(), p2 = c[2].real(), p1 = c[3].real(), p0 = c[4].real();
  const S tl = design_lag_s(v, fold_delays);
  const S ke = v.stiffness_n_per_m;
  const S a4 = tl * v.mass_kg / ke;
  const S ka = a4 * p3 - (v.mass_kg + tl * v.damping_n_s_per_m) / ke;
  const S kv = a4 * p2 - v.damping_n_s_per_m / ke - tl;
  const S kp = a4 * p1 - S(1);
  const S ki = a4 * p0;
  const S t = v.tick_s;
  DigitalGains<S> g;
  g.length_to_current_a_per_m = ke / v.force_per_current_n_per_a;
  g.proportional_slope = kp;
  g.integral = ki * t;
  g.rate = kv / t;
  g.acceleration = ka / (t * t);
  if (feedforward == ReferenceFeedforward::integral_zero) {
    g.feedforward = ki / std::abs(poles[3].real()) - kp;
  } else {
    const S ta = v.lag_time_constant_s;
    // u/b = r + c1·ṙ + c2·r̈ + c3·r⃛ inverts lag and spool (c1 = β/K_e + τ_a, c2 = (m + τ_a·β)/K_e,
    // c3 = τ_a·m/K_e), and the rate and acceleration feedback compare v̂, â with the reference
    // delayed by D: ṙ_d = ṙ - D·r̈ + (D²/2)·r⃛, r̈_d = r̈ - D·r⃛ (in ticks, D = d/T).
    g.error_delay_s = v.current_delay_s + t + v.sensor_time_constant_s;
    const S d = g.error_delay_s / t;
    g.feedforward = S(1);
    g.reference_rate = g.rate + (v.damping_n_s_per_m / ke + ta) / t;
    g.reference_acceleration =
        g.acceleration - g.rate * d + (v.mass_kg + ta * v.damping_n_s_per_m) / ke / (t * t);
    g.reference_jerk =
        S(0.5) * d * d * g.rate - d * g.acceleration + ta * v.mass_kg / ke / (t * t * t);
  }
  // The stored gains (per tick: K_da = k_a/T² can overflow where k_a does not).
  const S all[] = {g.length_to_current_a_per_m,
                   g.feedforward,
                   g.reference_rate,
                   g.reference_acceleration,
                   g.reference_jerk,
                   g.error_delay_s,
                   g.proportional_slope,
                   g.integral,
                   g.rate,
                   g.acceleration};
  bool finite = true;
  for (const S x : all) finite = finite && is_finite(x);
  if (!finite)
    g.validation = reject(Status::not_finite, "gains");  // e.g. ω_n far beyond Nyquist
  else if (!(kp > S(0)))
    g.validation = reject(Status::out_of_range, "proportional_slope");
  else if (!(ki > S(0)))
    g.validation = reject(Status::out_of_range, "integral");
  else if (!(kv > S(0)))
    g.validation = reject(Status::out_of_range, "rate");
  else if (!(ka > S(0)))
    g.validation = reject(Status::out_of_range, "acceleration");
  return g;
}

// The poles of a target, in rad/s.
template <std::floating_point S>
[[nodiscard]] std::array<std::complex<S>, 4> target_poles(const DigitalGainTarget<S>& t) noexcept {
  const S two_pi = S(2) * std::numbers::pi_v<S>;
  const S wn = two_pi * t.natural_frequency_hz;
  const S wd = wn * std::sqrt(S(1) - t.damping_ratio * t.damping_ratio);
  return {std::complex<S>(-t.damping_ratio * wn, wd), std::complex<S>(-t.damping_ratio * wn, -wd),
          std::complex<S>(-t.real_pole_ratio * wn, S(0)),
          std::complex<S>(-t.integral_pole_ratio * wn, S(0))};
}

// Gains for a target (the recommended path: a user with another valve sets only the target).
template <std::floating_point S>
[[nodiscard]] DigitalGains<S> design_digital_gains(
    const LinearValve<S>& v, const DigitalGainTarget<S>& target = {}) noexcept {
  if (const auto bad = target.validate(); !bad) {
    DigitalGains<S> g;
    g.validation = bad;
    return g;
  }
  DigitalGains<S> g =
      place_digital_gains(v, target_poles(target), target.fold_delays, target.feedforward);
  g.predictor_speed = target.predictor_speed;
  return g;
}

// THE SECOND OPTION, emulation of the analogue PIDD² at low frequency (docs/MODEL.md §4.3): with
// G = K_s/(R·b), K_dr = K_r·G, K_dp slope = k_p·G, K_di = K_i·G·T/τ_i, K_dv = K_d·G·τ_z1/T,
// K_da = K_d·G·τ_z1·τ_z2/T². Time constants in s, R in Ω, b in A/m.
template <std::floating_point S>
struct AnalogEmulationInputs {
  S reference_gain;      // K_r
  S proportional_slope;  // k_p (the outer slope of K_p, V/V)
  S integral_gain;       // K_i
  S derivative_gain;     // K_d
  S resistance_ohm;      // R
  S integral_time_s;     // τ_i
  S first_zero_s;        // τ_z1
  S second_zero_s;       // τ_z2
};

template <std::floating_point S>
[[nodiscard]] DigitalGains<S> emulate_analog_gains(const AnalogEmulationInputs<S>& a,
                                                   S length_to_current_a_per_m,
                                                   S sensor_gain_v_per_m, S tick_s) noexcept {
  const S g = sensor_gain_v_per_m / (a.resistance_ohm * length_to_current_a_per_m);
  DigitalGains<S> d;
  d.length_to_current_a_per_m = length_to_current_a_per_m;
  d.feedforward = a.reference_gain * g;
  d.proportional_slope = a.proportional_slope * g;
  d.integral = a.integral_gain * g * tick_s / a.integral_time_s;
  d.rate = a.derivative_gain * g * a.first_zero_s / tick_s;
  d.acceleration = a.derivative_gain * g * a.first_zero_s * a.second_zero_s / (tick_s * tick_s);
  return d;
}

}  // namespace ehvalve
