// ehvalve-sim: the paper's Section 4 experiments in closed-loop simulation, on the nominal valve or
// on a valve file: one run, one frequency sweep, the whole report with Table 3 and the plots, and
// the Monte Carlo pass rates of a design. Each subcommand lives in its own header; the
// experiments themselves in ehvalve/sim/.
#include <cstdio>
#include <exception>
#include <new>
#include <string>

#include <CLI/CLI.hpp>

#include "sim_bode_command.hpp"
#include "sim_montecarlo_command.hpp"
#include "sim_report_command.hpp"
#include "sim_run_command.hpp"

int main(int argc, char** argv) {
  using namespace ehvalve::cli;
  try {
    CLI::App app("ehvalve-sim: closed-loop simulation of a valve and its position controller",
                 "ehvalve-sim");
    app.require_subcommand(1, 1);
    RunCommand run;
    BodeCommand bode;
    ReportCommand report;
    MonteCarloCommand montecarlo;
    MergeCommand merge;
    run.add(app);
    bode.add(app);
    report.add(app);
    montecarlo.add(app);
    merge.add(app);
    try {
      app.parse(argc, argv);
    } catch (const CLI::CallForHelp&) {
      std::fputs(app.help().c_str(), stdout);
      return 0;
    } catch (const CLI::ParseError& e) {
      return fail(sim_tool, e.what());
    }
    for (const int r : {run.result, bode.result, report.result, montecarlo.result, merge.result})
      if (r != 0) return r;
    return 0;
  } catch (const std::bad_alloc&) {
    return fail(sim_tool, "out of memory (lower --duration, --points or --runs)") - 1;
  } catch (const std::exception& e) {
    return fail(sim_tool, std::string("internal error: ") + e.what()) - 1;
  }
}
