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

// The controller's input stage alone, y_x = (V_m - b_0)/K_s (m), and its prediction x̂ of the next
// reading (m): what the innovation monitor compares (Supervisor::step makes the same call).
float controller_measured_position_m(float measurement_v) noexcept;
float controller_predicted_position_m() noexcept;
// The law's integral current b·K_di·x_i (A) and the filtered reference r_x (m) of the last tick:
// what the drift monitor judges (Supervisor::step makes the same calls).
float controller_integral_current_a() noexcept;
float controller_filtered_reference_m() noexcept;

}  // namespace fw
