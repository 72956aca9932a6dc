// The faults a closed-loop run can inject (docs/SUPERVISION.md) and their command-line syntax,
// KIND[:VALUE]@TIME[+DURATION]: the kinds, their names, one fault's specification and its parser.
// Host-side (allocates).
#pragma once
#include <charconv>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>
#include <string_view>

namespace ehvalve {

// sensor-nan: V_m = NaN (a bad ADC read); sensor-open: V_m at the positive saturation (an open
// LVDT winding); sensor-stuck: V_m frozen at its value at the onset; pressure-step:BAR: Δp becomes
// BAR; friction-x10: F_c, F_st and σ2 ten times larger; current-limit:A: the driver delivers at
// most A; sensor-drift:V_PER_S: V_m creeps away at V_PER_S from the onset (a demodulator's offset
// drifting); sensor-jump:V: V_m stepped by V (a connector, an offset jump); spool-jam: the spool
// held where it is at the onset (contamination), its reading still live with the sensor's noise.
enum class FaultKind : std::uint8_t {
  sensor_nan,
  sensor_open,
  sensor_stuck,
  pressure_step,
  friction_x10,
  current_limit,
  sensor_drift,
  sensor_jump,
  spool_jam
};

inline constexpr std::string_view fault_names[] = {"sensor-nan",    "sensor-open",  "sensor-stuck",
                                                   "pressure-step", "friction-x10", "current-limit",
                                                   "sensor-drift",  "sensor-jump",  "spool-jam"};

[[nodiscard]] constexpr std::string_view to_string(FaultKind k) noexcept {
  return fault_names[static_cast<std::size_t>(k)];
}

[[nodiscard]] constexpr bool fault_takes_value(FaultKind k) noexcept {
  return k == FaultKind::pressure_step || k == FaultKind::current_limit ||
         k == FaultKind::sensor_drift || k == FaultKind::sensor_jump;
}

// One fault: KIND[:VALUE]@TIME[+DURATION] on the command line, times in s; permanent by default.
struct FaultSpec {
  FaultKind kind = FaultKind::sensor_nan;
  double value =
      0;  // bar for pressure-step, A for current-limit, V/s for sensor-drift, V for sensor-jump
  double time_s = 0;
  double duration_s = std::numeric_limits<double>::infinity();

  [[nodiscard]] bool active_at(double t_s) const noexcept {
    return t_s >= time_s && t_s < time_s + duration_s;
  }
  [[nodiscard]] bool changes_plant() const noexcept {
    return kind == FaultKind::pressure_step || kind == FaultKind::friction_x10;
  }
};

namespace faults_detail {
[[nodiscard]] inline bool number(std::string_view s, double& v) noexcept {
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  return ec == std::errc() && end == s.data() + s.size() && v >= 0 && v < 1e9;
}
// A signed value (sensor-drift, sensor-jump): |v| < 1e9.
[[nodiscard]] inline bool signed_number(std::string_view s, double& v) noexcept {
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  return ec == std::errc() && end == s.data() + s.size() && v > -1e9 && v < 1e9;
}
// 'text' (built by appending: GCC 12 at -O3 warns falsely on "'" + std::string(literal)).
[[nodiscard]] inline std::string quoted(std::string_view text) {
  std::string s;
  s.reserve(text.size() + 2);
  s += '\'';
  s.append(text.data(), text.size());
  s += '\'';
  return s;
}
}  // namespace faults_detail

// Parses KIND[:VALUE]@TIME[+DURATION]; `error` says what is wrong in one line.
[[nodiscard]] inline bool parse_fault(std::string_view text, FaultSpec& out, std::string& error) {
  const auto at = text.find('@');
  if (at == std::string_view::npos) {
    error = faults_detail::quoted(text) + ": expected KIND@TIME";
    return false;
  }
  std::string_view kind = text.substr(0, at), when = text.substr(at + 1), value;
  if (const auto colon = kind.find(':'); colon != std::string_view::npos) {
    value = kind.substr(colon + 1);
    kind = kind.substr(0, colon);
  }
  FaultSpec f;
  bool known = false;
  for (std::size_t k = 0; k < std::size(fault_names); ++k)
    if (kind == fault_names[k]) {
      f.kind = static_cast<FaultKind>(k);
      known = true;
    }
  if (!known) {
    error = "unknown fault " + faults_detail::quoted(kind) +
            " (sensor-nan, sensor-open, sensor-stuck, pressure-step:BAR, friction-x10, "
            "current-limit:A, "
            "sensor-drift:V_PER_S, sensor-jump:V, spool-jam)";
    return false;
  }
  const bool needs_value = fault_takes_value(f.kind);
  const bool is_signed = f.kind == FaultKind::sensor_drift || f.kind == FaultKind::sensor_jump;
  const bool read = is_signed ? faults_detail::signed_number(value, f.value)
                              : faults_detail::number(value, f.value);
  if (needs_value != !value.empty() || (needs_value && !read)) {
    error =
        faults_detail::quoted(text) + ": " + std::string(kind) +
        (needs_value ? (is_signed ? " needs a number after ':'" : " needs a value ≥ 0 after ':'")
                     : " takes no value");
    return false;
  }
  if (f.kind == FaultKind::pressure_step && f.value > 500) {
    error = faults_detail::quoted(text) + ": pressure above 500 bar";
    return false;
  }
  std::string_view duration;
  const auto plus = when.find('+');
  if (plus != std::string_view::npos) {
    duration = when.substr(plus + 1);
    when = when.substr(0, plus);
  }
  if (!faults_detail::number(when, f.time_s) ||
      (plus != std::string_view::npos && !faults_detail::number(duration, f.duration_s))) {
    error = faults_detail::quoted(text) + ": TIME and DURATION are seconds ≥ 0";
    return false;
  }
  out = f;
  return true;
}

}  // namespace ehvalve
