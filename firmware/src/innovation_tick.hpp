// The supervisor's innovation monitor (control/innovation_monitor.hpp, docs/SUPERVISION.md) in
// float, alone in its translation unit (innovation_tick.cpp) like the controller and the
// regulator: its code, disassembly and undefined symbols are its own. The scenario calls it once
// per control tick with the controller's y_x and x̂, before the controller's tick, as
// Supervisor::step does.
#pragma once
#include <ehvalve/control/innovation_monitor.hpp>

namespace fw {

// One control tick: the measured position y_x and the prediction x̂ it is compared with (m, both
// finite) to the verdict. Never inlined, so the tick has two markers for the instruction count.
[[gnu::noinline]] ehvalve::InnovationStatus innovation_tick(float measured_m,
                                                            float predicted_m) noexcept;

// Forgets the reading's history and the noise estimate (learnt again from the next readings).
void innovation_reset() noexcept;

}  // namespace fw
