// The supervisor's drift monitor (control/drift_monitor.hpp, docs/SUPERVISION.md) in float, alone
// in its translation unit (drift_tick.cpp) like the controller, the regulator and the innovation
// monitor: its code, disassembly and undefined symbols are its own. The scenario calls it once
// per control tick, after the controller's tick, with the law's integral current and the filtered
// reference, as Supervisor::step does.
#pragma once
#include <ehvalve/control/drift_monitor.hpp>

namespace fw {

// One control tick: the law's integral current (A) and the filtered reference r_x (m); true once
// the drift has tripped. Never inlined, so the tick has two markers for the instruction count.
[[gnu::noinline]] bool drift_tick(float integral_current_a, float reference_m) noexcept;

// Forgets the windows (the monitor starts over, as a newly built Supervisor's does).
void drift_reset() noexcept;

}  // namespace fw
