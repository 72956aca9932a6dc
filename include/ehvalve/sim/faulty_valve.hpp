// The valve plant with faults injected (docs/SUPERVISION.md): a Plant for sim/closed_loop.hpp
// that breaks the sensor, the supply pressure, the friction, the current driver or the spool's
// motion at the times of its FaultSpecs (sim/fault_spec.hpp). Host-side (allocates, libm).
#pragma once
#include <algorithm>
#include <concepts>
#include <cstdint>
#include <limits>
#include <optional>
#include <span>
#include <vector>

#include <ehvalve/plant/valve.hpp>
#include <ehvalve/plant/valve_params.hpp>
#include <ehvalve/sim/fault_spec.hpp>

namespace ehvalve {

// The valve with faults injected (a Plant for sim/closed_loop.hpp). Sensor faults replace the
// returned voltage; the current limit clamps the reference entering the current loop (the same
// as the driver's own clamp up to its ±1.5 mA jitter). Pressure and friction faults change the
// plant's parameters at the tick boundary where they start or end (ValvePlant's setters), the
// motion carrying over.
template <std::floating_point S>
class FaultyValve {
 public:
  FaultyValve(const ValveParams<S>& params, std::uint64_t seed, std::span<const FaultSpec> faults,
              const PlantOptions& options = {})
      : nominal_(params),
        faults_(faults.begin(), faults.end()),
        plant_(params, options, seed),
        sensor_v_(plant_.sensor_voltage_v()) {}

  void reset_at(S position_m) {
    plant_.reset_at(position_m);
    sensor_v_ = plant_.sensor_voltage_v();
    jam_m_.reset();
    stuck_v_.reset();
  }

  // One plant step. The step's time is its start, so a fault from T + D covers the steps that
  // start in [T, T + D): D = one tick freezes exactly one tick's readings.
  S substep(S current_reference_a) {
    const double t = static_cast<double>(substep_) * static_cast<double>(nominal_.step_s());
    if (substep_ % nominal_.substeps == 0) apply_operating_condition(t);
    ++substep_;
    S i = current_reference_a;
    for (const FaultSpec& f : faults_)
      if (f.kind == FaultKind::current_limit && f.active_at(t))
        i = std::min(i, static_cast<S>(f.value));
    const S v = plant_.substep(i);
    // A jammed spool stays at jam_m_: the plant's motion behind it is hidden, its reading shifted
    // back by what the LVDT's gain makes of that motion, so the noise and ripple stay live.
    const bool jammed = any_active(FaultKind::spool_jam, t);
    if (jammed && !jam_m_) jam_m_ = plant_.position_m();
    if (!jammed) jam_m_.reset();
    sensor_v_ = jam_m_ ? v - sensor_gain_v_per_m() * (plant_.position_m() - *jam_m_) : v;
    for (const FaultSpec& f : faults_) {
      if (!f.active_at(t)) continue;
      if (f.kind == FaultKind::sensor_nan) sensor_v_ = std::numeric_limits<S>::quiet_NaN();
      if (f.kind == FaultKind::sensor_open) sensor_v_ = nominal_.sensor.saturation_v;
      if (f.kind == FaultKind::sensor_drift) sensor_v_ += static_cast<S>(f.value * (t - f.time_s));
      if (f.kind == FaultKind::sensor_jump) sensor_v_ += static_cast<S>(f.value);
      if (f.kind == FaultKind::sensor_stuck) {
        if (!stuck_v_) stuck_v_ = sensor_v_;
        sensor_v_ = *stuck_v_;
      }
    }
    if (stuck_v_ && !any_active(FaultKind::sensor_stuck, t)) stuck_v_.reset();
    return sensor_v_;
  }

  [[nodiscard]] S position_m() const noexcept { return jam_m_ ? *jam_m_ : plant_.position_m(); }
  [[nodiscard]] S velocity_m_per_s() const noexcept {
    return jam_m_ ? S(0) : plant_.velocity_m_per_s();
  }
  [[nodiscard]] S coil_current_a() const noexcept { return plant_.coil_current_a(); }
  [[nodiscard]] S sensor_voltage_v() const noexcept { return sensor_v_; }
  [[nodiscard]] S equilibrium_current_a() const noexcept { return plant_.equilibrium_current_a(); }
  [[nodiscard]] const ValveParams<S>& params() const noexcept { return nominal_; }
  [[nodiscard]] const ValvePlant<S>& plant() const noexcept { return plant_; }

 private:
  [[nodiscard]] S sensor_gain_v_per_m() const noexcept {
    return nominal_.sensor.gain_v_per_m * (S(1) + nominal_.sensor.gain_error);
  }

  [[nodiscard]] bool any_active(FaultKind k, double t) const noexcept {
    return std::any_of(faults_.begin(), faults_.end(),
                       [&](const FaultSpec& f) { return f.kind == k && f.active_at(t); });
  }

  void apply_operating_condition(double t) {
    S pressure_drop_pa = nominal_.flow.pressure_drop_pa;
    FrictionParams<S> friction = nominal_.friction;
    for (const FaultSpec& f : faults_) {
      if (!f.active_at(t)) continue;
      if (f.kind == FaultKind::pressure_step) pressure_drop_pa = static_cast<S>(f.value) * S(1e5);
      if (f.kind == FaultKind::friction_x10) {
        friction.coulomb_n *= S(10);
        friction.stiction_n *= S(10);
        friction.viscous_n_s_per_m *= S(10);
      }
    }
    const ValveParams<S>& now = plant_.params();
    if (pressure_drop_pa < now.flow.pressure_drop_pa ||
        pressure_drop_pa > now.flow.pressure_drop_pa)
      plant_.set_pressure_drop_pa(pressure_drop_pa);
    if (friction.coulomb_n < now.friction.coulomb_n || friction.coulomb_n > now.friction.coulomb_n)
      plant_.set_friction(friction);
  }

  ValveParams<S> nominal_;
  std::vector<FaultSpec> faults_;
  ValvePlant<S> plant_;
  S sensor_v_;
  std::optional<S> stuck_v_;
  std::optional<S> jam_m_;
  std::uint64_t substep_ = 0;
};

}  // namespace ehvalve
