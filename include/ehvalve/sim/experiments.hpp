// The paper's Section 4 experiments in closed-loop simulation (docs/MODEL.md §5-6): everything the
// ehvalve-sim tool and the Monte Carlo study use, by role:
//   sim/controllers.hpp  the controller catalogue (analog, tustin, digital) behind one seam;
//   sim/experiment.hpp   one experiment (plant valve, design valve, reference) and its metrics;
//   sim/host_io.hpp      JSON and CSV output, atomic files, the thread pool;
//   sim/report.hpp       the report's experiment set, Table 3's requirements and verdicts.
#pragma once
#include <ehvalve/sim/controllers.hpp>
#include <ehvalve/sim/experiment.hpp>
#include <ehvalve/sim/host_io.hpp>
#include <ehvalve/sim/report.hpp>
