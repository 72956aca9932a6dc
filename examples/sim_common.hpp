// What the ehvalve-sim subcommands share: the controller option, the valves as JSON for the
// output files, and the one-line figures of a summary.
#pragma once
#include <optional>
#include <string>
#include <string_view>

#include <CLI/CLI.hpp>

#include <ehvalve/sim/experiments.hpp>

#include "cli_options.hpp"
#include "valve_file.hpp"

namespace ehvalve::cli {

inline CLI::Option* add_controller(CLI::App& app, ControllerKind& kind, bool required = true) {
  CLI::Option* o =
      app.add_option_function<std::string>(
             "--controller",
             [&kind](const std::string& name) { (void)parse_controller(name, kind); },
             "analog (the paper's analogue PIDD2), tustin (its conversion at T) or digital (EMC)")
          ->check(CLI::IsMember({"analog", "tustin", "digital"}));
  if (required) o->required();
  return o;
}

// The field the drive's commissioning test of the plant's coil fails at (a plant built with
// noise seed 1; the regulator then keeps the datasheet's L̂), or empty where it passes or no test
// runs (the datasheet's L̂ asked for, or the ideal inner loop).
[[nodiscard]] inline std::string commissioning_failure(const ValveParams<double>& plant) {
  if (plant.inner_loop == InnerLoop::ideal ||
      plant.coil_commissioning == CoilCommissioning::datasheet)
    return {};
  const Validation v = ValvePlant<double>(plant, 1).commissioning_validation();
  return v.ok() ? std::string() : std::string(v.field);
}

// "plant_valve" and "design_valve": every field of both, SI, nested as in a valve file.
inline void write_valves(JsonWriter& json, const ValveParams<double>& plant,
                         const ValveParams<double>* design) {
  json.key("current_loop").value(plant.inner_loop == InnerLoop::ideal ? "ideal" : "regulated_coil");
  json.key("coil_commissioning");
  if (plant.inner_loop == InnerLoop::ideal)
    json.null();
  else
    json.value(plant.coil_commissioning == CoilCommissioning::datasheet ? "datasheet" : "measured");
  // Where the test fails, the field it names (the run used the datasheet's L̂); else null.
  json.key("coil_commissioning_failed_at");
  if (const std::string failed = commissioning_failure(plant); failed.empty())
    json.null();
  else
    json.value(failed);
  json.key("plant_valve").raw(valve_json(plant).dump());
  json.key("design_valve");
  if (design != nullptr)
    json.raw(valve_json(*design).dump());
  else
    json.value("each sample's own valve");
}

// A figure for a summary line: 4 significant digits times `scale`, or n/a.
[[nodiscard]] inline std::string shown(const Metrics& m, std::string_view key, double scale) {
  const std::optional<double> v = find_metric(m, key);
  return v ? format(*v * scale, 4) : "n/a";
}

// The Nyquist limit of the loop: frequencies at or above it are rejected.
[[nodiscard]] inline bool below_nyquist(const CLI::Option* o, double frequency_hz, double tick_s,
                                        std::string& error) {
  if (frequency_hz < 0.5 / tick_s) return true;
  error = o->get_name() + ": value " + o->results().back() + " is at or above the Nyquist limit " +
          format(0.5 / tick_s) + " Hz of the " + format(tick_s * 1e6) + " us tick";
  return false;
}

}  // namespace ehvalve::cli
