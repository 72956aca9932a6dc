// What the device supervisor (control/supervisor.hpp) reports, and the names a log or a report
// prints for it: its state (DeviceState), the fault it latched (Fault) and how it took the
// reference (ReferenceStatus). Firmware block: constexpr, no heap, no libm.
#pragma once
#include <cstdint>

namespace ehvalve {

// The supervisor's state (the transition table is in control/supervisor.hpp).
enum class DeviceState : std::uint8_t { init, disabled, hold, active, fault };

// Why the supervisor latched its fault (none while it has not).
enum class Fault : std::uint8_t {
  none = 0,
  invalid_parameters,  // validation() failed at construction: never leaves the fault state
  sensor_not_finite,   // the measurement stayed invalid for longer than coast_ticks
  sensor_at_rail,
  sensor_out_of_range,
  sensor_stuck,         // MeasurementMonitor's stuck verdict
  control_deviation,    // DeviationMonitor: outside its window for its trip time
  sensor_frozen,        // InnovationMonitor: the reading held still, distrusted past distrust_ticks
  sensor_inconsistent,  // InnovationMonitor: a step of the model error that did not come back
  spool_not_following,  // DeviationMonitor: the mean square deviation above the window's square
  sensor_drift,         // DriftMonitor: the law's integral current ramping (a creeping reading)
};

// How the reference of the last tick was taken.
enum class ReferenceStatus : std::uint8_t { ok = 0, clamped, not_finite };

[[nodiscard]] constexpr const char* to_string(DeviceState s) noexcept {
  switch (s) {
    case DeviceState::init:
      return "init";
    case DeviceState::disabled:
      return "disabled";
    case DeviceState::hold:
      return "hold";
    case DeviceState::active:
      return "active";
    case DeviceState::fault:
      return "fault";
  }
  return "unknown";
}

[[nodiscard]] constexpr const char* to_string(Fault f) noexcept {
  switch (f) {
    case Fault::none:
      return "none";
    case Fault::invalid_parameters:
      return "invalid_parameters";
    case Fault::sensor_not_finite:
      return "sensor_not_finite";
    case Fault::sensor_at_rail:
      return "sensor_at_rail";
    case Fault::sensor_out_of_range:
      return "sensor_out_of_range";
    case Fault::sensor_stuck:
      return "sensor_stuck";
    case Fault::control_deviation:
      return "control_deviation";
    case Fault::sensor_frozen:
      return "sensor_frozen";
    case Fault::sensor_inconsistent:
      return "sensor_inconsistent";
    case Fault::spool_not_following:
      return "spool_not_following";
    case Fault::sensor_drift:
      return "sensor_drift";
  }
  return "unknown";
}

[[nodiscard]] constexpr const char* to_string(ReferenceStatus s) noexcept {
  switch (s) {
    case ReferenceStatus::ok:
      return "ok";
    case ReferenceStatus::clamped:
      return "clamped";
    case ReferenceStatus::not_finite:
      return "not_finite";
  }
  return "unknown";
}

}  // namespace ehvalve
