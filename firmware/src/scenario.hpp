// The scenario run by the firmware image and by the host float build of the same sources: the
// default digital position controller (design/gain_design.hpp, designed at start-up in float) in
// closed loop with the float valve plant (plant/valve.hpp, seeded noise) through the library's
// harness (sim/closed_loop.hpp). Its text output (integer fields only) is compared between the
// two builds by CTest.
#pragma once

namespace fw {

using Write = void (*)(const char* text) noexcept;

// Runs the scenario, writing its results line by line; returns 0 when it ran to the end.
int run_scenario(Write write) noexcept;

}  // namespace fw
