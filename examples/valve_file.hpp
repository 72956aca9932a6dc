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
#include <map>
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

// The values a valve file gave, by key path, as typed ("1e3", not the 1000.0 read): what its
// messages quote.
using TypedValues = std::map<std::string, std::string, std::less<>>;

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

// `value` at `path` for a message: as typed where it is a number or an array of numbers.
[[nodiscard]] inline std::string shown(const Json& value, const std::string& path,
                                       const TypedValues& typed) {
  bool numbers = value.is_number() || value.is_array();
  for (const Json& e : value.is_array() ? value : Json::array()) numbers = numbers && e.is_number();
  const auto it = typed.find(path);
  return numbers && it != typed.end() ? it->second : value.dump();
}

// Reads `object` (the file's, or its part at key path `prefix`) into `valve`; the fields read are
// added to `given` with their text as typed.
[[nodiscard]] inline bool read_object(const Json& object, std::string_view prefix,
                                      const TypedValues& typed, ValveParams<double>& valve,
                                      std::string& error, TypedValues* given) {
  for (const auto& [key, value] : object.items()) {
    const std::string path = joined(prefix, key);
    if (value.is_object()) {
      if (find_valve_field<double>(path) != nullptr) {
        error = path + " = " + shown(value, path, typed) + ": expected a number (SI units)";
        return false;
      }
      if (!is_object_path(path)) {
        error = "unknown key " + path + " (ehvalve-design valve --json lists every key)";
        return false;
      }
      if (!read_object(value, path, typed, valve, error, given)) return false;
      continue;
    }
    const ValveField<double>* f = find_valve_field<double>(path);
    if (f == nullptr) {
      error = is_object_path(path)
                  ? path + " = " + shown(value, path, typed) + ": expected an object"
                  : "unknown key " + path + " (ehvalve-design valve --json lists every key)";
      return false;
    }
    const auto is_real = [](const Json& j) { return j.is_number(); };
    switch (f->kind) {
      case FieldKind::number:
        if (!is_real(value)) {
          error = path + " = " + shown(value, path, typed) + ": expected a number (SI units)";
          return false;
        }
        f->number(valve) = value.get<double>();
        break;
      case FieldKind::count:
        // -0 is a signed zero to the parser: a whole number all the same.
        if (!value.is_number_integer() || value.get<long long>() < 0 ||
            value.get<unsigned long long>() > std::numeric_limits<unsigned>::max()) {
          error = path + " = " + shown(value, path, typed) + ": expected a whole number";
          return false;
        }
        f->count(valve) = static_cast<unsigned>(value.get<unsigned long long>());
        break;
      case FieldKind::numbers: {
        bool ok = value.is_array() && value.size() == f->size;
        for (std::size_t k = 0; ok && k < f->size; ++k) ok = is_real(value[k]);
        if (!ok) {
          error = path + " = " + shown(value, path, typed) + ": expected an array of " +
                  std::to_string(f->size) + " numbers";
          return false;
        }
        for (std::size_t k = 0; k < f->size; ++k) f->numbers(valve)[k] = value[k].get<double>();
        break;
      }
    }
    if (given != nullptr) (*given)[path] = shown(value, path, typed);
  }
  return true;
}

}  // namespace valve_file_detail

// One pass over a valve file's JSON through nlohmann's SAX interface, before it is read: each
// number as typed, by key path ("1e3", "[0, 2e-3, 0]" for an array), for messages; the first key
// path given twice, in one object or nested and dotted (JSON leaves which one counts to the
// parser); and a message for the
// first error, naming the key path where it can.
class ValveFileScan {
 public:
  using number_integer_t = Json::number_integer_t;
  using number_unsigned_t = Json::number_unsigned_t;
  using number_float_t = Json::number_float_t;
  using string_t = Json::string_t;
  using binary_t = Json::binary_t;

  bool null() { return value(); }
  bool boolean(bool) { return value(); }
  bool number_integer(number_integer_t v) { return value() && number(std::to_string(v)); }
  bool number_unsigned(number_unsigned_t v) { return value() && number(std::to_string(v)); }
  bool number_float(number_float_t, const string_t& typed) { return value() && number(typed); }
  bool string(string_t&) { return value(); }
  bool binary(binary_t&) { return value(); }
  bool start_object(std::size_t) {
    if (!value()) return false;
    open_.push_back({value_path(), false, {}, 0});
    return true;
  }
  bool key(string_t& key) {
    open_.back().key = key;
    return true;
  }
  bool end_object() {
    open_.pop_back();
    return true;
  }
  bool start_array(std::size_t) {
    if (!value()) return false;
    const std::string path = value_path();
    typed_[path] = "[";
    open_.push_back({path, true, {}, 0});
    return true;
  }
  bool end_array() {
    typed_[open_.back().path] += "]";
    open_.pop_back();
    return true;
  }
  bool parse_error(std::size_t, const std::string& token, const Json::exception& e) {
    constexpr int number_overflow = 406;  // nlohmann's out_of_range.406: beyond a double (1e400)
    const std::string field = value_path();
    const bool element = !open_.empty() && open_.back().array;
    if (e.id != number_overflow)
      error_ = json_message(e);
    else if (!element && valve_file_detail::is_object_path(field))
      error_ = field + " = " + token + ": expected an object";
    else if (find_valve_field<double>(field) == nullptr)
      error_ = "unknown key " + field + " (ehvalve-design valve --json lists every key)";
    else
      error_ = field + (element ? "[" + std::to_string(open_.back().elements) + "]" : "") + " = " +
               token + " is out of range (beyond a double's 1.8e308)";
    return false;
  }

  // Why the scan stopped.
  [[nodiscard]] const std::string& error() const noexcept { return error_; }
  // The numbers as typed, by key path.
  [[nodiscard]] const TypedValues& typed() const noexcept { return typed_; }

 private:
  struct Open {  // an object or an array not yet closed
    std::string path;
    bool array;
    std::string key;       // an object's last key
    std::size_t elements;  // an array's elements so far
  };
  // The key path of the value that comes next (an array's element: the array's).
  [[nodiscard]] std::string value_path() const {
    if (open_.empty()) return "";
    const Open& o = open_.back();
    return o.array ? o.path : valve_file_detail::joined(o.path, o.key);
  }
  // A value starts: an array's element is counted; a key path given twice, in one object or once
  // nested and once dotted ({"sensor": {"bias_v": 0}, "sensor.bias_v": 1}), is refused.
  bool value() {
    if (open_.empty()) return true;
    if (open_.back().array) {
      ++open_.back().elements;
      return true;
    }
    if (paths_.insert(value_path()).second) return true;
    error_ = "key " + value_path() + " is given twice";
    return false;
  }
  bool number(const std::string& typed) {
    std::string& text = typed_[value_path()];
    if (!open_.empty() && open_.back().array)
      text += (text.size() > 1 ? ", " : "") + typed;
    else
      text = typed;
    return true;
  }

  std::vector<Open> open_;
  std::set<std::string> paths_;  // the key paths of the values given, nested or dotted
  TypedValues typed_;
  std::string error_;
};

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

// The value of field `path` for a message: as a valve file typed it (`typed`, from
// parse_valve_json) while the field still holds that value (an option may have replaced it),
// else field_text.
[[nodiscard]] inline std::string quoted(const ValveParams<double>& valve, std::string_view path,
                                        const TypedValues* typed) {
  const std::string text = field_text(valve, path);
  const auto it = typed == nullptr ? TypedValues::const_iterator{} : typed->find(path);
  if (typed == nullptr || it == typed->end()) return text;
  const auto numbers = [](const Json& j) {
    std::vector<double> out;
    for (const Json& e : j.is_array() ? j : Json::array({j}))
      out.push_back(e.is_number() ? e.get<double>() : std::numeric_limits<double>::quiet_NaN());
    return out;
  };
  const Json as_typed = Json::parse(it->second, nullptr, false);
  const Json as_read = Json::parse(text, nullptr, false);
  return !as_typed.is_discarded() && !as_read.is_discarded() &&
                 numbers(as_typed) == numbers(as_read)
             ? it->second
             : text;
}

// What a rule that involves other fields asks (ValveParams::validate), with their values, so
// that a message names the field checked and what it was checked against; "" for the others.
[[nodiscard]] inline std::string cross_field_rule(const ValveParams<double>& valve,
                                                  std::string_view field,
                                                  const TypedValues* typed = nullptr) {
  const auto f = [&](std::string_view path) {
    return std::string(path) + " = " + quoted(valve, path, typed);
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
           quoted(valve, "regulator.inductance_h", typed) + " x " +
           quoted(valve, "regulator.pwm_frequency_hz", typed) + ")";
  if (field == "spool.min_position_m") return "from -1 to 0 and below " + f("spool.max_position_m");
  if (field == "spool.bias_current_a") return "above 0 and at most " + f("current.max_current_a");
  if (field == "hysteresis.dead_band_width_a") return "from 0 to " + f("current.max_current_a");
  if (field == "friction.stiction_n") return "from " + f("friction.coulomb_n") + " to 1e+30";
  if (field == "sensor.bias_v") return "from -sensor.saturation_v to " + f("sensor.saturation_v");
  if (field == "sensor.ripple_amplitude_v") return "from 0 to " + f("sensor.saturation_v");
  if (field == "sensor.resolution_v") return "0 for an exact reading, else from 1e-9 to 1";
  if (field == "flow.lap_m")
    return "from 0 to below " + f("spool.max_position_m") +
           "; an underlapped spool is not modelled";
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
// Values are quoted as `typed` (parse_valve_json's) gives them.
[[nodiscard]] inline std::string validation_text(const ValveParams<double>& valve, Validation v,
                                                 const TypedValues* typed = nullptr) {
  std::string rule =
      v.status == Status::out_of_range ? cross_field_rule(valve, v.field, typed) : "";
  if (rule.empty() && v.status == Status::out_of_range) rule = range_rule(valve, v.field);
  return std::string(v.field) + " = " + quoted(valve, v.field, typed) + " is " +
         to_string(v.status) + (rule.empty() ? "" : " (" + rule + ")");
}

// `valve` with the fields given in JSON `text` (`source` names it in messages), validated; the
// fields given are added to `given` with their values as typed. A key path given twice is
// refused (JSON leaves which one counts to the parser).
[[nodiscard]] inline bool parse_valve_json(std::string_view text, std::string_view source,
                                           ValveParams<double>& valve, std::string& error,
                                           TypedValues* given = nullptr) {
  const std::string where = "valve file " + std::string(source) + ": ";
  if (const std::size_t nul = text.find('\0'); nul != std::string_view::npos) {
    error = where + "a NUL byte at offset " + std::to_string(nul) + " (not a text file)";
    return false;
  }
  if (json_depth(text) > max_json_depth) {
    error = where + "nested deeper than " + std::to_string(max_json_depth) + " levels";
    return false;
  }
  ValveFileScan scan;
  if (!Json::sax_parse(text, &scan)) {
    error = where + scan.error();
    return false;
  }
  const Json j = Json::parse(text);  // the scan passed: a valid document
  if (!j.is_object()) {
    error = where + "expected a JSON object with the fields of ValveParams";
    return false;
  }
  ValveParams<double> v = valve;
  if (!valve_file_detail::read_object(j, "", scan.typed(), v, error, given)) {
    error = where + error;
    return false;
  }
  if (const Validation ok = v.validate(); !ok) {
    error = where + validation_text(v, ok, &scan.typed());
    return false;
  }
  valve = v;
  return true;
}

// Reads file `path` over `valve` (the fields it does not give stay), validated. Only a regular
// file of at most max_valve_file_bytes is read (a device or a FIFO would never end).
inline constexpr std::uintmax_t max_valve_file_bytes = 1 << 20;  // a full valve file is ~2 KB

[[nodiscard]] inline bool read_valve_file(const std::string& path, ValveParams<double>& valve,
                                          std::string& error, TypedValues* given = nullptr) {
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
