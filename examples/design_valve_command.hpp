// `ehvalve-design valve`: the complete valve (every field of ValveParams, SI units), the nominal
// one or a valve file filled from it, as a table or as a valve file to start from.
#pragma once
#include <cstdio>
#include <span>
#include <string>

#include <ehvalve/sim/valve_fields.hpp>

#include "cli_args.hpp"
#include "valve_file.hpp"

namespace ehvalve::cli {

inline constexpr const char* valve_help = R"(usage: ehvalve-design valve [--valve FILE] [--json]

Every field of the valve (ValveParams, SI units): the nominal valve, or FILE read over it (a valve
file may give only some fields; an unknown key, a wrong type or a value the valve's validation
rejects is an error naming the key path and the value).
  --valve FILE   a JSON valve file: nested objects with ValveParams' field names, e.g.
                 {"friction": {"coulomb_n": 1.0}, "flow": {"pressure_drop_pa": 50e5}}
  --json         the complete valve as a valve file (ehvalve-design valve --json > my_valve.json)
)";

inline int run_valve(std::span<char* const> args) {
  static constexpr const char* tool = "ehvalve-design";
  static constexpr OptionSpec specs[] = {{"--valve", 1, 1}, {"--json", 0, 0}};
  std::string error;
  const auto o = parse_options(args, specs, error);
  if (!o) return fail(tool, error);
  ValveParams<double> valve;
  if (o->has("--valve") &&
      !read_valve_file(std::string(o->values("--valve").front()), valve, error))
    return fail(tool, error);
  if (o->has("--json")) {
    std::printf("%s\n", valve_json(valve).dump(2).c_str());
    return 0;
  }
  for (const ValveField<double>& f : valve_fields<double>())
    std::printf("  %-40.*s %s\n", static_cast<int>(f.path.size()), f.path.data(),
                field_text(valve, f.path).c_str());
  return 0;
}

}  // namespace ehvalve::cli
