// The solenoid coil on its PWM bridge (plant side), and the coil under the drive's current
// regulator: the realistic inner loop between I_ref and the coil current.
#pragma once
#include <cmath>
#include <concepts>
#include <cstdint>

#include <ehvalve/control/coil_identification.hpp>
#include <ehvalve/control/current_regulator.hpp>
#include <ehvalve/numeric.hpp>
#include <ehvalve/plant/noise.hpp>
#include <ehvalve/plant/valve_params.hpp>

namespace ehvalve {

// u = R(ϑ)·i + L·di/dt + φ·ẋ, integrated exactly over one plant step h for the bridge voltage u
// and the velocity ẋ held: i⁺ = i_∞ + (i - i_∞)·e^{-h·R/L}, i_∞ = (u - φ·ẋ)/R. u is the bridge's
// mean voltage over the PWM period, clamped to [-U_s, +U_s] (fast decay to -U_s, 0 freewheeling);
// the period's current ripple (≤ U_s·T/(4L) = 15 mA p-p nominal) is averaged out. The driver's
// diodes block a reverse current: a current driven below zero stops at zero and stays there
// (exact: i_∞ < 0 then, so the exponential would have crossed zero inside the step).
template <std::floating_point S>
class Coil {
 public:
  // φ in V/(m/s) (= N/A, the force constant), h in s.
  Coil(const CoilParams<S>& params, S back_emf_v_per_m_per_s, S step_s, std::uint64_t seed) noexcept
      : supply_v_(params.supply_v),
        back_emf_(back_emf_v_per_m_per_s),
        inductance_h_(params.inductance_h),
        step_s_(step_s),
        sense_noise_a_(params.sense_noise_a),
        sense_offset_a_(params.sense_offset_a),
        noise_(seed) {
    set_resistance(params.resistance_at_temperature_ohm());
  }

  // One plant step with the bridge voltage and the spool velocity held; returns i at its end.
  constexpr S step(S voltage_v, S velocity_m_per_s) noexcept {
    const S u = clamp_or_low(voltage_v, -supply_v_, supply_v_);
    const S settle_a = (u - back_emf_ * velocity_m_per_s) * conductance_s_;
    const S next = current_a_ + response_ * (settle_a - current_a_);
    current_a_ = next > S(0) ? next : S(0);  // also catches a NaN velocity
    return current_a_;
  }

  // The current as the drive's sense reads it: I + offset + white noise (one draw per call).
  S sense() noexcept {
    const S noise = sense_noise_a_ > S(0) ? sense_noise_a_ * noise_.gaussian() : S(0);
    return current_a_ + sense_offset_a_ + noise;
  }

  // A new coil temperature (R(ϑ) = R_20·(1 + α·(ϑ - 20 °C))), the current carried over.
  void set_resistance(S resistance_ohm) noexcept {
    resistance_ohm_ = resistance_ohm;
    conductance_s_ = S(1) / resistance_ohm;
    response_ = -std::expm1(-step_s_ * resistance_ohm / inductance_h_);
  }

  constexpr void reset(S current_a) noexcept { current_a_ = current_a > S(0) ? current_a : S(0); }

  [[nodiscard]] constexpr S current_a() const noexcept { return current_a_; }
  [[nodiscard]] constexpr S supply_v() const noexcept { return supply_v_; }
  [[nodiscard]] constexpr S resistance_ohm() const noexcept { return resistance_ohm_; }
  [[nodiscard]] constexpr S sense_offset_a() const noexcept { return sense_offset_a_; }
  // L/R, s.
  [[nodiscard]] constexpr S time_constant_s() const noexcept {
    return inductance_h_ / resistance_ohm_;
  }
  // The voltage that holds `current_a` at `velocity_m_per_s`: R·I + φ·ẋ.
  [[nodiscard]] constexpr S holding_voltage_v(S current_a,
                                              S velocity_m_per_s = S(0)) const noexcept {
    return resistance_ohm_ * current_a + back_emf_ * velocity_m_per_s;
  }

 private:
  S supply_v_;
  S back_emf_;
  S inductance_h_;
  S step_s_;
  S sense_noise_a_;
  S sense_offset_a_;
  S resistance_ohm_{};
  S conductance_s_{};
  S response_{};  // 1 - e^{-h·R/L}
  S current_a_ = S(0);
  Noise<S> noise_;
};

// What a drive measures of this coil at commissioning (control/coil_identification.hpp): the
// test run on the coil model with its sense noise and offset, timed as RegulatedCoil times the
// regulator (the voltage of one period's step applied over the next), the spool held on its rest
// stop (no back-EMF). `drive` is the regulator's datasheet setting the test starts from; the test
// the one for that drive (CoilIdentificationParams::for_drive) unless given.
template <std::floating_point S>
[[nodiscard]] CoilEstimate<S> measure_coil(const CoilParams<S>& coil,
                                           const CurrentRegulatorParams<S>& drive, S step_s,
                                           unsigned steps_per_period, std::uint64_t seed,
                                           const CoilIdentificationParams<S>& test) noexcept {
  Coil<S> model(coil, S(0), step_s, seed);
  CoilIdentification<S> id(test, drive);
  S applied_v = S(0);
  while (!id.done()) {
    const S next_v = id.step(model.sense());
    for (unsigned k = 0; k < steps_per_period; ++k) model.step(applied_v, S(0));
    applied_v = next_v;
  }
  return id.estimate();
}
template <std::floating_point S>
[[nodiscard]] CoilEstimate<S> measure_coil(const CoilParams<S>& coil,
                                           const CurrentRegulatorParams<S>& drive, S step_s,
                                           unsigned steps_per_period, std::uint64_t seed) noexcept {
  return measure_coil(coil, drive, step_s, steps_per_period, seed,
                      CoilIdentificationParams<S>::for_drive(drive));
}

// The coil under a current regulator, timed as a drive runs it: at the first plant step of every
// PWM period the current is sensed and the regulator ticks once (10 plant steps per period at the
// default 5 µs step); the voltage it returns takes effect at the NEXT period start (one period of
// computation delay: the PWM compare register loads at the period boundary) and is held as the
// period's mean bridge voltage. The regulator gets no velocity estimate here (its back-EMF
// feedforward input is 0): the plant has no drive-side estimate to give it.
template <std::floating_point S, CurrentRegulatorBlock<S> Regulator = CurrentRegulator<S>>
class RegulatedCoil {
 public:
  RegulatedCoil(const CoilParams<S>& coil, const CurrentRegulatorParams<S>& regulator,
                S back_emf_v_per_m_per_s, S step_s, unsigned steps_per_period, std::uint64_t seed,
                bool sense_noise = true) noexcept
      : coil_(without_noise(coil, sense_noise), back_emf_v_per_m_per_s, step_s, seed),
        regulator_(regulator),
        steps_per_period_(steps_per_period == 0 ? 1 : steps_per_period) {}

  // One plant step with the current reference held; `velocity_m_per_s` drives the back-EMF.
  S substep(S reference_a, S velocity_m_per_s) noexcept {
    if (step_in_period_ == 0) {
      applied_v_ = pending_v_;
      applied_saturated_ = pending_saturated_;
      pending_v_ = regulator_.step(reference_a, coil_.sense(), S(0));
      pending_saturated_ = regulator_.saturated();
    }
    step_in_period_ = step_in_period_ + 1 == steps_per_period_ ? 0 : step_in_period_ + 1;
    return coil_.step(applied_v_, velocity_m_per_s);
  }

  // Static equilibrium at `current_a` (the spool at rest): the coil at I, the bridge and the
  // pending command at R·I, the regulator settled there (its reference and measurement both
  // I + the sense offset: equilibrium_reference_a()); the next step starts a PWM period.
  void reset(S current_a) noexcept {
    coil_.reset(current_a);
    const S hold_v = coil_.holding_voltage_v(coil_.current_a());
    regulator_.reset(equilibrium_reference_a(), hold_v);
    applied_v_ = pending_v_ = hold_v;
    applied_saturated_ = pending_saturated_ = false;
    step_in_period_ = 0;
  }

  void set_resistance(S resistance_ohm) noexcept { coil_.set_resistance(resistance_ohm); }

  // The reference that holds the present coil current: I plus the sense offset the regulator sees.
  [[nodiscard]] constexpr S equilibrium_reference_a() const noexcept {
    return coil_.current_a() + coil_.sense_offset_a();
  }

  [[nodiscard]] constexpr S current_a() const noexcept { return coil_.current_a(); }
  // The bridge's mean voltage over the present period, V: the regulator's command within the
  // coil's own supply (which the drive's settings may overstate).
  [[nodiscard]] constexpr S voltage_v() const noexcept {
    return clamp_or_low(applied_v_, -coil_.supply_v(), coil_.supply_v());
  }
  // Whether that voltage is at a supply limit: the regulator's output clamped to the supply it
  // knows, or its command beyond the coil's.
  [[nodiscard]] constexpr bool voltage_saturated() const noexcept {
    return applied_saturated_ ||
           !(applied_v_ <= coil_.supply_v() && applied_v_ >= -coil_.supply_v());
  }
  [[nodiscard]] constexpr const Coil<S>& coil() const noexcept { return coil_; }
  [[nodiscard]] constexpr const Regulator& regulator() const noexcept { return regulator_; }
  [[nodiscard]] constexpr Regulator& regulator() noexcept { return regulator_; }

 private:
  static constexpr CoilParams<S> without_noise(CoilParams<S> c, bool sense_noise) noexcept {
    if (!sense_noise) c.sense_noise_a = S(0);
    return c;
  }

  Coil<S> coil_;
  Regulator regulator_;
  unsigned steps_per_period_;
  unsigned step_in_period_ = 0;
  S applied_v_ = S(0);
  S pending_v_ = S(0);
  bool applied_saturated_ = false;
  bool pending_saturated_ = false;
};

}  // namespace ehvalve
