// The whole supervised tick (control/supervisor.hpp, docs/SUPERVISION.md) in float, alone in its
// translation unit (supervisor_tick.cpp): the measurement monitor, the device state machine, the
// innovation monitor, the position controller, the deviation and drift monitors, as a drive runs
// them. The scenario's second run calls it once per control tick in the controller's place, so
// that its cost on the target is every block the supervision adds, traced together.
#pragma once
#include <ehvalve/control/supervisor.hpp>

namespace fw {

using SupervisedController = ehvalve::Supervisor<float>;

// Replaces the supervisor by one built from the supervisor's defaults and these controller
// parameters (it validates both itself: invalid ones latch its fault).
void supervisor_configure(const SupervisedController::ControllerParams& params) noexcept;

// The harness's bumpless start: active at once, the first output being current_a.
void supervisor_reset(float reference_m, float measurement_v, float current_a) noexcept;

// One control tick: reference (m) and tick-mean sensor voltage (V) to I_ref (A). Never inlined,
// so the tick has two markers for the instruction count.
[[gnu::noinline]] float supervisor_tick(float reference_m, float measurement_v) noexcept;

// The fault latched (none in a nominal run).
ehvalve::Fault supervisor_fault() noexcept;

// The scenario's controller type (a BumplessController of sim/closed_loop.hpp) forwarding to the
// one statically allocated supervisor, so the loop's calls are the measured tick.
struct MeasuredSupervisor {
  float step(float reference_m, float measurement_v) noexcept {
    return supervisor_tick(reference_m, measurement_v);
  }
  void reset_bumpless(float reference_m, float measurement_v, float current_a) noexcept {
    supervisor_reset(reference_m, measurement_v, current_a);
  }
};

}  // namespace fw
