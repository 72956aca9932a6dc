// The firmware blocks only: what a drive's firmware includes (no heap, no exceptions, no RTTI,
// no virtual dispatch; see README "Firmware").
#pragma once

#include <ehvalve/numeric.hpp>
#include <ehvalve/status.hpp>

#include <ehvalve/control/emc_predictor.hpp>
#include <ehvalve/control/piecewise_gain.hpp>
#include <ehvalve/control/tustin_pidd2.hpp>
