// The device supervisor (issue 7 items 1-2): a small state machine around the EMC position
// controller that validates every measurement and reference, watches the control deviation, and
// commands a documented fail-safe current on a fault. Firmware block: no heap, no libm, no virtual,
// bounded work per tick; step(reference_m, measurement_v) -> I_ref, always in [0, I_max].
#pragma once
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <limits>

#include <ehvalve/control/deviation_monitor.hpp>
#include <ehvalve/control/measurement_monitor.hpp>
#include <ehvalve/control/position_controller.hpp>
#include <ehvalve/numeric.hpp>
#include <ehvalve/plant/valve_params.hpp>
#include <ehvalve/status.hpp>

namespace ehvalve {

enum class DeviceState : std::uint8_t { init, disabled, hold, active, fault };

// Why the supervisor latched its fault (none while it has not).
enum class Fault : std::uint8_t {
  none = 0,
  invalid_parameters,   // validation() failed at construction: never leaves the fault state
  sensor_not_finite,    // the measurement stayed invalid for longer than coast_ticks
  sensor_at_rail,
  sensor_out_of_range,
  sensor_stuck,         // MeasurementMonitor's stuck verdict
  control_deviation,    // DeviationMonitor tripped
};

// How the reference of the last tick was taken.
enum class ReferenceStatus : std::uint8_t { ok = 0, clamped, not_finite };

[[nodiscard]] constexpr const char* to_string(DeviceState s) noexcept {
  switch (s) {
    case DeviceState::init: return "init";
    case DeviceState::disabled: return "disabled";
    case DeviceState::hold: return "hold";
    case DeviceState::active: return "active";
    case DeviceState::fault: return "fault";
  }
  return "unknown";
}

[[nodiscard]] constexpr const char* to_string(Fault f) noexcept {
  switch (f) {
    case Fault::none: return "none";
    case Fault::invalid_parameters: return "invalid_parameters";
    case Fault::sensor_not_finite: return "sensor_not_finite";
    case Fault::sensor_at_rail: return "sensor_at_rail";
    case Fault::sensor_out_of_range: return "sensor_out_of_range";
    case Fault::sensor_stuck: return "sensor_stuck";
    case Fault::control_deviation: return "control_deviation";
  }
  return "unknown";
}

[[nodiscard]] constexpr const char* to_string(ReferenceStatus s) noexcept {
  switch (s) {
    case ReferenceStatus::ok: return "ok";
    case ReferenceStatus::clamped: return "clamped";
    case ReferenceStatus::not_finite: return "not_finite";
  }
  return "unknown";
}

// The fault reaction and the admissible reference. Defaults: the nominal valve's stroke; coast
// 5 ms on the prediction (50 ticks: x̂ drifts by at most v̂·50 + â·50²/2), then 0 A, at which the
// spring preload returns the spool to its rest stop X_min (K·(X_0 + X_min) ≈ 27.8 N).
template <std::floating_point S>
struct SupervisorParams {
  MeasurementMonitorParams<S> measurement{};
  DeviationMonitorParams<S> deviation{};
  S min_position_m = SpoolParams<S>{}.min_position_m;  // the reference is clamped to the stroke
  S max_position_m = SpoolParams<S>{}.max_position_m;
  unsigned coast_ticks = 50;       // invalid readings tolerated in a row (0: none)
  S fail_safe_current_a = S(0);    // in [0, I_max]
  bool monitor_deviation = true;

  [[nodiscard]] constexpr Validation validate() const noexcept {
    if (const auto v = measurement.validate(); !v) return v;
    if (const auto v = DeviationMonitor<S>::validate(deviation); !v) return v;
    if (!is_finite(min_position_m)) return reject(Status::not_finite, "min_position_m");
    if (!is_finite(max_position_m)) return reject(Status::not_finite, "max_position_m");
    if (!is_finite(fail_safe_current_a)) return reject(Status::not_finite, "fail_safe_current_a");
    if (!(min_position_m < max_position_m)) return reject(Status::out_of_range, "min_position_m");
    if (coast_ticks > 100000U) return reject(Status::out_of_range, "coast_ticks");
    if (!(fail_safe_current_a >= S(0))) return reject(Status::out_of_range, "fail_safe_current_a");
    return {};
  }
};

// Transitions (each taken at a tick or a command; anything else is refused and leaves the state):
//   init     -> disabled   first tick with a valid measurement (MeasurementStatus::ok)
//   init     -> fault      first tick with an invalid one, or invalid parameters (at construction)
//   disabled -> active     enable(); bumpless at the next tick (the integral preset so that I_ref
//                          starts at the fail-safe current being output)
//   disabled -> hold       hold(); closes the loop, bumpless, on the position measured then
//   active   -> hold       hold(); the reference frozen at its last value
//   hold     -> active     enable()
//   active, hold -> disabled   disable()
//   disabled -> fault      an invalid measurement
//   active, hold -> fault  an invalid measurement for more than coast_ticks ticks in a row (the
//                          controller coasts on its prediction meanwhile, and resumes when the
//                          reading recovers in time), a stuck sensor, or the deviation monitor
//   fault    -> init       clear_fault() (refused with invalid parameters)
// Output: the controller's I_ref in active and hold; the fail-safe current in init, disabled and
// fault; always clamped to [0, I_max] (NaN gives 0). A reference outside [min, max]_position_m is
// clamped and a non-finite one replaced by the last good one, both reported by reference_status().
template <std::floating_point S, std::size_t Order = 4>
class Supervisor {
 public:
  using ControllerParams = PositionControllerParams<S, Order>;

  constexpr Supervisor(const SupervisorParams<S>& params, const ControllerParams& controller) noexcept
      : p_(params),
        validation_(validate(params, controller)),
        // Invalid parameters: 0 A from the first read on, whatever I_max says.
        max_current_a_(validation_ ? controller.law.max_current_a : S(0)),
        inverse_gain_(S(1) / controller.input.sensor_gain_v_per_m),
        bias_v_(controller.input.sensor_bias_v),
        fail_safe_a_(validation_ ? clamp_or_low(params.fail_safe_current_a, S(0), controller.law.max_current_a)
                                 : S(0)),
        controller_(controller),
        measurement_(params.measurement),
        deviation_(params.deviation),
        output_a_(fail_safe_a_) {
    if (!validation_) latch(Fault::invalid_parameters);
  }

  // Both parameter sets and how they fit together (one tick, a fail-safe current below I_max).
  [[nodiscard]] static constexpr Validation validate(const SupervisorParams<S>& params,
                                                     const ControllerParams& controller) noexcept {
    if (const auto v = params.validate(); !v) return v;
    if (const auto v = controller.validate(); !v) return v;
    if (params.fail_safe_current_a > controller.law.max_current_a)
      return reject(Status::out_of_range, "fail_safe_current_a");
    if (params.deviation.tick_s > controller.law.tick_s || params.deviation.tick_s < controller.law.tick_s)
      return reject(Status::out_of_range, "deviation.tick_s");
    return {};
  }

  // One tick: the reference position (m) and the tick-mean sensor voltage (V); returns I_ref (A).
  constexpr S step(S reference_m, S measurement_v) noexcept {
    status_ = measurement_.update(measurement_v, output_a_);
    const S r = take_reference(reference_m);
    const bool valid = status_ == MeasurementStatus::ok;
    const bool readable = valid || status_ == MeasurementStatus::stuck;  // stuck reads a number
    S out = fail_safe_a_;
    switch (state_) {
      case DeviceState::init:
        if (valid) state_ = DeviceState::disabled;
        else latch(fault_of(status_));
        break;
      case DeviceState::disabled:
        if (!readable) latch(fault_of(status_));
        break;
      case DeviceState::hold:
      case DeviceState::active:
        out = run_loop(r, measurement_v, valid);
        break;
      case DeviceState::fault:
        break;
    }
    output_a_ = clamp_or_low(state_ == DeviceState::fault ? fail_safe_a_ : out, S(0), max_current_a_);
    return output_a_;
  }

  // The harness's bumpless start (sim/closed_loop.hpp): active at once, the first I_ref equal to
  // current_a. With invalid parameters or measurement it latches the fault instead.
  constexpr void reset_bumpless(S reference_m, S measurement_v, S current_a) noexcept {
    if (!validation_) return;
    state_ = DeviceState::disabled;
    fault_ = Fault::none;
    coasted_ = 0;
    measurement_.reset();
    status_ = measurement_.classify(measurement_v);
    if (status_ != MeasurementStatus::ok) return latch(fault_of(status_));
    output_a_ = clamp_or_low(current_a, S(0), max_current_a_);
    last_reference_m_ = clamp_reference(is_finite(reference_m) ? reference_m : measured_m(measurement_v));
    start(last_reference_m_, measurement_v);
    state_ = DeviceState::active;
  }

  // Commands; each returns whether it was accepted (see the transition table).
  constexpr bool enable() noexcept {
    if (state_ == DeviceState::hold) {
      state_ = DeviceState::active;
      return true;
    }
    if (state_ != DeviceState::disabled) return state_ == DeviceState::active;
    state_ = DeviceState::active;
    starting_ = true;
    return true;
  }
  constexpr bool hold() noexcept {
    if (state_ == DeviceState::active) {
      state_ = DeviceState::hold;
      held_reference_m_ = last_reference_m_;
      return true;
    }
    if (state_ != DeviceState::disabled) return state_ == DeviceState::hold;
    state_ = DeviceState::hold;
    starting_ = true;
    hold_at_measurement_ = true;
    return true;
  }
  constexpr bool disable() noexcept {
    if (state_ == DeviceState::active || state_ == DeviceState::hold) {
      state_ = DeviceState::disabled;
      starting_ = false;
      return true;
    }
    return state_ == DeviceState::disabled;
  }
  constexpr bool clear_fault() noexcept {
    if (state_ != DeviceState::fault || !validation_) return false;
    state_ = DeviceState::init;
    fault_ = Fault::none;
    coasted_ = 0;
    measurement_.reset();
    return true;
  }

  [[nodiscard]] constexpr DeviceState state() const noexcept { return state_; }
  [[nodiscard]] constexpr Fault fault() const noexcept { return fault_; }
  [[nodiscard]] constexpr Validation validation() const noexcept { return validation_; }
  [[nodiscard]] constexpr MeasurementStatus measurement_status() const noexcept { return status_; }
  [[nodiscard]] constexpr ReferenceStatus reference_status() const noexcept { return reference_status_; }
  // Invalid readings in a row the loop has coasted over (0 when the last one was valid).
  [[nodiscard]] constexpr unsigned coasted_ticks() const noexcept { return coasted_; }
  [[nodiscard]] constexpr S output_a() const noexcept { return output_a_; }
  [[nodiscard]] constexpr const DeviationMonitor<S>& deviation() const noexcept { return deviation_; }
  [[nodiscard]] constexpr const PositionController<S, Order>& controller() const noexcept { return controller_; }

 private:
  [[nodiscard]] static constexpr Fault fault_of(MeasurementStatus s) noexcept {
    switch (s) {
      case MeasurementStatus::not_finite: return Fault::sensor_not_finite;
      case MeasurementStatus::at_rail: return Fault::sensor_at_rail;
      case MeasurementStatus::out_of_range: return Fault::sensor_out_of_range;
      case MeasurementStatus::stuck: return Fault::sensor_stuck;
      case MeasurementStatus::ok: break;
    }
    return Fault::none;
  }

  constexpr void latch(Fault f) noexcept {
    state_ = DeviceState::fault;
    fault_ = f;
    starting_ = false;
    hold_at_measurement_ = false;
  }

  [[nodiscard]] constexpr S measured_m(S measurement_v) const noexcept {
    return (measurement_v - bias_v_) * inverse_gain_;
  }

  [[nodiscard]] constexpr S clamp_reference(S r) const noexcept {
    return r < p_.min_position_m ? p_.min_position_m : (r > p_.max_position_m ? p_.max_position_m : r);
  }

  constexpr S take_reference(S reference_m) noexcept {
    if (!is_finite(reference_m)) {
      reference_status_ = ReferenceStatus::not_finite;
      return last_reference_m_;
    }
    const S r = clamp_reference(reference_m);
    reference_status_ = r < reference_m || r > reference_m ? ReferenceStatus::clamped : ReferenceStatus::ok;
    last_reference_m_ = r;
    return r;
  }

  constexpr void start(S reference_m, S measurement_v) noexcept {
    controller_.reset_bumpless(reference_m, measurement_v, output_a_);
    deviation_.reset(reference_m);
    coasted_ = 0;
    starting_ = false;
  }

  // active or hold: start if just enabled, then one controller tick on the measurement, or on the
  // prediction (a NaN makes PositionController coast) while the reading is invalid.
  constexpr S run_loop(S r, S measurement_v, bool valid) noexcept {
    if (starting_) {
      if (!valid) {
        latch(fault_of(status_));
        return fail_safe_a_;
      }
      if (hold_at_measurement_) held_reference_m_ = clamp_reference(measured_m(measurement_v));
      hold_at_measurement_ = false;
      start(state_ == DeviceState::hold ? held_reference_m_ : r, measurement_v);
    }
    if (status_ == MeasurementStatus::stuck) {
      latch(Fault::sensor_stuck);
      return fail_safe_a_;
    }
    if (!valid) {
      if (++coasted_ > p_.coast_ticks) {
        latch(fault_of(status_));
        return fail_safe_a_;
      }
    } else {
      coasted_ = 0;
    }
    const S target = state_ == DeviceState::hold ? held_reference_m_ : r;
    const S out = controller_.step(target, valid ? measurement_v : std::numeric_limits<S>::quiet_NaN());
    if (valid && p_.monitor_deviation && deviation_.update(target, measured_m(measurement_v))) {
      latch(Fault::control_deviation);
      return fail_safe_a_;
    }
    return out;
  }

  SupervisorParams<S> p_;
  Validation validation_;
  S max_current_a_;
  S inverse_gain_;
  S bias_v_;
  S fail_safe_a_;
  PositionController<S, Order> controller_;
  MeasurementMonitor<S> measurement_;
  DeviationMonitor<S> deviation_;
  S output_a_;
  S last_reference_m_ = S(0);
  S held_reference_m_ = S(0);
  DeviceState state_ = DeviceState::init;
  Fault fault_ = Fault::none;
  MeasurementStatus status_ = MeasurementStatus::ok;
  ReferenceStatus reference_status_ = ReferenceStatus::ok;
  unsigned coasted_ = 0;
  bool starting_ = false;
  bool hold_at_measurement_ = false;
};

}  // namespace ehvalve
