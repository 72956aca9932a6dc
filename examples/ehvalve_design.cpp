// ehvalve-design: the design maths of the library on the command line. Each subcommand lives in
// its own header (its options and its run function); add one by adding it to the list below.
#include "design_controller_command.hpp"
#include "design_predictor_command.hpp"
#include "design_valve_command.hpp"

int main(int argc, char** argv) {
  using namespace ehvalve::cli;
  return run_tool<PredictorCommand, BoundCommand, ControllerCommand, ValveCommand>(
      design_tool, "ehvalve-design: the design maths of the library on the command line",
      "fewer --freq values", argc, argv);
}
