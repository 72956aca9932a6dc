// Valve files of the tools: JSON mirroring ValveParams (nested objects with its field names, SI
// units), read and written through sim/valve_fields.hpp's table. A file may give only some
// fields; the others keep the valve it is read over (the nominal one). Tools only: the firmware
// headers never see nlohmann-json.
#pragma once
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include <ehvalve/plant/valve_params.hpp>
#include <ehvalve/sim/valve_fields.hpp>

namespace ehvalve::cli {

using Json = nlohmann::ordered_json;

// nlohmann's message without its "[json.exception.parse_error.101] " tag.
[[nodiscard]] inline std::string json_message(const Json::exception& e) {
  const std::string what = e.what();
  const std::size_t tag =
      what.starts_with("[json.exception.") ? what.find("] ") : std::string::npos;
  return tag == std::string::npos ? what : what.substr(tag + 2);
}

// The deepest nesting of objects and arrays in JSON `text` (strings skipped): checked before a
// parse, whose recursion a file of 80000 brackets overflowed.
[[nodiscard]] inline std::size_t json_depth(std::string_view text) {
  std::size_t depth = 0, deepest = 0;
  bool in_string = false, escaped = false;
  for (const char c : text) {
    if (in_string) {
      if (escaped)
        escaped = false;
      else if (c == '\\')
        escaped = true;
      else if (c == '"')
        in_string = false;
    } else if (c == '"') {
      in_string = true;
    } else if (c == '{' || c == '[') {
      deepest = std::max(deepest, ++depth);
    } else if ((c == '}' || c == ']') && depth > 0) {
      --depth;
    }
  }
  return deepest;
}
inline constexpr std::size_t max_json_depth = 64;

namespace valve_file_detail {

[[nodiscard]] inline std::string joined(std::string_view prefix, std::string_view key) {
  return prefix.empty() ? std::string(key) : std::string(prefix) + "." + std::string(key);
}

// Some field's path starts with "prefix.": prefix names an object of the file.
[[nodiscard]] inline bool is_object_path(std::string_view prefix) {
  for (const ValveField<double>& f : valve_fields<double>())
    if (f.path.size() > prefix.size() && f.path.starts_with(prefix) && f.path[prefix.size()] == '.')
      return true;
  return false;
}

[[nodiscard]] inline bool read_object(const Json& object, std::string_view prefix,
                                      ValveParams<double>& valve, std::string& error,
                                      std::vector<std::string>* given) {
  for (const auto& [key, value] : object.items()) {
    const std::string path = joined(prefix, key);
    if (value.is_object()) {
      if (find_valve_field<double>(path) != nullptr) {
        error = path + " = " + value.dump() + ": expected a number (SI units)";
        return false;
      }
      if (!is_object_path(path)) {
        error = "unknown key " + path + " (ehvalve-design valve --json lists every key)";
        return false;
      }
      if (!read_object(value, path, valve, error, given)) return false;
      continue;
    }
    const ValveField<double>* f = find_valve_field<double>(path);
    if (f == nullptr) {
      error = is_object_path(path)
                  ? path + " = " + value.dump() + ": expected an object"
                  : "unknown key " + path + " (ehvalve-design valve --json lists every key)";
      return false;
    }
    const auto is_real = [](const Json& j) { return j.is_number(); };
    switch (f->kind) {
      case FieldKind::number:
        if (!is_real(value)) {
          error = path + " = " + value.dump() + ": expected a number (SI units)";
          return false;
        }
        f->number(valve) = value.get<double>();
        break;
      case FieldKind::count:
        if (!value.is_number_unsigned() ||
            value.get<unsigned long long>() > std::numeric_limits<unsigned>::max()) {
          error = path + " = " + value.dump() + ": expected a whole number";
          return false;
        }
        f->count(valve) = static_cast<unsigned>(value.get<unsigned long long>());
        break;
      case FieldKind::numbers: {
        bool ok = value.is_array() && value.size() == f->size;
        for (std::size_t k = 0; ok && k < f->size; ++k) ok = is_real(value[k]);
        if (!ok) {
          error = path + " = " + value.dump() + ": expected an array of " +
                  std::to_string(f->size) + " numbers";
          return false;
        }
        for (std::size_t k = 0; k < f->size; ++k) f->numbers(valve)[k] = value[k].get<double>();
        break;
      }
    }
    if (given != nullptr) given->push_back(path);
  }
  return true;
}

}  // namespace valve_file_detail

// The value of field `path` as JSON text (for messages), "?" for an unknown path.
[[nodiscard]] inline std::string field_text(const ValveParams<double>& valve,
                                            std::string_view path) {
  ValveParams<double> v = valve;
  const ValveField<double>* f = find_valve_field<double>(path);
  if (f == nullptr) return "?";
  if (f->kind == FieldKind::count) return std::to_string(f->count(v));
  if (f->kind == FieldKind::number) return Json(f->number(v)).dump();
  Json a = Json::array();
  for (std::size_t k = 0; k < f->size; ++k) a.push_back(f->numbers(v)[k]);
  return a.dump();
}

// What a rule that involves other fields asks (ValveParams::validate), with their values, so
// that a message names the field checked and what it was checked against; "" for the others.
[[nodiscard]] inline std::string cross_field_rule(const ValveParams<double>& valve,
                                                  std::string_view field) {
  const auto f = [&](std::string_view path) {
    return std::string(path) + " = " + field_text(valve, path);
  };
  const auto pwm_in_range = [&](std::string_view path) {
    const double hz = Json::parse(field_text(valve, path)).get<double>();
    return hz >= 100 && hz <= 1e6;
  };
  if (field == "coil.pwm_frequency_hz")
    return pwm_in_range(field)
               ? "a whole number of PWM periods per tick (" + f("tick_s") +
                     " s), and of plant steps per period (" + f("substeps") + " per tick)"
               : "from 100 Hz to 1 MHz";
  if (field == "regulator.pwm_frequency_hz")
    return pwm_in_range(field) ? "equal to " + f("coil.pwm_frequency_hz") : "from 100 Hz to 1 MHz";
  if (field == "regulator.bandwidth_hz")
    return "above 0 and at most a tenth of " + f("regulator.pwm_frequency_hz");
  if (field == "regulator.disturbance_bandwidth_hz")
    return "from 0 to " + f("regulator.bandwidth_hz");
  if (field == "regulator.resistance_ohm")
    return "above 0, below 1000 and at most regulator.inductance_h x regulator.pwm_frequency_hz "
           "(" +
           field_text(valve, "regulator.inductance_h") + " x " +
           field_text(valve, "regulator.pwm_frequency_hz") + ")";
  if (field == "spool.min_position_m") return "from -1 to 0 and below " + f("spool.max_position_m");
  if (field == "spool.bias_current_a") return "above 0 and at most " + f("current.max_current_a");
  if (field == "hysteresis.dead_band_width_a") return "from 0 to " + f("current.max_current_a");
  if (field == "friction.stiction_n") return "from " + f("friction.coulomb_n") + " to 1e+30";
  if (field == "sensor.bias_v") return "from -sensor.saturation_v to " + f("sensor.saturation_v");
  if (field == "sensor.ripple_amplitude_v") return "from 0 to " + f("sensor.saturation_v");
  if (field == "flow.lap_m")
    return "from 0 to " + f("spool.max_position_m") + "; an underlapped spool is not modelled";
  return "";
}

// What field's own interval asks ("above 0 and at most 0.01"), from the ranges() tables that
// validate() checks; "" for a field none of them holds.
[[nodiscard]] inline std::string range_rule(const ValveParams<double>& valve,
                                            std::string_view field) {
  if (field == "substeps")
    return "a whole number from 1 to " + std::to_string(ValveParams<double>::max_substeps);
  const auto number = [](double x) {
    char text[32];
    std::snprintf(text, sizeof text, "%.6g", x);
    return std::string(text);
  };
  const auto rule = [&](const FieldRange<double>& r) {
    std::string out = (r.low_open ? "above " : r.high_open ? "at least " : "from ") + number(r.low);
    if (!r.low_open && !r.high_open) return out + " to " + number(r.high);
    return out + (r.high_open ? " and below " : " and at most ") + number(r.high);
  };
  for (const FieldRange<double>& r : valve.ranges())
    if (field == r.name) return rule(r);
  for (const FieldRange<double>& r : valve.coil.ranges())
    if (field == r.name) return rule(r);
  if (field.starts_with("regulator."))
    for (const FieldRange<double>& r : valve.regulator.ranges())
      if (field.substr(10) == r.name) return rule(r);
  return "";
}

// "friction.coulomb_n = -1 is out of range (at least 0)" for a failed ValveParams::validate(),
// with what the field's range or a cross-field rule asks: "(at least friction.coulomb_n = 0.5)".
[[nodiscard]] inline std::string validation_text(const ValveParams<double>& valve, Validation v) {
  std::string rule = v.status == Status::out_of_range ? cross_field_rule(valve, v.field) : "";
  if (rule.empty() && v.status == Status::out_of_range) rule = range_rule(valve, v.field);
  return std::string(v.field) + " = " + field_text(valve, v.field) + " is " + to_string(v.status) +
         (rule.empty() ? "" : " (" + rule + ")");
}

// `valve` with the fields given in JSON `text` (`source` names it in messages), validated; the
// key paths given are appended to `given`. A key given twice in one object is refused (JSON leaves
// which one counts to the parser).
[[nodiscard]] inline bool parse_valve_json(std::string_view text, std::string_view source,
                                           ValveParams<double>& valve, std::string& error,
                                           std::vector<std::string>* given = nullptr) {
  const std::string where = "valve file " + std::string(source) + ": ";
  if (const std::size_t nul = text.find('\0'); nul != std::string_view::npos) {
    error = where + "a NUL byte at offset " + std::to_string(nul) + " (not a text file)";
    return false;
  }
  if (json_depth(text) > max_json_depth) {
    error = where + "nested deeper than " + std::to_string(max_json_depth) + " levels";
    return false;
  }
  std::string duplicate;                    // the first key path given twice
  std::vector<std::set<std::string>> keys;  // the keys seen in each open object
  std::vector<std::string> path;            // the key that opened each open object
  std::string last_key;
  const auto watch = [&](int, Json::parse_event_t event, Json& parsed) {
    if (event == Json::parse_event_t::object_start) {
      keys.emplace_back();
      path.push_back(last_key);
    } else if (event == Json::parse_event_t::object_end) {
      keys.pop_back();
      path.pop_back();
    } else if (event == Json::parse_event_t::key) {
      last_key = parsed.get<std::string>();
      if (!keys.back().insert(last_key).second && duplicate.empty()) {
        for (std::size_t i = 1; i < path.size(); ++i) duplicate += path[i] + ".";
        duplicate += last_key;
      }
    }
    return true;
  };
  Json j;
  try {
    j = Json::parse(text, watch);
  } catch (const Json::out_of_range& e) {
    // A number beyond a double (1e400): named by its key path, quoted as typed.
    std::string field;
    for (std::size_t i = 1; i < path.size(); ++i) field += path[i] + ".";
    field += last_key;
    const std::string what = e.what();
    const std::size_t open = what.find('\''), close = what.rfind('\'');
    const std::string typed =
        open < close ? what.substr(open + 1, close - open - 1) : std::string("the number");
    error = where + (find_valve_field<double>(field) == nullptr
                         ? "unknown key " + field + " (ehvalve-design valve --json lists every key)"
                         : field + " = " + typed + " is out of range (beyond a double's 1.8e308)");
    return false;
  } catch (const Json::exception& e) {
    error = where + json_message(e);
    return false;
  }
  if (!duplicate.empty()) {
    error = where + "key " + duplicate + " is given twice";
    return false;
  }
  if (!j.is_object()) {
    error = where + "expected a JSON object with the fields of ValveParams";
    return false;
  }
  ValveParams<double> v = valve;
  if (!valve_file_detail::read_object(j, "", v, error, given)) {
    error = where + error;
    return false;
  }
  if (const Validation ok = v.validate(); !ok) {
    error = where + validation_text(v, ok);
    return false;
  }
  valve = v;
  return true;
}

// Reads file `path` over `valve` (the fields it does not give stay), validated. Only a regular
// file of at most max_valve_file_bytes is read (a device or a FIFO would never end).
inline constexpr std::uintmax_t max_valve_file_bytes = 1 << 20;  // a full valve file is ~2 KB

[[nodiscard]] inline bool read_valve_file(const std::string& path, ValveParams<double>& valve,
                                          std::string& error,
                                          std::vector<std::string>* given = nullptr) {
  std::error_code ec;
  if (std::filesystem::exists(path, ec) && !std::filesystem::is_regular_file(path, ec)) {
    error = "valve file " + path + ": not a regular file";
    return false;
  }
  if (const std::uintmax_t bytes = std::filesystem::file_size(path, ec);
      !ec && bytes > max_valve_file_bytes) {
    error = "valve file " + path + ": " + std::to_string(bytes) + " bytes, above the " +
            std::to_string(max_valve_file_bytes) + " a valve file may hold";
    return false;
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    error = "valve file " + path + ": cannot be read";
    return false;
  }
  std::ostringstream text;
  text << in.rdbuf();
  return parse_valve_json(text.str(), path, valve, error, given);
}

// Every field of `valve`, nested by key path, SI units.
[[nodiscard]] inline Json valve_json(const ValveParams<double>& valve) {
  ValveParams<double> v = valve;
  Json out = Json::object();
  for (const ValveField<double>& f : valve_fields<double>()) {
    Json* node = &out;
    std::string_view rest = f.path;
    for (std::size_t dot = rest.find('.'); dot != std::string_view::npos; dot = rest.find('.')) {
      node = &(*node)[std::string(rest.substr(0, dot))];
      rest = rest.substr(dot + 1);
    }
    Json& leaf = (*node)[std::string(rest)];
    if (f.kind == FieldKind::number) {
      leaf = f.number(v);
    } else if (f.kind == FieldKind::count) {
      leaf = f.count(v);
    } else {
      leaf = Json::array();
      for (std::size_t k = 0; k < f.size; ++k) leaf.push_back(f.numbers(v)[k]);
    }
  }
  return out;
}

}  // namespace ehvalve::cli
