// The scenario run by the firmware image and by the host float build of the same sources: its
// text output (integer fields only) is compared between the two by CTest.
#pragma once

namespace fw {

using Write = void (*)(const char* text) noexcept;

// Runs the scenario, writing its results line by line; returns 0 when it ran to the end.
int run_scenario(Write write) noexcept;

}  // namespace fw
