// The firmware blocks only: what a drive's firmware includes (no heap, no exceptions, no RTTI,
// no virtual dispatch, no Eigen; see README "Firmware"). The analogue and Tustin baselines live in
// baseline/ and come with <ehvalve/ehvalve.hpp>.
#pragma once

#include <ehvalve/control/controller_concepts.hpp>
#include <ehvalve/control/current_regulator.hpp>
#include <ehvalve/control/dead_band_compensation.hpp>
#include <ehvalve/control/deviation_monitor.hpp>
#include <ehvalve/control/drift_monitor.hpp>
#include <ehvalve/control/emc_predictor.hpp>
#include <ehvalve/control/flow_force_compensation.hpp>
#include <ehvalve/control/friction_compensation.hpp>
#include <ehvalve/control/innovation_monitor.hpp>
#include <ehvalve/control/measurement_monitor.hpp>
#include <ehvalve/control/pidd2_law.hpp>
#include <ehvalve/control/position_controller.hpp>
#include <ehvalve/control/reference_filter.hpp>
#include <ehvalve/control/supervisor.hpp>
#include <ehvalve/control/triangle_dither.hpp>
#include <ehvalve/control/two_slope_gain.hpp>
#include <ehvalve/field_range.hpp>
#include <ehvalve/numeric.hpp>
#include <ehvalve/status.hpp>
