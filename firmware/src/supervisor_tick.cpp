#include "supervisor_tick.hpp"

namespace fw {
namespace {
// Statically allocated; built by the start-up code's constructors (the drift and deviation
// monitors' windows in ticks are inexact float divisions, not constant expressions), replaced at
// configure.
SupervisedController supervisor{ehvalve::SupervisorParams<float>{},
                                SupervisedController::ControllerParams{}};
}  // namespace

void supervisor_configure(const SupervisedController::ControllerParams& params) noexcept {
  supervisor = SupervisedController(ehvalve::SupervisorParams<float>{}, params);
}

void supervisor_reset(float reference_m, float measurement_v, float current_a) noexcept {
  supervisor.reset_bumpless(reference_m, measurement_v, current_a);
}

// Flattened: GCC keeps the supervisor's run_loop out of line (it is large), and the trace of the
// tick's own address range must hold every instruction it runs.
[[gnu::flatten]] float supervisor_tick(float reference_m, float measurement_v) noexcept {
  return supervisor.step(reference_m, measurement_v);
}

ehvalve::Fault supervisor_fault() noexcept { return supervisor.fault(); }

}  // namespace fw
