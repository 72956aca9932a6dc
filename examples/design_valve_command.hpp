// `ehvalve-design valve`: the complete valve (every field of ValveParams, SI units), the nominal
// one or a valve file filled from it, as a table or as a valve file to start from.
#pragma once
#include <cstdio>
#include <string>

#include <CLI/CLI.hpp>

#include <ehvalve/sim/valve_fields.hpp>

#include "cli_options.hpp"
#include "valve_file.hpp"

namespace ehvalve::cli {

struct ValveCommand {
  std::string valve_file;
  bool json = false;
  int result = 0;

  void add(CLI::App& app) {
    CLI::App* c = app.add_subcommand(
        "valve", "every field of the nominal valve or of a valve file (SI), as a table or JSON");
    c->footer(R"(
Every field of the valve (ValveParams, SI units): the nominal valve, or FILE read over it (a valve
file may give only some fields; an unknown key, a wrong type or a value the valve's validation
rejects is an error naming the key path and the value). Start a valve file of your own with
  ehvalve-design valve --json > my_valve.json
)");
    c->add_option("--valve", valve_file,
                  "a JSON valve file: nested objects with ValveParams' field names, e.g. "
                  "{\"friction\": {\"coulomb_n\": 1.0}}; default the nominal valve")
        ->check(CLI::ExistingFile);
    c->add_flag("--json", json, "the complete valve as a valve file");
    c->callback([this] { result = run(); });
  }

  [[nodiscard]] int run() const {
    ValveParams<double> valve;
    std::string error;
    if (!valve_file.empty() && !read_valve_file(valve_file, valve, error))
      return fail(design_tool, error);
    if (json) {
      std::printf("%s\n", valve_json(valve).dump(2).c_str());
      return 0;
    }
    for (const ValveField<double>& f : valve_fields<double>())
      std::printf("  %-40.*s %s\n", static_cast<int>(f.path.size()), f.path.data(),
                  field_text(valve, f.path).c_str());
    return 0;
  }
};

}  // namespace ehvalve::cli
