// Validation of the LVDT reading, once per tick (docs/SUPERVISION.md): not finite, out of the
// sensor's range, at a rail (an open or shorted LVDT drives the demodulator into saturation), or
// stuck (no change beyond the noise while the commanded current moves). Firmware block: no heap, no
// libm.
#pragma once
#include <concepts>
#include <cstdint>

#include <ehvalve/numeric.hpp>
#include <ehvalve/plant/valve_params.hpp>
#include <ehvalve/status.hpp>

namespace ehvalve {

// The verdict on one tick's measurement, worst first: a rail reading is also out of range.
enum class MeasurementStatus : std::uint8_t { ok = 0, not_finite, at_rail, out_of_range, stuck };

[[nodiscard]] constexpr const char* to_string(MeasurementStatus s) noexcept {
  switch (s) {
    case MeasurementStatus::ok:
      return "ok";
    case MeasurementStatus::not_finite:
      return "not_finite";
    case MeasurementStatus::at_rail:
      return "at_rail";
    case MeasurementStatus::out_of_range:
      return "out_of_range";
    case MeasurementStatus::stuck:
      return "stuck";
  }
  return "unknown";
}

// Defaults from the nominal valve (plant/valve_params.hpp): the stroke [X_min, X_max] seen through
// K_s with 10 % margin for the gain error, bias and noise; the rail at 98 % of V_m,max.
template <std::floating_point S>
struct MeasurementMonitorParams {
  S min_voltage_v = S(1.1) * SensorParams<S>{}.gain_v_per_m * SpoolParams<S>{}.min_position_m;
  S max_voltage_v = S(1.1) * SensorParams<S>{}.gain_v_per_m * SpoolParams<S>{}.max_position_m;
  S rail_voltage_v = S(0.98) * SensorParams<S>{}.saturation_v;  // |V| at or above: open/short
  // Stuck: the reading stays within ±stuck_band_v of where it was for stuck_ticks ticks while the
  // commanded current moved by more than stuck_current_a (above the dead band's width w = 0.3 A,
  // inside which the current may move without moving the spool). stuck_ticks = 0 turns it off.
  S stuck_band_v = S(0.5e-3);  // 0.15 µm; the datasheet's tick-mean noise A_n·K_s/√(2T): 9.3 mV
  unsigned stuck_ticks = 100;  // 10 ms at T = 100 µs
  S stuck_current_a = S(0.5);

  [[nodiscard]] constexpr Validation validate() const noexcept {
    if (!is_finite(min_voltage_v)) return reject(Status::not_finite, "min_voltage_v");
    if (!is_finite(max_voltage_v)) return reject(Status::not_finite, "max_voltage_v");
    if (!is_finite(rail_voltage_v)) return reject(Status::not_finite, "rail_voltage_v");
    if (!is_finite(stuck_band_v)) return reject(Status::not_finite, "stuck_band_v");
    if (!is_finite(stuck_current_a)) return reject(Status::not_finite, "stuck_current_a");
    if (!(min_voltage_v < max_voltage_v)) return reject(Status::out_of_range, "min_voltage_v");
    if (!(rail_voltage_v > S(0))) return reject(Status::out_of_range, "rail_voltage_v");
    if (!(stuck_band_v >= S(0))) return reject(Status::out_of_range, "stuck_band_v");
    if (!(stuck_current_a > S(0))) return reject(Status::out_of_range, "stuck_current_a");
    if (stuck_ticks > 1000000U) return reject(Status::out_of_range, "stuck_ticks");
    return {};
  }
};

// update(V_m, I_ref of the previous tick) -> status. Checks in order: finite, |V| < rail,
// min ≤ V ≤ max, then stuck: an anchor (V_a, I_a) is re-taken whenever |V - V_a| > stuck_band_v;
// stuck when stuck_ticks ticks have passed since and max |I - I_a| over them exceeds
// stuck_current_a. An invalid reading re-takes the anchor, so "stuck" needs valid readings.
template <std::floating_point S>
class MeasurementMonitor {
 public:
  using Params = MeasurementMonitorParams<S>;

  constexpr explicit MeasurementMonitor(const Params& p) noexcept : p_(p) {}

  constexpr MeasurementStatus update(S measurement_v, S current_a) noexcept {
    const MeasurementStatus range = classify(measurement_v);
    if (range != MeasurementStatus::ok) {
      anchored_ = false;
      return range;
    }
    if (!anchored_ || !(abs_of(measurement_v - anchor_v_) <= p_.stuck_band_v)) {
      anchored_ = true;
      anchor_v_ = measurement_v;
      anchor_a_ = current_a;
      ticks_ = 0;
      current_moved_ = false;
      return MeasurementStatus::ok;
    }
    if (ticks_ < p_.stuck_ticks) ++ticks_;  // saturates: bounded state
    current_moved_ = current_moved_ || abs_of(current_a - anchor_a_) > p_.stuck_current_a;
    return p_.stuck_ticks > 0 && ticks_ >= p_.stuck_ticks && current_moved_
               ? MeasurementStatus::stuck
               : MeasurementStatus::ok;
  }

  // The range checks alone (no history): what a single reading says.
  [[nodiscard]] constexpr MeasurementStatus classify(S measurement_v) const noexcept {
    if (!is_finite(measurement_v)) return MeasurementStatus::not_finite;
    if (abs_of(measurement_v) >= p_.rail_voltage_v) return MeasurementStatus::at_rail;
    if (measurement_v < p_.min_voltage_v || measurement_v > p_.max_voltage_v)
      return MeasurementStatus::out_of_range;
    return MeasurementStatus::ok;
  }

  constexpr void reset() noexcept { anchored_ = false; }

 private:
  Params p_;
  S anchor_v_ = S(0);
  S anchor_a_ = S(0);
  unsigned ticks_ = 0;
  bool anchored_ = false;
  bool current_moved_ = false;
};

}  // namespace ehvalve
