// Every field of ValveParams by its key path ("friction.coulomb_n"), once: the valve files of the
// tools read and write through this table, Monte Carlo spreads name fields by it, and messages
// quote it. The key path is the member's path in ValveParams, as validate() names it. Host-side.
#pragma once
#include <concepts>
#include <cstddef>
#include <span>
#include <string_view>

#include <ehvalve/plant/valve_params.hpp>

namespace ehvalve {

// What a field holds: a real number (SI), a count, or a fixed array of real numbers.
enum class FieldKind : unsigned char { number, count, numbers };

// One field: its key path and how to reach it in a valve. `number` is set for real numbers,
// `count` for counts, `numbers` (with `size`) for arrays.
template <std::floating_point S>
struct ValveField {
  std::string_view path;
  FieldKind kind;
  S& (*number)(ValveParams<S>&) = nullptr;
  unsigned& (*count)(ValveParams<S>&) = nullptr;
  S* (*numbers)(ValveParams<S>&) = nullptr;
  std::size_t size = 0;
};

namespace valve_fields_detail {
template <std::floating_point S>
constexpr ValveField<S> number(std::string_view path, S& (*f)(ValveParams<S>&)) {
  return {path, FieldKind::number, f, nullptr, nullptr, 0};
}
template <std::floating_point S>
constexpr ValveField<S> count(std::string_view path, unsigned& (*f)(ValveParams<S>&)) {
  return {path, FieldKind::count, nullptr, f, nullptr, 0};
}
template <std::floating_point S>
constexpr ValveField<S> numbers(std::string_view path, S* (*f)(ValveParams<S>&), std::size_t n) {
  return {path, FieldKind::numbers, nullptr, nullptr, f, n};
}
}  // namespace valve_fields_detail

// The table, in ValveParams' order. A new field of ValveParams is one line here (a new nested
// object needs nothing else: the files' nesting follows the dots of the path).
template <std::floating_point S>
[[nodiscard]] std::span<const ValveField<S>> valve_fields() {
  using V = ValveParams<S>;
  using valve_fields_detail::count;
  using valve_fields_detail::number;
  using valve_fields_detail::numbers;
  static const ValveField<S> table[] = {
      number<S>("tick_s", [](V& v) -> S& { return v.tick_s; }),
      count<S>("substeps", [](V& v) -> unsigned& { return v.substeps; }),
      number<S>("current.delay_s", [](V& v) -> S& { return v.current.delay_s; }),
      number<S>("current.jitter_a", [](V& v) -> S& { return v.current.jitter_a; }),
      number<S>("current.max_current_a", [](V& v) -> S& { return v.current.max_current_a; }),
      number<S>("current.slew_rate_a_per_s",
                [](V& v) -> S& { return v.current.slew_rate_a_per_s; }),
      number<S>("hysteresis.dead_band_width_a",
                [](V& v) -> S& { return v.hysteresis.dead_band_width_a; }),
      number<S>("coil.resistance_ohm", [](V& v) -> S& { return v.coil.resistance_ohm; }),
      number<S>("coil.temperature_coefficient_per_k",
                [](V& v) -> S& { return v.coil.temperature_coefficient_per_k; }),
      number<S>("coil.temperature_c", [](V& v) -> S& { return v.coil.temperature_c; }),
      number<S>("coil.inductance_h", [](V& v) -> S& { return v.coil.inductance_h; }),
      number<S>("coil.supply_v", [](V& v) -> S& { return v.coil.supply_v; }),
      number<S>("coil.pwm_frequency_hz", [](V& v) -> S& { return v.coil.pwm_frequency_hz; }),
      number<S>("coil.sense_noise_a", [](V& v) -> S& { return v.coil.sense_noise_a; }),
      number<S>("coil.sense_offset_a", [](V& v) -> S& { return v.coil.sense_offset_a; }),
      number<S>("regulator.resistance_ohm", [](V& v) -> S& { return v.regulator.resistance_ohm; }),
      number<S>("regulator.inductance_h", [](V& v) -> S& { return v.regulator.inductance_h; }),
      number<S>("regulator.supply_v", [](V& v) -> S& { return v.regulator.supply_v; }),
      number<S>("regulator.pwm_frequency_hz",
                [](V& v) -> S& { return v.regulator.pwm_frequency_hz; }),
      number<S>("regulator.bandwidth_hz", [](V& v) -> S& { return v.regulator.bandwidth_hz; }),
      number<S>("regulator.max_current_a", [](V& v) -> S& { return v.regulator.max_current_a; }),
      number<S>("regulator.disturbance_bandwidth_hz",
                [](V& v) -> S& { return v.regulator.disturbance_bandwidth_hz; }),
      number<S>("regulator.back_emf_v_per_m_per_s",
                [](V& v) -> S& { return v.regulator.back_emf_v_per_m_per_s; }),
      number<S>("hysteresis.lag_time_constant_s",
                [](V& v) -> S& { return v.hysteresis.lag_time_constant_s; }),
      number<S>("spool.mass_kg", [](V& v) -> S& { return v.spool.mass_kg; }),
      number<S>("spool.natural_frequency_hz",
                [](V& v) -> S& { return v.spool.natural_frequency_hz; }),
      number<S>("spool.force_per_current_n_per_a",
                [](V& v) -> S& { return v.spool.force_per_current_n_per_a; }),
      number<S>("spool.bias_current_a", [](V& v) -> S& { return v.spool.bias_current_a; }),
      number<S>("spool.min_position_m", [](V& v) -> S& { return v.spool.min_position_m; }),
      number<S>("spool.max_position_m", [](V& v) -> S& { return v.spool.max_position_m; }),
      number<S>("friction.coulomb_n", [](V& v) -> S& { return v.friction.coulomb_n; }),
      number<S>("friction.stiction_n", [](V& v) -> S& { return v.friction.stiction_n; }),
      number<S>("friction.stribeck_velocity_m_per_s",
                [](V& v) -> S& { return v.friction.stribeck_velocity_m_per_s; }),
      number<S>("friction.bristle_stiffness_n_per_m",
                [](V& v) -> S& { return v.friction.bristle_stiffness_n_per_m; }),
      number<S>("friction.bristle_damping_n_s_per_m",
                [](V& v) -> S& { return v.friction.bristle_damping_n_s_per_m; }),
      number<S>("friction.viscous_n_s_per_m",
                [](V& v) -> S& { return v.friction.viscous_n_s_per_m; }),
      number<S>("flow.pressure_drop_pa", [](V& v) -> S& { return v.flow.pressure_drop_pa; }),
      number<S>("flow.area_gradient_m", [](V& v) -> S& { return v.flow.area_gradient_m; }),
      number<S>("flow.lap_m", [](V& v) -> S& { return v.flow.lap_m; }),
      number<S>("flow.damping_length_m", [](V& v) -> S& { return v.flow.damping_length_m; }),
      number<S>("flow.discharge_coefficient",
                [](V& v) -> S& { return v.flow.discharge_coefficient; }),
      number<S>("flow.oil_density_kg_per_m3",
                [](V& v) -> S& { return v.flow.oil_density_kg_per_m3; }),
      number<S>("sensor.gain_v_per_m", [](V& v) -> S& { return v.sensor.gain_v_per_m; }),
      number<S>("sensor.gain_error", [](V& v) -> S& { return v.sensor.gain_error; }),
      number<S>("sensor.bias_v", [](V& v) -> S& { return v.sensor.bias_v; }),
      number<S>("sensor.bandwidth_hz", [](V& v) -> S& { return v.sensor.bandwidth_hz; }),
      number<S>("sensor.saturation_v", [](V& v) -> S& { return v.sensor.saturation_v; }),
      number<S>("sensor.noise_density_m_per_sqrt_hz",
                [](V& v) -> S& { return v.sensor.noise_density_m_per_sqrt_hz; }),
      number<S>("sensor.excitation_frequency_hz",
                [](V& v) -> S& { return v.sensor.excitation_frequency_hz; }),
      numbers<S>(
          "sensor.ripple_amplitude_v",
          [](V& v) -> S* { return v.sensor.ripple_amplitude_v.data(); },
          SensorParams<S>::ripple_harmonics),
      number<S>("sensor.resolution_v", [](V& v) -> S& { return v.sensor.resolution_v; }),
  };
  return table;
}

// The field at `path`, or nullptr.
template <std::floating_point S>
[[nodiscard]] const ValveField<S>* find_valve_field(std::string_view path) {
  for (const ValveField<S>& f : valve_fields<S>())
    if (f.path == path) return &f;
  return nullptr;
}

// The real number at `path` (an element of an array field as "path[k]"), or nullptr.
template <std::floating_point S>
[[nodiscard]] S* valve_number(ValveParams<S>& valve, std::string_view path) {
  std::size_t index = 0;
  bool element = false;
  if (path.ends_with(']')) {
    const std::size_t open = path.rfind('[');
    if (open == std::string_view::npos || open + 2 > path.size() - 1) return nullptr;
    for (const char c : path.substr(open + 1, path.size() - open - 2)) {
      if (c < '0' || c > '9') return nullptr;
      index = index * 10 + static_cast<std::size_t>(c - '0');
    }
    element = true;
    path = path.substr(0, open);
  }
  const ValveField<S>* f = find_valve_field<S>(path);
  if (f == nullptr) return nullptr;
  if (f->kind == FieldKind::number && !element) return &f->number(valve);
  if (f->kind == FieldKind::numbers && element && index < f->size) return f->numbers(valve) + index;
  return nullptr;
}

}  // namespace ehvalve
