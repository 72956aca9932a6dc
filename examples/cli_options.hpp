// Option handling shared by the ehvalve tools, on CLI11: the tools' main, strict number validators
// that name the option and the value as typed, the plant and design valve options, bounds on
// simulated time, output directories that appear only complete, and the one-line error convention.
#pragma once
#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <limits>
#include <new>
#include <optional>
#include <signal.h>
#include <string>
#include <string_view>
#include <system_error>
#include <tuple>
#include <unistd.h>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>

#include <ehvalve/design/digital_response.hpp>
#include <ehvalve/design/gain_design.hpp>
#include <ehvalve/plant/valve_params.hpp>
#include <ehvalve/sim/controllers.hpp>

#include "valve_file.hpp"

namespace ehvalve::cli {

namespace fs = std::filesystem;

// The tools' names, the first word of each of their messages.
inline constexpr std::string_view sim_tool = "ehvalve-sim";
inline constexpr std::string_view design_tool = "ehvalve-design";

// Prints "tool: message" on stderr and returns the exit status for bad input.
inline int fail(std::string_view tool, std::string_view message) {
  // One line of bounded length whatever it quotes: a control character is escaped, then a value
  // of a million characters is cut (at a UTF-8 character's start).
  constexpr std::size_t max_bytes = 1000;
  std::string line(message);
  for (std::size_t i = 0; i < line.size(); ++i)
    if (static_cast<unsigned char>(line[i]) < 0x20) {
      char hex[8];
      std::snprintf(hex, sizeof hex, "\\x%02x", static_cast<unsigned char>(line[i]));
      line.replace(i, 1, hex);
      i += 3;
    }
  if (line.size() > max_bytes) {
    std::size_t cut = max_bytes;
    while (cut > 0 && (static_cast<unsigned char>(line[cut]) & 0xC0) == 0x80) --cut;
    line = line.substr(0, cut) + "... (" + std::to_string(message.size()) + " bytes)";
  }
  std::fprintf(stderr, "%.*s: %s\n", static_cast<int>(tool.size()), tool.data(), line.c_str());
  return 2;
}

// A number for messages and tables: 6 significant digits by default.
[[nodiscard]] inline std::string format(double v, int digits = 6) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.*g", digits, v);
  return buffer;
}

// Numbers formatted and separated, for tables ("0.4  0.4  0.04").
template <class Range>
[[nodiscard]] std::string join(const Range& values, std::string_view separator = "  ",
                               int digits = 6) {
  std::string s;
  for (double v : values) {
    if (!s.empty()) s += separator;
    s += format(v, digits);
  }
  return s;
}

// The whole token as a finite number, or nothing ("1e-3" yes; "1e-3x", "nan", "inf", "" no).
[[nodiscard]] inline std::optional<double> parse_number(std::string_view text) {
  if (text.size() > 1 && text[0] == '+' && text[1] != '-' && text[1] != '+')
    text.remove_prefix(1);  // "+10" is ten (from_chars takes no sign but '-')
  double v = 0;
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, v);
  if (ec != std::errc() || ptr != end || !std::isfinite(v)) return std::nullopt;
  return v;
}

// A whole number written as decimal digits only ("010" is ten), or nullopt.
[[nodiscard]] inline std::optional<std::uint64_t> parse_whole(std::string_view text) {
  std::uint64_t v = 0;
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, v);
  if (text.empty() || ec != std::errc() || ptr != end) return std::nullopt;
  return v;
}

// A real number in [low, high] ((low, high] with low_open); CLI11 reports
// "--option: value V is outside ..." with V as typed.
[[nodiscard]] inline CLI::Validator real(double low, double high, bool low_open = false,
                                         std::string_view unit = "", bool high_open = false) {
  const std::string range = std::string(low_open ? "(" : "[") + format(low) + ", " + format(high) +
                            (high_open ? ")" : "]") + (unit.empty() ? "" : " ") + std::string(unit);
  return CLI::Validator(
      [=](std::string& text) -> std::string {
        const auto v = parse_number(text);
        if (!v) return "value " + text + " is not a finite number";
        if ((low_open ? !(*v > low) : !(*v >= low)) || (high_open ? !(*v < high) : *v > high))
          return "value " + text + " is outside " + range;
        return {};
      },
      range);
}

// A whole number in [low, high], written as digits.
[[nodiscard]] inline CLI::Validator whole(std::uint64_t low, std::uint64_t high) {
  const std::string range = "[" + std::to_string(low) + ", " + std::to_string(high) + "]";
  return CLI::Validator(
      [=](std::string& text) -> std::string {
        const auto parsed = parse_whole(text);
        const bool digits =
            !text.empty() && text.find_first_not_of("0123456789") == std::string::npos;
        if (!parsed)
          return "value " + text + (digits ? " is outside " + range : " is not a whole number");
        const std::uint64_t v = *parsed;
        if (v < low || v > high) return "value " + text + " is outside " + range;
        text = std::to_string(v);  // decimal for CLI11, which reads a leading 0 as octal
        return {};
      },
      "integer in " + range);
}

// Any finite number (the option names its unit and meaning in its description).
[[nodiscard]] inline CLI::Validator finite() {
  return CLI::Validator(
      [](std::string& text) -> std::string {
        return parse_number(text) ? std::string() : "value " + text + " is not a finite number";
      },
      "finite number");
}

// The value of an option as typed (for messages about combinations).
[[nodiscard]] inline std::string typed(const CLI::Option* o) {
  return o->get_name() + " " + (o->results().empty() ? std::string() : o->results().back());
}

// ---------------------------------------------------------------------------------------------
// The plant valve and the design valve.

// Why a design for `design` means nothing, from the validation of its verdict
// (design_digital_controller_params, design_valve_validation), in one line naming the design
// valve's field, or "" when it is sound.
[[nodiscard]] inline std::string design_error(Validation v, const ValveParams<double>& design,
                                              const TypedValues* typed = nullptr) {
  if (v) return "";
  const std::string_view field = v.field;
  if (field == "regulator.supply_v")
    return "design valve: regulator.supply_v = " + quoted(design, field, typed) +
           " V cannot drive spool.bias_current_a = " +
           quoted(design, "spool.bias_current_a", typed) +
           " A through regulator.resistance_ohm = " +
           quoted(design, "regulator.resistance_ohm", typed) + " ohm";
  if (field == "bias_current_a")  // the law's: I_0 above the drive's limit
    return "design valve: spool.bias_current_a = " + quoted(design, "spool.bias_current_a", typed) +
           " A is above the drive's current limit regulator.max_current_a = " +
           quoted(design, "regulator.max_current_a", typed) + " A";
  if (field == "natural_frequency_hz")
    return "design valve: no natural frequency from 20 Hz up gives the digital design valid gains "
           "and a stable loop";
  return "design valve: the digital design's " + std::string(field) + " is " + to_string(v.status);
}

// A design that works but misses the asked margins, in one line, or "".
[[nodiscard]] inline std::string design_warning(const DigitalDesignVerdict<double>& d,
                                                const ValveParams<double>& design) {
  if (!d.validation || d.margins_kept) return "";
  return "warning: design valve at " + format(design.flow.pressure_drop_pa / 1e5) +
         " bar: no natural frequency keeps GM >= 6 dB and PM >= 35 deg inside "
         "and beyond the lap; the nearest, " +
         format(d.target.natural_frequency_hz, 3) + " Hz, keeps GM " +
         format(d.margins.gain_margin_db, 2) + " dB, PM " + format(d.margins.phase_margin_deg, 2) +
         " deg";
}

// Warnings of a command, printed by run_tool (one line each, after the tool's name) only when the
// command succeeds, so that bad input stays one line on stderr.
[[nodiscard]] inline std::vector<std::string>& cli_warnings() {
  static std::vector<std::string> warnings;
  return warnings;
}

// Prints the warnings and forgets them: by run_tool, and by a command whose output is written
// before it fails (a report without its plots).
inline void print_warnings(std::string_view tool) {
  for (const std::string& w : cli_warnings())
    std::fprintf(stderr, "%.*s: %s\n", static_cast<int>(tool.size()), tool.data(), w.c_str());
  cli_warnings().clear();
}

// The files a command reads (valve files, merged shards): an output directory that holds one
// is refused, since replacing it would delete what the command was given.
[[nodiscard]] inline std::vector<fs::path>& cli_inputs() {
  static std::vector<fs::path> inputs;
  return inputs;
}

// List options whose values are one list (a predictor's eigenvalues, its l_d): CLI11 joins the
// values of two occurrences into one list, which would be a different design, so such an option
// is refused when given twice. Entries are (subcommand, option).
[[nodiscard]] inline std::vector<std::pair<std::string, std::string>>& list_options_given_once() {
  static std::vector<std::pair<std::string, std::string>> options;
  return options;
}

inline CLI::Option* given_once(const CLI::App& subcommand, CLI::Option* option) {
  list_options_given_once().emplace_back(subcommand.get_name(), option->get_name());
  return option;
}

// The message for such an option given twice in `argv` (subcommand first), empty when none is.
[[nodiscard]] inline std::string list_option_given_twice(int argc, char** argv) {
  if (argc < 2) return {};
  for (const auto& [subcommand, option] : list_options_given_once()) {
    if (subcommand != argv[1]) continue;
    int count = 0;
    for (int k = 2; k < argc; ++k) {
      const std::string_view token = argv[k];
      if (token == "--") break;
      if (token == option || (token.starts_with(option) && token[option.size()] == '=')) ++count;
    }
    if (count > 1)
      return option + " is given " + (count == 2 ? "twice" : std::to_string(count) + " times") +
             ": give its values once, in one list (the lists would be joined)";
  }
  return {};
}

inline void warn(std::string line) {
  auto& w = cli_warnings();
  if (std::find(w.begin(), w.end(), line) == w.end()) w.push_back(std::move(line));
}

// The digital design for `design` (design_digital_controller_params): false with `error` when it
// means nothing, a warning when it misses the margins.
[[nodiscard]] inline bool check_digital_design(const ValveParams<double>& design,
                                               std::string& error,
                                               const TypedValues* typed = nullptr) {
  DigitalDesignVerdict<double> verdict;
  const auto p = designed_digital_params(design, &verdict);  // the runs reuse it
  error = design_error(verdict.validation, design, typed);
  if (!error.empty()) return false;
  if (std::string w = design_warning(verdict, design); !w.empty()) warn(std::move(w));
  // The dither the design adds, as the coil must carry it (docs/MODEL.md §4.3): a triangle of
  // amplitude a at f_d on top of I_0 asks R̂·(I_0 + a) + 4·a·f_d·L̂ of the regulator's supply.
  if (design.inner_loop == InnerLoop::regulated_coil) {
    const auto& dither = p.law.dead_band.dither;
    const auto& r = design.regulator;
    const double f_hz = dither.frequency_hz(design.tick_s);
    const double a = dither.amplitude_a * inner_loop_gain(design, f_hz);
    const double need_v =
        r.resistance_ohm * (design.spool.bias_current_a + a) + 4 * a * f_hz * r.inductance_h;
    if (need_v > r.supply_v)
      warn("warning: design valve: the dither (" + format(a * 1e3, 3) + " mA at " +
           format(f_hz, 3) + " Hz in the coil, on " + format(design.spool.bias_current_a) +
           " A) asks " + format(need_v, 3) + " V of regulator.supply_v = " +
           quoted(design, "regulator.supply_v", typed) + " V: the bridge will sit at its supply");
  }
  // A dither too weak to break the spool loose (docs/MODEL.md §9): small signals stick and slip.
  const auto& dither = p.law.dead_band.dither;
  const double dither_force_n = dither_force_ripple_n(design, dither);
  if (dither.amplitude_a > 0 && dither_force_n < design.friction.stiction_n)
    warn("warning: design valve: the dither shakes the spool with " + format(dither_force_n, 3) +
         " N at " + format(dither.frequency_hz(design.tick_s), 3) +
         " Hz, below its breakaway force friction.stiction_n = " +
         quoted(design, "friction.stiction_n", typed) +
         " N: small signals (a 5 % sine) may stick and slip");
  const double spring_n_per_m = linearise(design, FlowRegion::inside_lap).stiffness_n_per_m;
  // The back-EMF under the regulator loads the spool (back_emf_load), which the margins' linear
  // model leaves out: beyond about 15 % of the spring at ω_n the loop degrades (docs/MODEL.md §9).
  if (const auto load = back_emf_load(drive_view(design)); !load.none()) {
    const double f_hz = verdict.target.natural_frequency_hz;
    const double share = std::abs(load.stiffness(f_hz)) / spring_n_per_m;
    if (share > 0.15)
      warn("warning: design valve at " + format(design.flow.pressure_drop_pa / 1e5) +
           " bar: the coil's back-EMF under the regulator (spool.force_per_"
           "current_n_per_a = " +
           quoted(design, "spool.force_per_current_n_per_a", typed) +
           " N/A) loads the spool with " + format(100 * share, 3) +
           " % of its spring at the design's " + format(f_hz, 3) +
           " Hz, which its margins leave out: the loop may ring or hunt");
  }
  // The current range must hold the spool at either end of its stroke: about I_0, the spring's
  // and the flow force's current at ±X_max and the dither's peak on I_ref (the dither keeps the
  // play open, so its mean needs no w/2).
  {
    const auto& q = p.law.flow_force;
    const double x_max = design.spool.max_position_m;
    const double hold_a = spring_n_per_m * x_max / design.spool.force_per_current_n_per_a +
                          q.current_per_position_a_per_m * std::max(0.0, x_max - q.lap_m) +
                          dither.amplitude_a;
    const double i_0 = design.spool.bias_current_a, i_max = p.law.max_current_a;
    const char* limit = design.drive_max_current_a() < design.current.max_current_a
                            ? "regulator.max_current_a"
                            : "current.max_current_a";
    const auto end = [&](bool up) {
      return (up ? "+" : "-") + quoted(design, "spool.max_position_m", typed) + " m takes " +
             format(up ? i_0 + hold_a : i_0 - hold_a, 4) +
             " A (spool.bias_current_a = " + quoted(design, "spool.bias_current_a", typed) +
             (up ? " A + " : " A - ") + format(hold_a, 4) +
             " A of spring, flow force and dither), " +
             (up ? std::string("above ") + limit + " = " + quoted(design, limit, typed) + " A"
                 : std::string("below 0 A"));
    };
    const bool up = i_0 + hold_a > i_max, down = i_0 - hold_a < 0;
    if (up || down)
      warn("warning: design valve at " + format(design.flow.pressure_drop_pa / 1e5) +
           " bar: holding the spool at " + (up ? end(true) : end(false)) +
           (up && down ? "; at " + end(false) : std::string()));
  }
  // The design slows its predictor for a noisy LVDT or a coarse ADC only as far as the margins
  // allow: say when they alone, through it, still put more chatter on I_ref than a coil can follow.
  const double chatter_a = verdict.noise_chatter_a;  // noise_to_current of the design
  const bool rounded = design.sensor.resolution_v > 0;
  if (chatter_a > max_noise_chatter_a<double>)
    warn("warning: design valve at " + format(design.flow.pressure_drop_pa / 1e5) +
         " bar: its sensor.noise_density_m_per_sqrt_hz = " +
         quoted(design, "sensor.noise_density_m_per_sqrt_hz", typed) +
         (rounded ? " and sensor.resolution_v = " + quoted(design, "sensor.resolution_v", typed)
                  : std::string()) +
         (rounded ? " put " : " puts ") + format(chatter_a * 1e3, 3) +
         " mA RMS of chatter on I_ref through the design, above the " +
         format(max_noise_chatter_a<double> * 1e3) + " mA a coil can follow (its predictor at " +
         format(verdict.target.predictor_speed, 3) +
         " of the default speed, as slow as the margins allow)");
  return true;
}

struct ValveOptions {
  std::string valve_file, design_file, current_loop, coil_commissioning;
  double pressure_bar = 20, design_pressure_bar = 20;
  unsigned substeps = 20;
  CLI::Option* pressure = nullptr;
  CLI::Option* design_pressure = nullptr;
  // What resolve() found: whether the valve files give the pressure drop themselves.
  mutable bool plant_file_sets_dp = false, design_file_sets_dp = false;
  // The design valve file's values as typed, for the design's messages.
  mutable TypedValues design_typed;
  CLI::Option* substeps_option = nullptr;

  void add(CLI::App& app, bool monte_carlo = false) {
    app.add_option("--valve", valve_file,
                   monte_carlo ? "the base valve the spread acts on (JSON, ehvalve-design valve "
                                 "--json shows every field); default the nominal valve"
                               : "the simulated valve, a JSON valve file (ehvalve-design valve "
                                 "--json shows every field); default the nominal valve")
        ->check(CLI::ExistingFile);
    app.add_option("--design-valve", design_file,
                   "the valve the controller is designed from (what the drive knows); default "
                   "the nominal valve, not the plant")
        ->check(CLI::ExistingFile);
    if (!monte_carlo)
      pressure = app.add_option("--pressure-bar", pressure_bar,
                                "the plant's pressure drop dp, bar; default the valve's (20)")
                     ->check(real(0, 500, false, "bar"));
    design_pressure =
        app.add_option("--design-pressure-bar", design_pressure_bar,
                       monte_carlo ? "the dp the design assumes, bar; default the design valve's "
                                     "(the sampled dp stays unknown to it)"
                                   : "the dp the design assumes, bar; default the design valve "
                                     "file's, else the plant's (a drive configured for its "
                                     "system's pressure)")
            ->check(real(0, 500, false, "bar"));
    app.add_option("--current-loop", current_loop,
                   "the inner loop: regulated_coil (default: the coil under the drive's current "
                   "regulator) or ideal (eq. 1's 0.2 ms delay, the paper's comparison)")
        ->check(CLI::IsMember({"regulated_coil", "ideal"}));
    app.add_option("--coil-commissioning", coil_commissioning,
                   "where the drive's current regulator takes its L from: measured (default: its "
                   "commissioning test at power-up) or datasheet (the design valve's "
                   "regulator.inductance_h)")
        ->check(CLI::IsMember({"measured", "datasheet"}));
    substeps_option = app.add_option("--substeps", substeps,
                                     "plant steps per control tick, default the valve's (20: 5 us)")
                          ->transform(whole(1, ValveParams<double>::max_substeps));
  }

  // --design-pressure-bar where only the digital design uses a pressure drop (its flow-force
  // feedforward): an error for the analogue and Tustin controllers, which would ignore it.
  [[nodiscard]] bool check_controller(ControllerKind kind, std::string& error) const {
    if (kind == ControllerKind::digital || design_pressure->count() == 0) return true;
    error = typed(design_pressure) +
            ": only the digital design uses the pressure (flow-force feedforward)";
    return false;
  }

  // The plant and the design valve: files over the nominal valve, then the options.
  [[nodiscard]] bool resolve(ValveParams<double>& plant, ValveParams<double>& design,
                             std::string& error, bool monte_carlo = false) const {
    plant = {};
    design = {};
    if (!valve_file.empty()) cli_inputs().emplace_back(valve_file);
    if (!design_file.empty()) cli_inputs().emplace_back(design_file);
    TypedValues plant_given, design_given;
    if (!valve_file.empty() && !read_valve_file(valve_file, plant, error, &plant_given))
      return false;
    if (!design_file.empty() && !read_valve_file(design_file, design, error, &design_given))
      return false;
    const auto sets_dp = [](const TypedValues& given) {
      return given.contains("flow.pressure_drop_pa");
    };
    plant_file_sets_dp = sets_dp(plant_given);
    if (pressure != nullptr && pressure->count() > 0)
      plant.flow.pressure_drop_pa = pressure_bar * 1e5;
    if (substeps_option->count() > 0) plant.substeps = substeps;
    design_file_sets_dp = sets_dp(design_given);
    design_typed = design_given;
    if (design_pressure->count() > 0)
      design.flow.pressure_drop_pa = design_pressure_bar * 1e5;
    else if (!monte_carlo && !design_file_sets_dp)
      design.flow.pressure_drop_pa = plant.flow.pressure_drop_pa;
    // The loop timing is the plant's (the drive knows its own tick); the current regulator, its
    // commissioning and the kind of inner loop are the drive's, so the plant runs the design
    // valve's regulator.
    design.tick_s = plant.tick_s;
    design.substeps = plant.substeps;
    if (!current_loop.empty())
      plant.inner_loop = current_loop == "ideal" ? InnerLoop::ideal : InnerLoop::regulated_coil;
    design.inner_loop = plant.inner_loop;
    if (!coil_commissioning.empty() && plant.inner_loop == InnerLoop::ideal) {
      error = "--coil-commissioning " + coil_commissioning +
              ": the ideal inner loop (--current-loop ideal) has no coil to commission";
      return false;
    }
    if (!coil_commissioning.empty())
      design.coil_commissioning = coil_commissioning == "datasheet" ? CoilCommissioning::datasheet
                                                                    : CoilCommissioning::measured;
    // The drive's own: its regulator, and the ADC it reads the LVDT through.
    const auto drives = [](std::string_view key) {
      return key.starts_with("regulator.") || key == "sensor.resolution_v";
    };
    // One line for the regulator's fields, one for the ADC's.
    for (const bool regulator : {true, false}) {
      std::string given, used;
      std::size_t count = 0;
      for (const auto& [key, text] : plant_given)
        if (drives(key) && key.starts_with("regulator.") == regulator &&
            field_text(plant, key) != field_text(design, key)) {
          given += (count == 0 ? "" : ", ") + key + " = " + text;
          used += (count++ == 0 ? "" : ", ") + key + " = " + quoted(design, key, &design_given);
        }
      if (count > 0)
        warn("warning: the --valve file's " + given + (count == 1 ? " is" : " are") +
             " not used: " +
             (regulator ? "the plant's coil runs under the drive's regulator"
                        : "the plant's LVDT is read through the drive's ADC") +
             ", the design valve's (" + used + "; give " + (count == 1 ? "it" : "them") +
             " in --design-valve)");
    }
    // The regulator's back-EMF feedforward needs a velocity, which the simulated drive does not
    // give it (measured and left off, docs/MODEL.md §2.1).
    if (design.regulator.back_emf_v_per_m_per_s > 0)
      warn("warning: design valve: regulator.back_emf_v_per_m_per_s = " +
           quoted(design, "regulator.back_emf_v_per_m_per_s", &design_given) +
           " is not used: the simulated drive feeds its regulator no spool velocity");
    plant.regulator = design.regulator;
    plant.sensor.resolution_v = design.sensor.resolution_v;
    // The plant's values as its file typed them, the drive's as the design valve's file did.
    TypedValues plant_typed = plant_given;
    for (const auto& [key, text] : design_given)
      if (drives(key)) plant_typed[key] = text;
    plant.coil_commissioning = design.coil_commissioning;
    if (const Validation v = plant.validate(); !v) {
      // The one cross-field check --substeps can fail: whole plant steps per PWM period.
      if (substeps_option->count() > 0 && std::string_view(v.field) == "coil.pwm_frequency_hz")
        error = typed(substeps_option) +
                ": the plant step (T/substeps) must divide the coil's PWM period "
                "(coil.pwm_frequency_hz)";
      else if (std::string_view(v.field).starts_with("regulator."))
        error = "plant valve under the drive's regulator (the design valve's): " +
                validation_text(plant, v, &plant_typed);
      else
        error = "plant valve: " + validation_text(plant, v, &plant_typed);
      return false;
    }
    if (const Validation v = design.validate(); !v) {
      error = "design valve: " + validation_text(design, v, &design_given);
      return false;
    }
    if (const double hot_ohm = plant.coil.resistance_at_temperature_ohm();
        plant.inner_loop == InnerLoop::regulated_coil &&
        !(plant.coil.supply_v > hot_ohm * plant.spool.bias_current_a))
      warn("warning: plant valve: coil.supply_v = " + quoted(plant, "coil.supply_v", &plant_typed) +
           " V drives at most " + format(plant.coil.supply_v / hot_ohm, 3) +
           " A through the coil's " + format(hot_ohm, 3) + " ohm at " +
           format(plant.coil.temperature_c) + " degC, not spool.bias_current_a = " +
           format(plant.spool.bias_current_a) + " A: the spool cannot be held at its centre");
    // A coil its supply cannot drive to I_0 is no valve to design any controller for.
    if (const Validation v = design_valve_validation(design); !v) {
      error = design_error(v, design, &design_given);
      return false;
    }
    return true;
  }
};

// The ticks of `duration_s` at `tick_s`, or an error naming `what` when it exceeds the bound
// (before anything is allocated: a trace holds 64 bytes per tick, its CSV about 100).
inline constexpr double max_run_ticks = 2e6;

[[nodiscard]] inline bool check_ticks(double duration_s, double tick_s, std::string_view what,
                                      std::string& error) {
  const double ticks = duration_s / tick_s;
  if (!(ticks <= max_run_ticks)) {
    error = std::string(what) + " needs " + format(duration_s) + " s of simulation (" +
            format(ticks, 3) + " ticks), above the " + format(max_run_ticks, 3) + "-tick bound";
    return false;
  }
  return true;
}

// The plant steps `seconds` of simulation take (ticks x substeps), or an error naming `what` when
// they exceed the bound: a bound on time, which --substeps multiplies (the bound's steps take
// about half a minute on one core). A report or a Monte Carlo run is bounded by its own cost at
// the nominal substeps where that is more, so that only --substeps can exceed it.
inline constexpr double max_plant_steps = 4e8;

[[nodiscard]] inline bool check_plant_steps(double seconds, const ValveParams<double>& plant,
                                            std::string_view what, std::string& error,
                                            bool at_least_nominal_substeps = false) {
  const double steps = seconds / plant.tick_s * plant.substeps;
  const double nominal = seconds / plant.tick_s * ValveParams<double>{}.substeps;
  const double bound =
      at_least_nominal_substeps ? std::max(max_plant_steps, nominal) : max_plant_steps;
  if (!(steps <= bound)) {
    error = std::string(what) + " needs " + format(steps, 10) + " plant steps (" +
            format(seconds, 10) + " s at substeps = " + std::to_string(plant.substeps) +
            "), above the " + format(bound, 3) + "-step bound (lower --substeps)";
    return false;
  }
  return true;
}

// ---------------------------------------------------------------------------------------------
// An output directory that appears complete or not at all: the files are written into a
// staging directory beside it, which replaces it on commit(); on failure (or an exception)
// the staging directory and any parent created for it are removed.

// `inner` is `outer` or below it (both made absolute and normalised).
[[nodiscard]] inline bool is_within(const fs::path& inner, const fs::path& outer) {
  std::error_code ec;
  const fs::path a = fs::weakly_canonical(fs::absolute(inner, ec), ec);
  const fs::path b = fs::weakly_canonical(fs::absolute(outer, ec), ec);
  auto i = a.begin();
  for (const fs::path& part : b) {
    if (part.empty()) continue;  // a trailing separator
    if (i == a.end() || *i != part) return false;
    ++i;
  }
  return true;
}

class StagedDirectory {
 public:
  StagedDirectory() = default;
  StagedDirectory(const StagedDirectory&) = delete;
  StagedDirectory& operator=(const StagedDirectory&) = delete;
  ~StagedDirectory() { discard(); }

  [[nodiscard]] bool open(const fs::path& final_dir, std::string& error) {
    if (final_dir.empty()) {
      error = "--out: an empty path";
      return false;
    }
    final_ = final_dir.lexically_normal();
    if (final_.filename().empty()) final_ = final_.parent_path();
    std::error_code ec;
    if (fs::exists(final_, ec) && !fs::is_directory(final_, ec)) {
      error = "--out " + final_dir.string() + " exists and is not a directory";
      return false;
    }
    if (fs::is_symlink(final_, ec)) {
      error = "--out " + final_dir.string() + " is a symbolic link (give the directory itself)";
      return false;
    }
    if (is_within(fs::current_path(ec), final_)) {
      error = "--out " + final_dir.string() + " holds the working directory";
      return false;
    }
    // Only an earlier output is replaced: one of the tools' JSON files, and nothing but what the
    // tools write (their files at the top, and in their folders files of the kinds they write);
    // a directory holding anything else is the user's.
    if (fs::is_directory(final_, ec) && !fs::is_empty(final_, ec)) {
      struct Entry {
        std::string_view name;
        bool result;                // one of the JSON files every output holds one of
        std::string_view contents;  // a folder: the extension of its files; "" a file
      };
      constexpr Entry ours[] = {
          {"metrics.json", true, ""},    {"report.json", true, ""}, {"bode.json", true, ""},
          {"montecarlo.json", true, ""}, {"trace.csv", false, ""},  {"feedback.csv", false, ""},
          {"traces", false, ".csv"},     {"psd", false, ".csv"},    {"bode", false, ".json"},
          {"plots", false, ".png"},      {"worst", false, ".csv"}};
      bool has_result = false;
      std::string foreign;
      for (fs::directory_iterator it(final_, ec), end; !ec && it != end; it.increment(ec)) {
        const std::string name = it->path().filename().string();
        const Entry* e = nullptr;
        for (const Entry& o : ours)
          if (o.name == name) e = &o;
        bool fits = e != nullptr && !it->is_symlink(ec) &&
                    (e->contents.empty() ? it->is_regular_file(ec) : it->is_directory(ec));
        if (fits && !e->contents.empty())
          for (fs::directory_iterator f(it->path(), ec); fits && !ec && f != end; f.increment(ec))
            fits = f->is_regular_file(ec) && !f->is_symlink(ec) &&
                   f->path().extension() == e->contents;
        if (fits) has_result = has_result || e->result;
        if (!fits && foreign.empty()) foreign = name;
      }
      if (!has_result || !foreign.empty()) {
        error = "--out " + final_dir.string() + " exists and is not an output of these tools (" +
                (foreign.empty() ? std::string("no metrics.json, report.json, bode.json or "
                                               "montecarlo.json")
                                 : foreign + " is not what they write") +
                "): remove it or choose another";
        return false;
      }
    }
    for (const fs::path& input : cli_inputs())
      if (is_within(input, final_)) {
        error = "--out " + final_dir.string() + " holds the input " + input.string() +
                ", which replacing it would delete";
        return false;
      }
    fs::path parent = final_.has_parent_path() ? final_.parent_path() : fs::path(".");
    for (fs::path p = parent; !p.empty() && !fs::exists(p, ec); p = p.parent_path()) created_ = p;
    fs::create_directories(parent, ec);
    const std::string prefix = "." + final_.filename().string() + ".tmp-";
    remove_stale(parent, prefix);
    staging_ = parent / (prefix + std::to_string(::getpid()));
    fs::remove_all(staging_, ec);
    if (!fs::create_directory(staging_, ec)) {
      error = "--out " + final_dir.string() + ": cannot create a directory in " + parent.string();
      discard();
      return false;
    }
    return true;
  }

  // Staging directories of this output left by runs that were killed (their process is gone).
  static void remove_stale(const fs::path& parent, const std::string& prefix) {
    std::error_code ec;
    for (fs::directory_iterator it(parent, ec), end; !ec && it != end; it.increment(ec)) {
      const std::string name = it->path().filename().string();
      if (name.size() <= prefix.size() || name.compare(0, prefix.size(), prefix) != 0) continue;
      long pid = 0;
      const char* first = name.data() + prefix.size();
      const auto [rest, bad] = std::from_chars(first, name.data() + name.size(), pid);
      if (bad != std::errc{} || rest != name.data() + name.size() || pid <= 0) continue;
      if (::kill(static_cast<pid_t>(pid), 0) == -1 && errno == ESRCH) {
        std::error_code ignored;
        fs::remove_all(it->path(), ignored);
      }
    }
  }

  // Where to write now.
  [[nodiscard]] const fs::path& path() const noexcept { return staging_; }
  // Where the files will be.
  [[nodiscard]] const fs::path& final_path() const noexcept { return final_; }

  [[nodiscard]] bool commit(std::string& error) {
    std::error_code ec;
    const fs::path old = staging_.parent_path() /
                         ("." + final_.filename().string() + ".old-" + std::to_string(::getpid()));
    const bool had = fs::exists(final_, ec);
    if (had) fs::rename(final_, old, ec);
    if (!ec) fs::rename(staging_, final_, ec);
    if (ec) {
      if (had && fs::exists(old)) fs::rename(old, final_, ec);
      error = "cannot move the output into " + final_.string();
      return false;
    }
    fs::remove_all(old, ec);
    committed_ = true;
    return true;
  }

 private:
  void discard() noexcept {
    if (committed_ || staging_.empty()) return;
    std::error_code ec;
    fs::remove_all(staging_, ec);
    if (!created_.empty()) fs::remove_all(created_, ec);
    staging_.clear();
  }

  fs::path final_, staging_, created_;
  bool committed_ = false;
};

// ---------------------------------------------------------------------------------------------
// The tools' main: `tool <subcommand> [options]`. Each of Commands adds its subcommand with
// add(app), and its callback leaves the exit status in `result`. Help goes to stdout with exit
// 0; bad input is one line on stderr and exit 2; an internal error one line and exit 1.

template <class... Commands>
int run_tool(std::string_view tool, const std::string& description,
             std::string_view out_of_memory_hint, int argc, char** argv) {
  try {
    CLI::App app(description, std::string(tool));
    app.require_subcommand(1, 1);
    std::tuple<Commands...> commands;
    std::apply([&app](auto&... c) { (c.add(app), ...); }, commands);
    if (const std::string twice = list_option_given_twice(argc, argv); !twice.empty())
      return fail(tool, twice);
    try {
      app.parse(argc, argv);
    } catch (const CLI::CallForHelp&) {
      std::fputs(app.help().c_str(), stdout);
      return 0;
    } catch (const CLI::ParseError& e) {
      if (argc > 1 && argv[1][0] != '-' && app.get_subcommands().empty())
        return fail(tool, "unknown subcommand '" + std::string(argv[1]) + "' (see --help)");
      return fail(tool, e.what());
    }
    int result = 0;
    std::apply([&result](const auto&... c) { ((result = result != 0 ? result : c.result), ...); },
               commands);
    // A full disk or a closed pipe must not pass for a valve file written.
    if (result == 0 && (std::fflush(stdout) != 0 || std::ferror(stdout)))
      return fail(tool, "cannot write the standard output") - 1;
    if (result == 0) print_warnings(tool);
    return result;
  } catch (const std::bad_alloc&) {
    return fail(tool, "out of memory (" + std::string(out_of_memory_hint) + ")") - 1;
  } catch (const std::exception& e) {
    return fail(tool, std::string("internal error: ") + e.what()) - 1;
  }
}

}  // namespace ehvalve::cli
