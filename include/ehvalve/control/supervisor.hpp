// The device supervisor: a small state machine around any predictive position controller
// (control/controller_concepts.hpp) that validates every measurement and reference, judges the
// reading against the controller's model (control/innovation_monitor.hpp), coasts on the model
// while the reading is distrusted, watches whether the spool follows the design, and commands a
// documented fail-safe current on a fault. Firmware block: no heap, no libm, no virtual, bounded
// work per tick; step(reference_m, measurement_v) -> I_ref, always in [0, I_max].
#pragma once
#include <concepts>
#include <cstddef>
#include <cstdint>

#include <ehvalve/control/controller_concepts.hpp>
#include <ehvalve/control/deviation_monitor.hpp>
#include <ehvalve/control/drift_monitor.hpp>
#include <ehvalve/control/innovation_monitor.hpp>
#include <ehvalve/control/measurement_monitor.hpp>
#include <ehvalve/control/position_controller.hpp>
#include <ehvalve/control/supervisor_status.hpp>
#include <ehvalve/numeric.hpp>
#include <ehvalve/plant/valve_params.hpp>
#include <ehvalve/status.hpp>

namespace ehvalve {

// The fault reaction and the admissible reference. Defaults: the nominal valve's stroke; coast
// 5 ms over an invalid reading and 20 ms over a distrusted one (longer than the 10 ms freezes the
// loop is meant to ride through), then 0 A, at which the spring preload returns the spool to its
// rest stop X_min (K·(X_0 + X_min) ≈ 27.8 N).
template <std::floating_point S>
struct SupervisorParams {
  MeasurementMonitorParams<S> measurement{};
  InnovationMonitorParams<S> innovation{};
  DeviationMonitorParams<S> deviation{};
  DriftMonitorParams<S> drift{};
  S min_position_m = SpoolParams<S>{}.min_position_m;  // the reference is clamped to the stroke
  S max_position_m = SpoolParams<S>{}.max_position_m;
  unsigned coast_ticks = 50;      // invalid readings tolerated in a row (0: none)
  unsigned distrust_ticks = 200;  // ticks coasted on a distrusted reading before the fault
  unsigned resume_ticks = 3;      // trusted readings in a row that end a distrust
  S fail_safe_current_a = S(0);   // in [0, I_max]
  bool monitor_deviation = true;
  bool monitor_innovation = true;
  bool monitor_drift = true;  // with a controller that reports its integral current

  // tick_s: the supervised controller's T, which the deviation monitor counts its delays in.
  [[nodiscard]] constexpr Validation validate(S tick_s) const noexcept {
    if (const auto v = measurement.validate(); !v) return v;
    if (const auto v = innovation.validate(); !v) return v;
    if (const auto v = DeviationMonitor<S>::validate(deviation, tick_s); !v) return v;
    if (const auto v = drift.validate(tick_s); !v) return v;
    if (!is_finite(min_position_m)) return reject(Status::not_finite, "min_position_m");
    if (!is_finite(max_position_m)) return reject(Status::not_finite, "max_position_m");
    if (!is_finite(fail_safe_current_a)) return reject(Status::not_finite, "fail_safe_current_a");
    if (!(min_position_m < max_position_m)) return reject(Status::out_of_range, "min_position_m");
    if (coast_ticks > 100000U) return reject(Status::out_of_range, "coast_ticks");
    if (distrust_ticks > 100000U) return reject(Status::out_of_range, "distrust_ticks");
    if (resume_ticks < 1 || resume_ticks > 100000U)
      return reject(Status::out_of_range, "resume_ticks");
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
//   active, hold -> fault  an invalid measurement for more than coast_ticks ticks in a row, or a
//                          distrusted one (InnovationMonitor: frozen or inconsistent) for more
//                          than distrust_ticks (the controller coasts meanwhile, C::coast, and
//                          resumes when the reading is trusted again in time), or
//                          the deviation monitor (control_deviation or spool_not_following), or
//                          the drift monitor (sensor_drift, a controller with an integral); a
//                          stuck sensor (MeasurementMonitor) latches at once only without the
//                          innovation monitor, and is a frozen reading with it
//   fault    -> init       clear_fault() (refused with invalid parameters)
// A distrust ends after resume_ticks trusted readings; one begun by an inconsistent reading also
// needs the model error back within the monitor's threshold (a jump that stays is not trusted).
// Output: the controller's I_ref in active and hold; the fail-safe current in init, disabled and
// fault; always clamped to [0, I_max] (NaN gives 0). A reference outside [min, max]_position_m is
// clamped and a non-finite one replaced by the last good one, both reported by reference_status().
template <std::floating_point S, PredictiveControl<S> C = DigitalController<S>>
class Supervisor {
 public:
  using Controller = C;
  using ControllerParams = typename C::Params;

  constexpr Supervisor(const SupervisorParams<S>& params,
                       const ControllerParams& controller) noexcept
      : p_(params),
        validation_(validate(params, controller)),
        controller_(controller),
        // Invalid parameters: 0 A from the first read on, whatever I_max says.
        max_current_a_(validation_ ? controller_.max_current_a() : S(0)),
        fail_safe_a_(validation_ ? clamp_or_low(params.fail_safe_current_a, S(0), max_current_a_)
                                 : S(0)),
        measurement_(params.measurement),
        innovation_(params.innovation),
        deviation_(params.deviation, controller_.tick_s()),
        drift_(params.drift, controller_.tick_s()),
        output_a_(fail_safe_a_) {
    if (!validation_) latch(Fault::invalid_parameters);
  }

  // Both parameter sets and how they fit together (the controller's tick, a fail-safe current
  // below I_max).
  [[nodiscard]] static constexpr Validation validate(const SupervisorParams<S>& params,
                                                     const ControllerParams& controller) noexcept {
    if (const auto v = controller.validate(); !v) return v;
    const C c(controller);
    if (const auto v = params.validate(c.tick_s()); !v) return v;
    if (params.fail_safe_current_a > c.max_current_a())
      return reject(Status::out_of_range, "fail_safe_current_a");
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
        if (valid)
          state_ = DeviceState::disabled;
        else
          latch(fault_of(status_));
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
    output_a_ =
        clamp_or_low(state_ == DeviceState::fault ? fail_safe_a_ : out, S(0), max_current_a_);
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
    last_reference_m_ = clamp_reference(
        is_finite(reference_m) ? reference_m : controller_.measured_position_m(measurement_v));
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
      distrust_ = InnovationStatus::ok;  // the next enable() starts afresh
      distrusted_ = 0;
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
  [[nodiscard]] constexpr ReferenceStatus reference_status() const noexcept {
    return reference_status_;
  }
  // The innovation monitor's verdict on the last reading (ok when it was not judged).
  [[nodiscard]] constexpr InnovationStatus innovation_status() const noexcept {
    return innovation_status_;
  }
  // Whether the loop coasted on the model at the last tick because the reading was distrusted.
  [[nodiscard]] constexpr bool distrusted() const noexcept {
    return distrust_ != InnovationStatus::ok;
  }
  [[nodiscard]] constexpr unsigned distrusted_ticks() const noexcept { return distrusted_; }
  // The warning of a spool that does not follow its model (the deviation monitor's following
  // gain ĝ below its minimum, deviation().following_gain()): no latch, it clears when the spool
  // follows again; a sensor fault is never reported so (the reading is trusted while it is set).
  [[nodiscard]] constexpr bool spool_warning() const noexcept {
    return p_.monitor_deviation && state_ != DeviceState::fault && deviation_.not_following();
  }
  // Invalid readings in a row the loop has coasted over (0 when the last one was valid).
  [[nodiscard]] constexpr unsigned coasted_ticks() const noexcept { return coasted_; }
  [[nodiscard]] constexpr S output_a() const noexcept { return output_a_; }
  [[nodiscard]] constexpr const DeviationMonitor<S>& deviation() const noexcept {
    return deviation_;
  }
  [[nodiscard]] constexpr const InnovationMonitor<S>& innovation() const noexcept {
    return innovation_;
  }
  [[nodiscard]] constexpr const DriftMonitor<S>& drift() const noexcept { return drift_; }
  [[nodiscard]] constexpr const C& controller() const noexcept { return controller_; }

 private:
  [[nodiscard]] static constexpr Fault fault_of(MeasurementStatus s) noexcept {
    switch (s) {
      case MeasurementStatus::not_finite:
        return Fault::sensor_not_finite;
      case MeasurementStatus::at_rail:
        return Fault::sensor_at_rail;
      case MeasurementStatus::out_of_range:
        return Fault::sensor_out_of_range;
      case MeasurementStatus::stuck:
        return Fault::sensor_stuck;
      case MeasurementStatus::ok:
        break;
    }
    return Fault::none;
  }

  constexpr void latch(Fault f) noexcept {
    state_ = DeviceState::fault;
    fault_ = f;
    starting_ = false;
    hold_at_measurement_ = false;
    distrust_ = InnovationStatus::ok;
  }

  [[nodiscard]] constexpr S clamp_reference(S r) const noexcept {
    return r < p_.min_position_m ? p_.min_position_m
                                 : (r > p_.max_position_m ? p_.max_position_m : r);
  }

  constexpr S take_reference(S reference_m) noexcept {
    if (!is_finite(reference_m)) {
      reference_status_ = ReferenceStatus::not_finite;
      return last_reference_m_;
    }
    const S r = clamp_reference(reference_m);
    reference_status_ =
        r < reference_m || r > reference_m ? ReferenceStatus::clamped : ReferenceStatus::ok;
    last_reference_m_ = r;
    return r;
  }

  constexpr void start(S reference_m, S measurement_v) noexcept {
    controller_.reset_bumpless(reference_m, measurement_v, output_a_);
    deviation_.reset(reference_m);
    innovation_.reset();
    drift_.reset();
    coasted_ = 0;
    distrust_ = InnovationStatus::ok;
    distrusted_ = 0;
    trusted_ = 0;
    starting_ = false;
  }

  // The innovation verdict on a valid reading and the distrust it leads to; returns false when
  // the loop must coast. A distrust that outlasts distrust_ticks latches its fault.
  constexpr bool trust(S y_m, bool stuck) noexcept {
    innovation_status_ = innovation_.update(y_m, controller_.predicted_position_m());
    if (stuck && innovation_status_ == InnovationStatus::ok)
      innovation_status_ = InnovationStatus::frozen;
    if (innovation_status_ != InnovationStatus::ok) {
      if (distrust_ == InnovationStatus::ok) distrust_ = innovation_status_;
      trusted_ = 0;
    } else if (distrust_ != InnovationStatus::ok) {
      const bool back = distrust_ == InnovationStatus::frozen ||
                        innovation_.within_threshold(y_m - controller_.predicted_position_m());
      trusted_ = back ? trusted_ + 1 : 0U;
      if (trusted_ >= p_.resume_ticks) distrust_ = InnovationStatus::ok;
    }
    if (distrust_ == InnovationStatus::ok) {
      distrusted_ = 0;
      return true;
    }
    if (++distrusted_ > p_.distrust_ticks)
      latch(distrust_ == InnovationStatus::frozen ? Fault::sensor_frozen
                                                  : Fault::sensor_inconsistent);
    return false;
  }

  // active or hold: start if just enabled, then one controller tick on the measurement, or coast
  // on the controller's model while the reading is invalid or distrusted.
  constexpr S run_loop(S r, S measurement_v, bool valid) noexcept {
    if (starting_) {
      if (!valid) {
        latch(fault_of(status_));
        return fail_safe_a_;
      }
      if (hold_at_measurement_)
        held_reference_m_ = clamp_reference(controller_.measured_position_m(measurement_v));
      hold_at_measurement_ = false;
      start(state_ == DeviceState::hold ? held_reference_m_ : r, measurement_v);
    }
    // With the innovation monitor on, the measurement monitor's stuck verdict is one more sign of
    // a frozen reading (coasted over, latched as sensor_frozen); without it, latched at once.
    const bool stuck = status_ == MeasurementStatus::stuck;
    if (stuck && !p_.monitor_innovation) {
      latch(Fault::sensor_stuck);
      return fail_safe_a_;
    }
    innovation_status_ = InnovationStatus::ok;
    bool use = valid;
    if (!valid && !stuck) {
      innovation_.reset();  // its history ends at a reading it cannot judge
      if (++coasted_ > p_.coast_ticks) {
        latch(fault_of(status_));
        return fail_safe_a_;
      }
    } else {
      coasted_ = 0;
      if (p_.monitor_innovation) {
        use = trust(controller_.measured_position_m(measurement_v), stuck);
        if (state_ == DeviceState::fault) return fail_safe_a_;
      }
    }
    const S target = state_ == DeviceState::hold ? held_reference_m_ : r;
    // The deviation is judged against the filtered reference r_x: the design's own model of where
    // the spool goes (a step of r is a ramp of r_x the spool can follow).
    if (!use) {
      const S out = controller_.coast(target);
      deviation_.skip(controller_.filtered_reference_m());
      return out;
    }
    const S out = controller_.step(target, measurement_v);
    // The following gain is judged against the reading's run-time noise where it is learnt.
    const S noise2 = p_.monitor_innovation ? innovation_.noise_variance_m2() : S(0);
    if (p_.monitor_deviation &&
        deviation_.update(controller_.filtered_reference_m(),
                          controller_.measured_position_m(measurement_v), noise2)) {
      latch(deviation_.trip() == DeviationTrip::mean_square ? Fault::spool_not_following
                                                            : Fault::control_deviation);
      return fail_safe_a_;
    }
    if constexpr (IntegralCurrentControl<C, S>) {
      if (p_.monitor_drift &&
          drift_.update(controller_.integral_current_a(), controller_.filtered_reference_m())) {
        latch(Fault::sensor_drift);
        return fail_safe_a_;
      }
    }
    return out;
  }

  SupervisorParams<S> p_;
  Validation validation_;
  C controller_;
  S max_current_a_;
  S fail_safe_a_;
  MeasurementMonitor<S> measurement_;
  InnovationMonitor<S> innovation_;
  DeviationMonitor<S> deviation_;
  DriftMonitor<S> drift_;
  S output_a_;
  S last_reference_m_ = S(0);
  S held_reference_m_ = S(0);
  DeviceState state_ = DeviceState::init;
  Fault fault_ = Fault::none;
  MeasurementStatus status_ = MeasurementStatus::ok;
  ReferenceStatus reference_status_ = ReferenceStatus::ok;
  InnovationStatus innovation_status_ = InnovationStatus::ok;
  InnovationStatus distrust_ = InnovationStatus::ok;  // ok: trusted; else what began the distrust
  unsigned coasted_ = 0;
  unsigned distrusted_ = 0;
  unsigned trusted_ = 0;
  bool starting_ = false;
  bool hold_at_measurement_ = false;
};

}  // namespace ehvalve
