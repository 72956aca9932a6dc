// The metrics of Table 3 (eqs. 8-9) on uniformly sampled records: the time-domain ones
// (delay, residual, accuracy, slew rate) and the frequency-domain ones (sine response, sweep
// figures, PSD).
#pragma once

#include <ehvalve/sim/frequency_metrics.hpp>
#include <ehvalve/sim/time_metrics.hpp>
