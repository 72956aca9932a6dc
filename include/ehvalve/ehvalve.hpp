// ehvalve: digital position control of proportional electro-hydraulic valves.
// The umbrella header: every public block of the library. Firmware that wants only the
// real-time blocks includes <ehvalve/firmware.hpp>.
#pragma once

#include <ehvalve/firmware.hpp>

// The baselines: the paper's analogue PIDD² (simulated at the plant step), its Tustin
// conversion, and their design maths (Eigen, matrix functions).
#include <ehvalve/baseline/analog_design.hpp>
#include <ehvalve/baseline/analog_pidd2.hpp>
#include <ehvalve/baseline/tustin_pidd2.hpp>

// Design maths.
#include <ehvalve/design/digital_response.hpp>
#include <ehvalve/design/gain_design.hpp>
#include <ehvalve/design/linear_valve.hpp>
#include <ehvalve/design/predictor_design.hpp>

// Plant models.
#include <ehvalve/plant/anti_aliasing.hpp>
#include <ehvalve/plant/coil.hpp>
#include <ehvalve/plant/current_loop.hpp>
#include <ehvalve/plant/first_order_lag.hpp>
#include <ehvalve/plant/flow_force.hpp>
#include <ehvalve/plant/lugre_friction.hpp>
#include <ehvalve/plant/lvdt.hpp>
#include <ehvalve/plant/noise.hpp>
#include <ehvalve/plant/play_operator.hpp>
#include <ehvalve/plant/spool.hpp>
#include <ehvalve/plant/valve.hpp>
#include <ehvalve/plant/valve_params.hpp>

// Host-side simulation and metrics.
#include <ehvalve/sim/closed_loop.hpp>
#include <ehvalve/sim/current_metrics.hpp>
#include <ehvalve/sim/faults.hpp>
#include <ehvalve/sim/json.hpp>
#include <ehvalve/sim/metrics.hpp>
#include <ehvalve/sim/reference.hpp>
