// The control-side concepts, beside the blocks that satisfy them: what a block of the digital law
// is (a dead-band compensator, a current compensation) and what the supervisor needs of a position
// controller. sim/closed_loop.hpp keeps the harness's own.
#pragma once
#include <concepts>

#include <ehvalve/control/two_slope_gain.hpp>
#include <ehvalve/status.hpp>

namespace ehvalve {

// What the law reads each tick: the filtered reference and its derivatives (reference_filter.hpp)
// and the predictor's estimates (emc_predictor.hpp), all per tick (T: the controller's
// PositionControllerParams::tick_s).
template <std::floating_point S>
struct Pidd2Inputs {
  S reference_m;                         // r_x
  S reference_rate_m_per_tick;           // ṙ_x·T
  S reference_acceleration_m_per_tick2;  // r̈_x·T²
  S reference_jerk_m_per_tick3;          // its jerk·T³
  S position_m;                          // x̂
  S rate_m_per_tick;                     // v̂
  S acceleration_m_per_tick2;            // â
};

// A dead-band policy of the law (dead_band_compensation.hpp): built from its own Params and the
// tick; it may reshape K_dp once (proportional_gain(params, K_dp, b in A/m, K_s in V/m)) and turns
// the control current u into the demand the law clamps (demand_a(u), A); reset_for_output(i)
// starts it at rest for the demand i and returns the u that gives it; dither_a() is the deliberate
// dither in the last demand (0 without one).
template <class D, class S>
concept DeadBandCompensator = std::floating_point<S> &&
    std::constructible_from<D, const typename D::Params&, S> &&
    requires(D d, const D cd, const typename D::Params p, const TwoSlopeGainParams<S> kp, S u) {
  { p.validate() } -> std::same_as<Validation>;
  { D::proportional_gain(p, kp, u, u) } -> std::same_as<TwoSlopeGainParams<S>>;
  { d.demand_a(u) } -> std::same_as<S>;
  { d.reset_for_output(u) } -> std::same_as<S>;
  { cd.dither_a() } -> std::same_as<S>;
};

// A current the law adds to its output u (eq. 31's feedforward terms i_f, i_q, or a user's own):
// built from its own Params and the tick; current_a(inputs) is a const function of the law's
// per-tick inputs, in A. Its Params sit in the law's parameters inside C::Slot, whose one named
// member (law.friction, law.flow_force, …) params() returns.
template <class C, class S>
concept CurrentCompensation = std::floating_point<S> &&
    std::constructible_from<C, const typename C::Params&, S> &&
    requires(const C c, const typename C::Params p, const typename C::Slot slot,
             const Pidd2Inputs<S> in) {
  { p.validate() } -> std::same_as<Validation>;
  { slot.params() } -> std::same_as<const typename C::Params&>;
  { c.current_a(in) } -> std::same_as<S>;
};

// A digital position controller: step(r, V_m) -> I_ref once per tick, bumpless start, and its
// own input stage y_x = (V_m - b_0)/K_s, so a supervisor never re-implements it.
template <class C, class S>
concept PositionControl = std::floating_point<S> && requires(C c, const C cc, S r, S v, S i) {
  { c.step(r, v) } -> std::same_as<S>;
  c.reset_bumpless(r, v, i);
  { cc.measured_position_m(v) } -> std::same_as<S>;
  { cc.max_current_a() } -> std::same_as<S>;
  { cc.tick_s() } -> std::same_as<S>;
};

// A controller built from a validated parameter set (the supervisor checks it before use).
template <class C>
concept ParameterisedControl = requires(const typename C::Params p) {
  { p.validate() } -> std::same_as<Validation>;
  C(p);
};

// A controller that carries a model of the spool (eqs. 13-17): the position it predicts for the
// next reading, the reference as its design shapes it (what the spool should follow), and
// coast(r), one tick with the reading distrusted (an explicit command).
template <class C, class S>
concept PredictiveControl = PositionControl<C, S> && ParameterisedControl<C> &&
    requires(C c, const C cc, S r) {
  { cc.predicted_position_m() } -> std::same_as<S>;
  { cc.filtered_reference_m() } -> std::same_as<S>;
  { c.coast(r) } -> std::same_as<S>;
};

// A predictive controller whose law integrates its error: the integral's current (A) after the
// last step, which the supervisor's drift monitor watches (control/drift_monitor.hpp).
template <class C, class S>
concept IntegralCurrentControl = PredictiveControl<C, S> && requires(const C cc) {
  { cc.integral_current_a() } -> std::same_as<S>;
};

}  // namespace ehvalve
