// A digital controller's parameters from a valve and its eq. 31 gains (docs/MODEL.md §4.3,
// §4.4): the valve as the drive knows it, the default design's low-noise predictor and dither, and
// the blocks of any composition (dead band, friction and flow-force feedforward) sized from the
// valve's parameters. Host-side design maths (libm).
#pragma once
#include <algorithm>
#include <array>
#include <cmath>
#include <concepts>
#include <numbers>
#include <type_traits>

#include <ehvalve/control/current_regulator.hpp>
#include <ehvalve/control/position_controller.hpp>
#include <ehvalve/control/reference_filter.hpp>
#include <ehvalve/control/triangle_dither.hpp>
#include <ehvalve/design/digital_gains.hpp>
#include <ehvalve/design/linear_valve.hpp>
#include <ehvalve/design/predictor_matching.hpp>
#include <ehvalve/plant/valve_params.hpp>

namespace ehvalve {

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
// The same predictor slowed: its complementary eigenvalues times `speed` in [0.2, 1] (1 gives the
// gains above exactly; a noisy LVDT's design, docs/MODEL.md §9).
template <std::floating_point S>
[[nodiscard]] constexpr PredictorGains<S, 4> low_noise_predictor_gains(S speed) noexcept {
  if (!(speed < S(1))) return low_noise_predictor_gains<S>();
  std::array<S, 4> gamma = low_noise_complementary_eigenvalues<S>();
  for (S& g : gamma) g *= speed;
  return design_predictor(gamma, std::array<S, 1>{}).gains;
}

// The inner loop's gain at f, from I_ref to the coil current: 1 for the ideal loop (eq. 1's
// delay), the regulated coil's first-order τ_c otherwise (current_regulator.hpp).
template <std::floating_point S>
[[nodiscard]] S inner_loop_gain(const ValveParams<S>& valve, S frequency_hz) noexcept {
  if (valve.inner_loop != InnerLoop::regulated_coil) return S(1);
  const S wt = S(2) * std::numbers::pi_v<S> * frequency_hz *
               inner_loop_model(valve.regulator).time_constant_s;
  return S(1) / std::sqrt(S(1) + wt * wt);
}

// The dither of the default design (triangle_dither.hpp): about 500 Hz (a period of a multiple of
// 4 ticks), an amplitude of 1.75·w/2 in the coil, divided by the inner loop's gain at f_d so that
// the coil current, not only I_ref, reaches it. 1.75 was the best measured on the nominal valve:
// below about 1.5 the play follows only at the dither's peaks (a staircase), above 2 the ripple
// grows and the coil runs out of voltage (docs/MODEL.md §4.3).
template <std::floating_point S>
[[nodiscard]] TriangleDitherParams<S> default_dither(const ValveParams<S>& valve) noexcept {
  TriangleDitherParams<S> d;
  const S ticks = S(1) / (S(500) * valve.tick_s);
  const long quarters = std::lround(ticks / S(4));
  d.period_ticks = static_cast<unsigned>(std::clamp(quarters, 1L, 1000L)) * 4U;
  d.amplitude_a = S(1.75) * S(0.5) * valve.hysteresis.dead_band_width_a /
                  inner_loop_gain(valve, d.frequency_hz(valve.tick_s));
  return d;
}

// The force ripple a dither puts on the spool, N: the peak of its fundamental at f_d, with the
// coil current a triangle of the dither's amplitude times the inner loop's gain, through the play
// of width w (its output the triangle moved by w/2 towards the centre and held at the turns) and
// the lag τ_a. 0 when the play does not move. Below the breakaway force F_st the dither cannot
// shake a stuck spool loose (docs/MODEL.md §9).
template <std::floating_point S>
[[nodiscard]] S dither_force_ripple_n(const ValveParams<S>& valve,
                                      const TriangleDitherParams<S>& dither) noexcept {
  const S f = dither.frequency_hz(valve.tick_s);
  const S a = dither.amplitude_a * inner_loop_gain(valve, f);
  const S half_w = S(0.5) * valve.hysteresis.dead_band_width_a;
  if (!(a > half_w)) return S(0);
  // The play's settled output over one period from the triangle's top (phase 0): on the fall
  // min(a - w/2, input + w/2), on the rise max(-a + w/2, input - w/2). Its first harmonic by a
  // midpoint sum (the waveform is piecewise linear; 400 points are within 1e-5 of the integral).
  constexpr int n = 400;
  S cos_sum = S(0), sin_sum = S(0);
  for (int k = 0; k < n; ++k) {
    const S phase = (static_cast<S>(k) + S(0.5)) / static_cast<S>(n);  // of a period
    const S input = phase < S(0.5) ? a * (S(1) - S(4) * phase) : a * (S(4) * phase - S(3));
    const S out = phase < S(0.5) ? std::min(a - half_w, input + half_w)
                                 : std::max(half_w - a, input - half_w);
    const S angle = S(2) * std::numbers::pi_v<S> * phase;
    cos_sum += out * std::cos(angle);
    sin_sum += out * std::sin(angle);
  }
  const S current_a = S(2) / static_cast<S>(n) * std::hypot(cos_sum, sin_sum);
  const auto lin = linearise(valve, FlowRegion::inside_lap);
  const S w = S(2) * std::numbers::pi_v<S> * f;
  return lin.force_per_current_n_per_a * current_a / std::hypot(S(1), w * lin.lag_time_constant_s);
}

// The spool's velocity ripple under a dither, m/s: the peak of its fundamental at f_d, the force
// ripple above through the spool's mass, spring and damping inside the lap.
template <std::floating_point S>
[[nodiscard]] S dither_velocity_ripple_m_per_s(const ValveParams<S>& valve,
                                               const TriangleDitherParams<S>& dither) noexcept {
  const auto lin = linearise(valve, FlowRegion::inside_lap);
  const S w = S(2) * std::numbers::pi_v<S> * dither.frequency_hz(valve.tick_s);
  return dither_force_ripple_n(valve, dither) /
         std::hypot(lin.damping_n_s_per_m, w * lin.mass_kg - lin.stiffness_n_per_m / w);
}

// The friction feedforward's smoothing velocity v_s under a dither (friction_compensation.hpp):
// averaged over a velocity ripple v_d, Coulomb friction is a smooth sign of the mean velocity
// about v_d wide (2/π·asin(v/v_d), which sat(v/v_s) fits best near v_s = 0.95·v_d). The share is
// below that because the LuGre bristles take part of the ripple without sliding; it was measured
// on the 5 % sine's response and on the drift monitor's false-alarm margin (docs/MODEL.md §4.3).
template <std::floating_point S>
[[nodiscard]] S dithered_friction_velocity_scale_m_per_s(const ValveParams<S>& valve,
                                                         const TriangleDitherParams<S>& dither,
                                                         S share = S(0.6)) noexcept {
  return share * dither_velocity_ripple_m_per_s(valve, dither);
}

// The controller a design builds: Controller when given, else DigitalController<S>.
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
  const S phi_per_kg = valve.spool.force_per_current_n_per_a / valve.spool.mass_kg;
  const S i_max = valve.drive_max_current_a();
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
  p.tick_s = valve.tick_s;
  p.input = {valve.sensor.gain_v_per_m, valve.sensor.bias_v};
  p.predictor = low_noise_predictor_gains<S>(g.predictor_speed);
  p.reference = reference;
  auto& law = p.law;
  law.bias_current_a = valve.spool.bias_current_a;
  law.max_current_a = valve.drive_max_current_a();
  law.length_to_current_a_per_m = g.length_to_current_a_per_m;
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
    if constexpr (requires { dead_band.dither; }) {
      const S scale = dithered_friction_velocity_scale_m_per_s(valve, dead_band.dither);
      if (scale > law.friction.velocity_scale_m_per_s) law.friction.velocity_scale_m_per_s = scale;
    }
  }
  if constexpr (requires { law.flow_force; }) {
    law.flow_force.current_per_position_a_per_m = valve.flow.steady_stiffness_n_per_m() / phi;
    law.flow_force.lap_m = valve.flow.lap_m;
    law.flow_force.max_opening_m = valve.spool.max_position_m;
  }
  return p;
}

}  // namespace ehvalve
