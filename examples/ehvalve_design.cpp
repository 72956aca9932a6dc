// ehvalve-design: the design maths of the library on the command line. Each subcommand lives in
// its own header (a run function and its help text); add one by adding a line to `commands`.
#include <cstdio>
#include <span>
#include <string>
#include <string_view>

#include "cli_args.hpp"
#include "design_controller_command.hpp"
#include "design_predictor_command.hpp"
#include "design_valve_command.hpp"

namespace {

using ehvalve::cli::Command;

constexpr Command commands[] = {
    {"predictor", "EMC state predictor from complementary eigenvalues (eqs. 13-30)",
     ehvalve::cli::predictor_help, ehvalve::cli::run_predictor},
    {"bound", "smallest bandwidth ratio f_v/f_max the Bode integral allows (eqs. 24-29)",
     ehvalve::cli::bound_help, ehvalve::cli::run_bound},
    {"controller",
     "feedback transfer function of the analog, tustin or digital controller (Fig. 6)",
     ehvalve::cli::controller_help, ehvalve::cli::run_controller},
    {"valve", "every field of the nominal valve or of a valve file (SI), as a table or JSON",
     ehvalve::cli::valve_help, ehvalve::cli::run_valve},
};

}  // namespace

int main(int argc, char** argv) {
  return ehvalve::cli::run_command_line("ehvalve-design", commands, argc, argv);
}
