// ehvalve-sim: the paper's Section 4 experiments in closed-loop simulation, on the nominal valve or
// on a valve file: one run, one frequency sweep, the whole report with Table 3 and the plots, and
// the Monte Carlo pass rates of a design. Each subcommand lives in its own header; the
// experiments themselves in ehvalve/sim/.
#include "sim_bode_command.hpp"
#include "sim_montecarlo_command.hpp"
#include "sim_report_command.hpp"
#include "sim_run_command.hpp"

int main(int argc, char** argv) {
  using namespace ehvalve::cli;
  return run_tool<RunCommand, BodeCommand, ReportCommand, MonteCarloCommand, MergeCommand>(
      sim_tool, "ehvalve-sim: closed-loop simulation of a valve and its position controller",
      "lower --duration, --points or --runs", argc, argv);
}
