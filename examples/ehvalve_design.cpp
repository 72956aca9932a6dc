// ehvalve-design: the design maths of the library on the command line. Each subcommand lives in
// its own header (a run function and its help text); add one by adding a line to `commands`.
#include <cstdio>
#include <span>
#include <string>
#include <string_view>

#include "cli_args.hpp"
#include "design_controller_command.hpp"
#include "design_predictor_command.hpp"

namespace {

struct Command {
  std::string_view name;
  std::string_view summary;
  const char* help;
  int (*run)(std::span<char* const> args);
};

constexpr Command commands[] = {
    {"predictor", "EMC state predictor from complementary eigenvalues (SPEC §4.2)",
     ehvalve::cli::predictor_help, ehvalve::cli::run_predictor},
    {"bound", "smallest bandwidth ratio f_v/f_max the Bode integral allows (eqs. 24-29)",
     ehvalve::cli::bound_help, ehvalve::cli::run_bound},
    {"controller", "feedback transfer function of the analog, tustin or digital controller (Fig. 6)",
     ehvalve::cli::controller_help, ehvalve::cli::run_controller},
};

bool is_help(std::string_view a) { return a == "--help" || a == "-h" || a == "help"; }

void usage(std::FILE* out) {
  std::fprintf(out, "usage: ehvalve-design <command> [options]   (ehvalve-design <command> --help)\n\n");
  for (const auto& c : commands)
    std::fprintf(out, "  %-10.*s %.*s\n", int(c.name.size()), c.name.data(), int(c.summary.size()),
                 c.summary.data());
}

}  // namespace

int main(int argc, char** argv) {
  const std::span<char* const> args(argv + 1, argv + argc);
  if (args.empty() || is_help(args[0])) {
    usage(args.empty() ? stderr : stdout);
    return args.empty() ? 2 : 0;
  }
  for (const auto& c : commands) {
    if (c.name != args[0]) continue;
    for (std::string_view a : args.subspan(1))
      if (a == "--help" || a == "-h") return std::fputs(c.help, stdout) < 0 ? 1 : 0;
    return c.run(args.subspan(1));
  }
  return ehvalve::cli::fail("ehvalve-design", "unknown command '" + std::string(args[0]) + "' (see --help)");
}
