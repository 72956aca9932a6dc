// Gain design of the EMC digital position controller (docs/MODEL.md §4.3): b and the eq. 31
// feedback gains from the linearised valve and a closed-loop target, the check of the full sampled
// linear loop (current delay, lag, spool, LVDT, tick mean, predictor, law) for stability and
// margins, the emulation of the analogue gains as a labelled second option, and the factory of the
// default controller. Host-side design maths (libm, Eigen, may allocate).
//
// Method (pole placement on a reduced continuous model, then a check on the full sampled loop).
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
// slope is k_p. The reference then enters in one of two ways (ReferenceFeedforward):
// - integral_zero (eq. 31 as printed): r → x is ((k_r + k_p)s + k_i)/(a4 Π(s - p_k)), and
//   k_r = K_dr = k_i/|p_i| - k_p cancels the integral pole; tracking is then only as fast as the
//   feedback, which the loop's delays cap near ω_n ≈ 2π·55 Hz: -6 dB at 100 Hz, 4-5 ms of delay;
// - model_inverse: K_dr = 1 and rate, acceleration and jerk feedforward that invert the lag and
//   the spool, the feedback comparing x̂ with the reference delayed by τ + T + τ_s; r → x is then
//   the reference filter times e^(-sτ) up to what the model misses (-0.8 dB at 68 Hz nominally,
//   from the predictor's lag on v̂ and â, which the feedforward then no longer cancels);
// - fitted (the default): the same three feedforward gains fitted by least squares on the exact
//   sampled loop so that r → x is the reference filter times a pure delay over a band
//   (fit_reference_feedforward; the default design fits 1-55 Hz, docs/MODEL.md §4.3).
// check_digital_loop() closes the exact sampled loop (linear_valve.hpp) with the predictor and
// the law and reports the spectral radius and the gain and phase margins; design_for_margins()
// picks the fastest ω_n that keeps GM ≥ 6 dB and PM ≥ 35° inside and beyond the lap.
#pragma once
#include <algorithm>
#include <array>
#include <cmath>
#include <complex>
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <numbers>
#include <type_traits>

#include <Eigen/Core>

#include <ehvalve/control/position_controller.hpp>
#include <ehvalve/design/digital_response.hpp>
#include <ehvalve/design/linear_valve.hpp>
#include <ehvalve/design/predictor_design.hpp>
#include <ehvalve/design/small_matrix.hpp>
#include <ehvalve/plant/valve_params.hpp>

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
  return place_digital_gains(v, target_poles(target), target.fold_delays, target.feedforward);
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

// ---------------------------------------------------------------------------------------------
// The full controller.

// What a drive knows of a design valve: everything but the LVDT's gain error, which only a
// calibration measures (the controller's input stage takes the nominal K_s and b_0); the design
// functions below see the valve through it.
template <std::floating_point S>
[[nodiscard]] constexpr ValveParams<S> drive_view(ValveParams<S> valve) noexcept {
  valve.sensor.gain_error = S(0);
  return valve;
}

// The predictor of the default design: γ = {0.15, 0.15, 0.015, 0.015}, slower than the paper's
// Table 2 {0.4, 0.4, 0.04, 0.04} so that the sensor noise reaching I_ref through v̂ and â stays
// well inside the coil's reach (noise_to_current in digital_response.hpp; docs/MODEL.md gives
// the figures); design_for_margins then settles ω_n for it.
template <std::floating_point S>
[[nodiscard]] constexpr std::array<S, 4> low_noise_complementary_eigenvalues() noexcept {
  return {S(0.15), S(0.15), S(0.015), S(0.015)};
}
template <std::floating_point S>
[[nodiscard]] constexpr PredictorGains<S, 4> low_noise_predictor_gains() noexcept {
  return compile_time_predictor_gains(low_noise_complementary_eigenvalues<S>());
}

// The dither of the default design (triangle_dither.hpp): about 500 Hz (a period of a multiple of
// 4 ticks), an amplitude of 1.75·w/2 in the coil, divided by the inner loop's gain at f_d so that
// the coil current, not only I_ref, reaches it. 1.75 was the best measured on the nominal valve:
// below about 1.5 the play follows only at the dither's peaks (a staircase), above 2 the ripple
// grows and the coil runs out of voltage.
template <std::floating_point S>
[[nodiscard]] TriangleDitherParams<S> default_dither(const ValveParams<S>& valve) noexcept {
  TriangleDitherParams<S> d;
  const S ticks = S(1) / (S(500) * valve.tick_s);
  const long quarters = std::lround(ticks / S(4));
  d.period_ticks = static_cast<unsigned>(std::clamp(quarters, 1L, 1000L)) * 4U;
  S gain = S(1);  // the ideal loop passes it whole
  if (valve.inner_loop == InnerLoop::regulated_coil) {
    const S wt = S(2) * std::numbers::pi_v<S> * d.frequency_hz(valve.tick_s) *
                 inner_loop_model(valve.regulator).time_constant_s;
    gain = S(1) / std::sqrt(S(1) + wt * wt);
  }
  d.amplitude_a = S(1.75) * S(0.5) * valve.hysteresis.dead_band_width_a / gain;
  return d;
}

// The controller a design builds: Controller when given, else DigitalController<S>.
template <class Controller, std::floating_point S>
using DesignedController =
    std::conditional_t<std::is_void_v<Controller>, DigitalController<S>, Controller>;

// The controller's parameters from a valve and gains, for any composition (Controller, the
// default DigitalController<S>): the input stage takes the nominal K_s and b_0, the predictor
// low_noise_predictor_gains(), K_dp the designed slope as its outer slope (its inner slope equal
// unless the policy reshapes it), I_0 and I_max the valve's; then each block the type holds: the
// dead band's width the valve's, a dither default_dither(), a steep K_dp's knee the analogue one
// scaled; the friction feedforward on the valve's Stribeck curve (F_c, F_st, v_st over φ) led by
// τ_a - τ - T/2; the flow-force feedforward k_f/φ at the valve's pressure drop (it needs Δp
// known; a composition without it leaves the flow force to the integral). Blocks it does not
// know keep their Params' defaults.
template <class Controller = void, std::floating_point S>
[[nodiscard]] typename DesignedController<Controller, S>::Params digital_controller_params(
    const ValveParams<S>& valve, const DigitalGains<S>& g,
    const ReferenceFilterParams<S>& reference = {}) noexcept {
  typename DesignedController<Controller, S>::Params p;
  p.input = {valve.sensor.gain_v_per_m, valve.sensor.bias_v};
  p.predictor = low_noise_predictor_gains<S>();
  p.reference = reference;
  p.reference.tick_s = valve.tick_s;
  auto& law = p.law;
  law.tick_s = valve.tick_s;
  law.bias_current_a = valve.spool.bias_current_a;
  law.max_current_a = valve.current.max_current_a;
  law.length_to_current_a_per_m = g.length_to_current_a_per_m;
  law.sensor_gain_v_per_m = valve.sensor.gain_v_per_m;
  law.feedforward = g.feedforward;
  law.reference_rate = g.reference_rate;
  law.reference_acceleration = g.reference_acceleration;
  law.reference_jerk = g.reference_jerk;
  law.error_delay_s = g.error_delay_s;
  law.integral = g.integral;
  law.rate = g.rate;
  law.acceleration = g.acceleration;
  law.proportional = {g.proportional_slope, g.proportional_slope, S(0.01)};
  auto& dead_band = law.dead_band;
  if constexpr (requires { dead_band.dead_band_width_a; })
    dead_band.dead_band_width_a = valve.hysteresis.dead_band_width_a;
  if constexpr (requires { dead_band.dither; }) dead_band.dither = default_dither(valve);
  // The analogue knee (16.7 mV) scaled like the slopes, by G = K_s/(R·b) with R = 4 Ω (Table 1).
  if constexpr (requires { dead_band.knee_v; })
    dead_band.knee_v =
        S(16.7e-3) * valve.sensor.gain_v_per_m / (S(4) * g.length_to_current_a_per_m);
  const S phi = valve.spool.force_per_current_n_per_a;
  if constexpr (requires { law.friction; }) {
    law.friction.current_a = valve.friction.coulomb_n / phi;
    law.friction.breakaway_current_a = valve.friction.stiction_n / phi;
    law.friction.stribeck_velocity_m_per_s = valve.friction.stribeck_velocity_m_per_s;
    const S lead =
        valve.hysteresis.lag_time_constant_s - inner_loop_delay_s(valve) - S(0.5) * valve.tick_s;
    law.friction.lead_s = lead > S(0) ? lead : S(0);
  }
  if constexpr (requires { law.flow_force; }) {
    law.flow_force.current_per_position_a_per_m = valve.flow.steady_stiffness_n_per_m() / phi;
    law.flow_force.lap_m = valve.flow.lap_m;
    law.flow_force.max_opening_m = valve.spool.max_position_m;
  }
  return p;
}

// ---------------------------------------------------------------------------------------------
// The check of the full sampled linear loop.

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
  f << -b * proportional_slope(p.law, at), -b * p.law.rate, -b * p.law.acceleration;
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

// The reference filter's response (trapezoidal rule: s = (2/T)(z - 1)/(z + 1), and the input
// stage).
template <std::floating_point S>
[[nodiscard]] std::complex<S> reference_filter_response(const ReferenceFilterParams<S>& f,
                                                        S frequency_hz) noexcept {
  const std::complex<S> z =
      std::polar(S(1), S(2) * std::numbers::pi_v<S> * frequency_hz * f.tick_s);
  const std::complex<S> s = S(2) / f.tick_s * (z - S(1)) / (z + S(1));
  const S w = f.angular_frequency_rad_per_s();
  const S g = f.input_gain();  // the input stage r_s(k) = r_s(k-1) + g·(r(k) - r_s(k-1))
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
                               l.reference_jerk * q.jerk + proportional_slope(l, at) * q.shift;
  return (to_u * q.per_current + q.shift * q.per_integral) *
         reference_filter_response(p.reference, frequency_hz);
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
  if (!(band.min_frequency_hz > S(0) && band.max_frequency_hz > band.min_frequency_hz &&
        band.max_frequency_hz * v.tick_s < S(0.5) && band.max_delay_s >= S(0))) {
    out.validation = reject(Status::out_of_range, "band");
    return out;
  }
  const auto loop = closed_loop_matrix(v, p, ProportionalSlope::outer);
  const auto plant = sample(v);
  const S kp = proportional_slope(p.law, ProportionalSlope::outer);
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

// Spectral radius of the closed loop and the margins of L(z) = K(z)·P(z) over a log grid from
// 0.5 Hz to just below Nyquist (K from digital_response.hpp, P the exact sampled valve).
template <std::floating_point S, std::size_t Order, class... Blocks>
[[nodiscard]] LoopCheck<S> check_digital_loop(
    const LinearValve<S>& v, const PositionControllerParams<S, Order, Blocks...>& p,
    ProportionalSlope at = ProportionalSlope::outer) {
  const auto poles = eigenvalues(closed_loop_matrix(v, p, at));
  S radius = poles.validation ? S(0) : std::numeric_limits<S>::infinity();  // unsolved: unstable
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

// ---------------------------------------------------------------------------------------------
// Design for margins and the default controller.

// The margins a design must keep on the full sampled linear loop, both inside the lap and beyond
// it (the flow stiffness added): docs/MODEL.md §3's criteria for the analogue loop, kept for the
// digital.
template <std::floating_point S>
struct MarginTarget {
  S gain_margin_db = S(6);
  S phase_margin_deg = S(35);
};

// The fastest target (ω_n from 20 Hz up in 1 % steps, the shape of `shape`) whose loop keeps the
// margins inside and beyond the lap: gains without hand tuning for another valve. The result's
// validation is `unstable` when no ω_n ≥ 20 Hz keeps them.
template <std::floating_point S>
[[nodiscard]] DigitalGainTarget<S> design_for_margins(const ValveParams<S>& design_valve,
                                                      const DigitalGainTarget<S>& shape = {},
                                                      const MarginTarget<S>& margins = {},
                                                      Validation* verdict = nullptr) {
  const ValveParams<S> valve = drive_view(design_valve);
  DigitalGainTarget<S> best = shape;
  bool found = false;
  const auto inside = linearise(valve, FlowRegion::inside_lap);
  const auto beyond = linearise(valve, FlowRegion::beyond_lap);
  for (S fn = S(20); fn < S(0.1) / valve.tick_s; fn *= S(1.01)) {
    DigitalGainTarget<S> t = shape;
    t.natural_frequency_hz = fn;
    const auto g = design_digital_gains(inside, t);
    if (!g.validation) continue;
    const auto p = digital_controller_params(valve, g);
    bool ok = true;
    for (const auto* v : {&inside, &beyond}) {
      const auto c = check_digital_loop(*v, p, ProportionalSlope::outer);
      ok = ok && c.stable() && c.gain_margin_db >= margins.gain_margin_db &&
           c.phase_margin_deg >= margins.phase_margin_deg;
    }
    if (!ok) {
      if (found) break;  // the margins shrink as ω_n grows: the last good one is the answer
      continue;
    }
    best = t;
    found = true;
  }
  if (verdict) *verdict = found ? Validation{} : reject(Status::unstable, "natural_frequency_hz");
  return best;
}

// The reference filter of the default design, shaped to what the coil can deliver (docs/MODEL.md
// §4.3), from what a drive knows: the regulator's R̂, L̂, U_s, the current range and the spool's
// φ and m. The acceleration limit is a share of what the current range can accelerate the spool
// by, a_max = acceleration_share·φ·min(I_max - I_0, I_0)/m (the rest is left to the spring, the
// dither, the dead band and the lag inverse's overshoot); the input stage's time constant is
// τ_in = a_max/j_max, so that a change of the acceleration by a_max takes a share of the jerk the
// coil's current slew allows at the bias current, j_max = jerk_share·φ·(U_s - R̂·I_0)/(L̂·m). Both
// shares were measured (docs/MODEL.md §9): chatter grows with j_max, the square's slew with
// a_max, and the delay with τ_in.
template <std::floating_point S>
struct CoilShapedReference {
  S acceleration_share = S(0.343);
  S jerk_share = S(0.55);
};

template <std::floating_point S>
[[nodiscard]] constexpr ReferenceFilterParams<S> coil_shaped_reference(
    const ValveParams<S>& valve, const CoilShapedReference<S>& shape = {}) noexcept {
  ReferenceFilterParams<S> f;
  f.tick_s = valve.tick_s;
  const S phi_per_kg = valve.spool.force_per_current_n_per_a / valve.spool.mass_kg;
  const S i_max = valve.regulator.max_current_a;
  const S i_0 = valve.spool.bias_current_a;
  const S reach_a = i_max - i_0 < i_0 ? i_max - i_0 : i_0;
  const S max_acceleration = shape.acceleration_share * phi_per_kg * reach_a;
  const S current_slew_a_per_s = (valve.regulator.supply_v - valve.regulator.resistance_ohm * i_0) /
                                 valve.regulator.inductance_h;
  const S max_jerk = shape.jerk_share * phi_per_kg * current_slew_a_per_s;
  // No current range or no voltage headroom at I_0 (U_s ≤ R̂·I_0): the plain filter.
  if (!(max_acceleration > S(0) && max_jerk > S(0))) return f;
  f.max_acceleration_m_per_s2 = max_acceleration;
  f.input_time_constant_s = max_acceleration / max_jerk;
  return f;
}

// THE DEFAULT DIGITAL CONTROLLER for a valve: gains by pole placement on its linearisation inside
// the lap (the flow stiffness is fed forward, the rest left to the integral) with the default
// target (ω_n = 43.4 Hz for the nominal valve; call design_for_margins() for another valve), the
// fitted reference feedforward, and the blocks of DigitalController<S> (a dither for the dead
// band, friction and flow-force feedforward); Controller designs another composition the same way,
// e.g. DigitalController<S, PlayInverse<S>>.
template <class Controller = void, std::floating_point S>
[[nodiscard]] typename DesignedController<Controller, S>::Params make_digital_controller_params(
    const ValveParams<S>& design_valve, const DigitalGainTarget<S>& target = {}) noexcept {
  const ValveParams<S> valve = drive_view(design_valve);
  const auto inside = linearise(valve, FlowRegion::inside_lap);
  auto p = digital_controller_params<Controller>(valve, design_digital_gains(inside, target),
                                                 coil_shaped_reference(valve));
  // A failed fit leaves the model inverse's gains (they are the fit's starting point anyway).
  // The fit's band is 1-55 Hz, not the whole small-signal band of docs/MODEL.md §5: the first
  // harmonics of a 10 Hz triangle (10, 30, 50 Hz) carry its residual, and a fit up to 100 Hz
  // trades flatness there for flatness at 70-100 Hz, so that the loop rings after each corner
  // (docs/MODEL.md §9 has the figures of both).
  if (target.feedforward == ReferenceFeedforward::fitted) {
    FeedforwardFitBand<S> band;
    band.max_frequency_hz = S(55);
    (void)fit_reference_feedforward(inside, p, band);
  }
  return p;
}

template <class Controller = void, std::floating_point S>
[[nodiscard]] DesignedController<Controller, S> make_digital_controller(
    const ValveParams<S>& valve, const DigitalGainTarget<S>& target = {}) noexcept {
  return DesignedController<Controller, S>(
      make_digital_controller_params<Controller>(valve, target));
}

}  // namespace ehvalve
