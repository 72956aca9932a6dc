// The block under measurement, the EMC digital position controller in float, alone in its
// translation unit (controller_tick.cpp) so that its code size, its disassembly and its undefined
// symbols (libm, soft-double helpers) are its own.
#pragma once
#include <ehvalve/control/position_controller.hpp>

namespace fw {

using Controller = ehvalve::DigitalController<float>;

// Replaces the controller by one built from these parameters (validated by the caller).
void controller_configure(const Controller::Params& params) noexcept;

// Bumpless start at the present reference and measurement, the first output being current_a.
void controller_reset(float reference_m, float measurement_v, float current_a) noexcept;

// One control tick: reference (m) and tick-mean sensor voltage (V) to I_ref (A). Never inlined
// into the caller, so the tick has two markers for the instruction count: its entry and return.
[[gnu::noinline]] float controller_tick(float reference_m, float measurement_v) noexcept;

}  // namespace fw
