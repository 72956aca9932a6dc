// ehvalve: digital position control of proportional electro-hydraulic valves.
// The umbrella header: every public block of the library.
#pragma once

#include <ehvalve/numeric.hpp>
#include <ehvalve/status.hpp>
#include <ehvalve/plant/valve_params.hpp>
