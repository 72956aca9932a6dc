// What the supervisor needs of a position controller (control/supervisor.hpp): the control-side
// concepts, beside the blocks that satisfy them. sim/closed_loop.hpp keeps the harness's own.
#pragma once
#include <concepts>

#include <ehvalve/status.hpp>

namespace ehvalve {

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

}  // namespace ehvalve
