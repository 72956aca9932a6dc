// The block under measurement, alone in its translation unit (controller_tick.cpp) so that its
// code size, its disassembly and its undefined symbols (libm, soft-double helpers) are its own.
#pragma once

namespace fw {

// Starts the controller at rest at the present reference and measurement.
void controller_start(float reference_m, float measurement_v, float current_a) noexcept;

// One control tick; never inlined into the caller, so the instruction count has two markers:
// the entry and the return of this function.
[[gnu::noinline]] float controller_tick(float reference_m, float measurement_v) noexcept;

}  // namespace fw
