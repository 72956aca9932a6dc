// The nominal valve of docs/MODEL.md §8 as documented defaults (SI units): every plant model and
// every example starts from these, and every value can be overridden.
#pragma once
#include <array>
#include <cmath>
#include <concepts>
#include <cstddef>
#include <numbers>

#include <ehvalve/control/current_regulator.hpp>
#include <ehvalve/field_range.hpp>
#include <ehvalve/numeric.hpp>
#include <ehvalve/status.hpp>

namespace ehvalve {

// Current regulator seen from the position loop (eq. 1): a pure delay plus bounded jitter.
template <std::floating_point S>
struct CurrentLoopParams {
  S delay_s = S(0.2e-3);       // tau, 0.2 ms
  S jitter_a = S(1.5e-3);      // |e_t| bound, uniform, redrawn each tick
  S max_current_a = S(3);      // I_max; the current is clamped to [0, I_max]
  S slew_rate_a_per_s = S(0);  // dI/dt limit; 0 turns it off (about 800 A/s when on)
};

// The true solenoid coil and its bridge (u = R(ϑ)·i + L·di/dt + φ·ẋ, φ from SpoolParams): a
// typical 24 V proportional solenoid for 2.5-3 A (catalogue coils of this class: 3-5 Ω, 15-30 mH).
template <std::floating_point S>
struct CoilParams {
  S resistance_ohm = S(3.5);                    // R_20, at 20 °C
  S temperature_coefficient_per_k = S(0.0039);  // α of copper: R(ϑ) = R_20·(1 + α·(ϑ - 20 °C))
  S temperature_c = S(20);                      // ϑ (80 °C, a hot coil: 4.3 Ω)
  S inductance_h = S(20e-3);                    // L
  S supply_v = S(24);                           // U_s, 20-30 V; the bridge gives [-U_s, +U_s]
  S pwm_frequency_hz = S(20e3);                 // the bridge's period, averaged over
  S sense_noise_a = S(1e-3);                    // current-sense white noise, RMS per sample
  S sense_offset_a = S(0);                      // current-sense offset (measured = I + offset)

  // R(ϑ), Ω.
  [[nodiscard]] constexpr S resistance_at_temperature_ohm() const noexcept {
    return resistance_ohm * (S(1) + temperature_coefficient_per_k * (temperature_c - S(20)));
  }
  [[nodiscard]] constexpr S period_s() const noexcept { return S(1) / pwm_frequency_hz; }

  // Each field's admissible interval (closed), checked in this order by validate().
  [[nodiscard]] constexpr std::array<FieldRange<S>, 8> ranges() const noexcept {
    return {{
        {"coil.resistance_ohm", resistance_ohm, S(1e-3), S(1e3)},
        {"coil.temperature_coefficient_per_k", temperature_coefficient_per_k, S(0), S(0.01)},
        {"coil.temperature_c", temperature_c, S(-60), S(250)},
        {"coil.inductance_h", inductance_h, S(1e-6), S(10)},
        {"coil.supply_v", supply_v, S(1), S(1e3)},
        {"coil.pwm_frequency_hz", pwm_frequency_hz, S(100), S(1e6)},
        {"coil.sense_noise_a", sense_noise_a, S(0), S(1)},
        {"coil.sense_offset_a", sense_offset_a, S(-1), S(1)},
    }};
  }

  // Names the first field outside its physical range (or not finite).
  [[nodiscard]] constexpr Validation validate() const noexcept { return check_ranges(ranges()); }
};

// Which inner loop the plant runs between I_ref and the coil current.
enum class InnerLoop : unsigned char {
  ideal,           // eq. 1: the paper's delay line (CurrentLoopParams), follows any reference
  regulated_coil,  // the coil (CoilParams) under the drive's CurrentRegulator at the PWM rate
};

// Where the drive's current regulator takes its L̂ from (regulated_coil).
enum class CoilCommissioning : unsigned char {
  measured,   // the drive's commissioning test at power-up (control/coil_identification.hpp)
  datasheet,  // regulator.inductance_h as given
};

// Magnetic hysteresis (eq. 6): play operator of total width w, then a first-order lag.
template <std::floating_point S>
struct HysteresisParams {
  S dead_band_width_a = S(0.3);       // w, total width (±w/2), unit-slope edges
  S lag_time_constant_s = S(1.5e-3);  // tau_a, 1-2 ms
};

// Solenoid, plunger and spool (eq. 2-3, 5): mass-spring with the spring preload balanced by
// phi*I_0 at x = 0 (friction aside).
template <std::floating_point S>
struct SpoolParams {
  S mass_kg = S(0.1);
  S natural_frequency_hz = S(50);       // f_o = sqrt(K/m)/(2 pi)
  S force_per_current_n_per_a = S(35);  // phi
  S bias_current_a = S(1.5);            // I_0, balances the preload at x = 0
  S min_position_m = S(-2.5e-3);        // X_min, rest stop
  S max_position_m = S(1.25e-3);        // X_max, end stop

  [[nodiscard]] constexpr S spring_stiffness_n_per_m() const noexcept {
    const S w = S(2) * std::numbers::pi_v<S> * natural_frequency_hz;
    return mass_kg * w * w;
  }
  // X_0 = phi*I_0/K (eq. 5).
  [[nodiscard]] constexpr S preload_deflection_m() const noexcept {
    return force_per_current_n_per_a * bias_current_a / spring_stiffness_n_per_m();
  }
  // b = K/phi: the current that moves the spool by one metre in steady state, A/m.
  [[nodiscard]] constexpr S current_per_position_a_per_m() const noexcept {
    return spring_stiffness_n_per_m() / force_per_current_n_per_a;
  }
};

// LuGre friction (Canudas de Wit et al. 1995); sigma1 = sqrt(sigma0*m).
template <std::floating_point S>
struct FrictionParams {
  S coulomb_n = S(0.5);                   // F_c
  S stiction_n = S(0.8);                  // F_st
  S stribeck_velocity_m_per_s = S(5e-3);  // v_s
  S bristle_stiffness_n_per_m = S(5e5);   // sigma0
  S bristle_damping_n_s_per_m = S(224);   // sigma1
  S viscous_n_s_per_m = S(5);             // sigma2
};

// Flow force closing the valve (Merritt): steady k_f = 0.43*w_f*dp beyond the lap, capped at
// full opening, and transient damping b_f = 2*L_d*C_d*w_f*sqrt(rho*dp). Both vanish at dp = 0.
template <std::floating_point S>
struct FlowForceParams {
  S pressure_drop_pa = S(20e5);       // dp, 20 bar (the paper's P_s); 100 bar is "high"
  S area_gradient_m = S(2.5e-3);      // w_f
  S lap_m = S(0.05e-3);               // overlap around the hydraulic zero
  S damping_length_m = S(5e-3);       // L_d
  S discharge_coefficient = S(0.61);  // C_d
  S oil_density_kg_per_m3 = S(870);   // rho

  [[nodiscard]] constexpr S steady_stiffness_n_per_m() const noexcept {
    return S(0.43) * area_gradient_m * pressure_drop_pa;
  }
  [[nodiscard]] S damping_n_s_per_m() const noexcept {
    using std::sqrt;
    return S(2) * damping_length_m * discharge_coefficient * area_gradient_m *
           sqrt(oil_density_kg_per_m3 * pressure_drop_pa);
  }
};

// LVDT (eq. 7): first-order low-pass, gain K_s(1 + dK_s), bias, saturation; input-referred
// white noise of one-sided density A_n and ripple at harmonics k*f_s of the excitation; and the
// drive's reading of it, the tick mean rounded to its ADC's step q (0: exact).
template <std::floating_point S>
struct SensorParams {
  static constexpr std::size_t ripple_harmonics = 3;
  S gain_v_per_m = S(3300);                    // K_s
  S gain_error = S(0.005);                     // dK_s, +0.5 %
  S bias_v = S(5e-3);                          // b_0
  S bandwidth_hz = S(500);                     // 1/(2 pi tau_s)
  S saturation_v = S(10);                      // V_m,max
  S noise_density_m_per_sqrt_hz = S(0.04e-6);  // A_n, input-referred (times K_s in volts)
  S excitation_frequency_hz = S(4800);         // f_s, "close to 5 kHz"
  std::array<S, ripple_harmonics> ripple_amplitude_v = {S(10e-3), S(3e-3), S(1e-3)};  // E_k
  S resolution_v = S(0);  // q, 0 or 1 nV-1 V; e.g. 20 V / 2^12 = 4.88 mV for 12 bits over ±10 V
};

namespace detail {
// Equal C strings (constexpr, no <cstring>).
[[nodiscard]] constexpr bool same_name(const char* a, const char* b) noexcept {
  if (a == nullptr || b == nullptr) return a == b;
  for (; *a != '\0' && *a == *b; ++a, ++b) {
  }
  return *a == *b;
}
}  // namespace detail

// The whole valve plus the loop timing: control tick T and plant sub-steps per tick.
template <std::floating_point S>
struct ValveParams {
  S tick_s = S(100e-6);    // T, 10 kHz
  unsigned substeps = 20;  // plant steps per tick (5 us by default), 1 to max_substeps
  static constexpr unsigned max_substeps = 1000;
  static constexpr S min_resolution_v = S(1e-9);  // sensor.resolution_v: 0 or at least this
  CurrentLoopParams<S> current{};
  HysteresisParams<S> hysteresis{};
  // The inner loop: regulated_coil (the default) the coil under the drive's regulator; ideal the
  // paper's eq. 1, kept for its comparison.
  InnerLoop inner_loop = InnerLoop::regulated_coil;
  CoilParams<S> coil{};                   // the true coil and bridge (regulated_coil)
  CurrentRegulatorParams<S> regulator{};  // the drive's regulator settings (R̂, L̂, bandwidth, U_s)
  CoilCommissioning coil_commissioning = CoilCommissioning::measured;  // the drive's L̂
  SpoolParams<S> spool{};
  FrictionParams<S> friction{};
  FlowForceParams<S> flow{};
  SensorParams<S> sensor{};

  [[nodiscard]] constexpr S step_s() const noexcept { return tick_s / static_cast<S>(substeps); }

  // The drive's current limit, A: the current loop's, and on the regulated coil its regulator's.
  [[nodiscard]] constexpr S drive_max_current_a() const noexcept {
    return inner_loop == InnerLoop::regulated_coil &&
                   regulator.max_current_a < current.max_current_a
               ? regulator.max_current_a
               : current.max_current_a;
  }

  // The same valve at another pressure drop, in bar.
  [[nodiscard]] constexpr ValveParams at_pressure_bar(S bar) const noexcept {
    ValveParams p = *this;
    p.flow.pressure_drop_pa = bar * S(1e5);
    return p;
  }

  // Each real field's admissible interval (the upper end 1e30 where none), checked in this
  // order by validate(); the cross-field rules follow in validate().
  [[nodiscard]] constexpr std::array<FieldRange<S>, 36> ranges() const noexcept;

  // Names the first field outside its physical range (or not finite).
  [[nodiscard]] constexpr Validation validate() const noexcept;
};

template <std::floating_point S>
constexpr std::array<FieldRange<S>, 36> ValveParams<S>::ranges() const noexcept {
  const S inf = S(1e30);  // no upper bound
  return {{
      {"tick_s", tick_s, S(0), S(1e-2), true},
      {"current.delay_s", current.delay_s, S(0), S(0.5e-3)},
      {"current.jitter_a", current.jitter_a, S(0), S(0.1)},
      {"current.max_current_a", current.max_current_a, S(0), S(100), true},
      {"current.slew_rate_a_per_s", current.slew_rate_a_per_s, S(0), inf},
      {"hysteresis.dead_band_width_a", hysteresis.dead_band_width_a, S(0), current.max_current_a},
      // Below a microsecond (the plant's step is 5 µs) the lag is none, and its sampled model
      // underflows (1e-300 s gave a zero plant response and a loop check without crossovers).
      {"hysteresis.lag_time_constant_s", hysteresis.lag_time_constant_s, S(1e-6), S(1)},
      {"spool.mass_kg", spool.mass_kg, S(0), S(100), true},
      {"spool.natural_frequency_hz", spool.natural_frequency_hz, S(0), S(1e4), true},
      {"spool.force_per_current_n_per_a", spool.force_per_current_n_per_a, S(0), S(1e4), true},
      {"spool.bias_current_a", spool.bias_current_a, S(0), current.max_current_a, true},
      {"spool.min_position_m", spool.min_position_m, S(-1), S(0)},
      {"spool.max_position_m", spool.max_position_m, S(0), S(1), true},
      {"friction.coulomb_n", friction.coulomb_n, S(0), inf},
      {"friction.stiction_n", friction.stiction_n, friction.coulomb_n, inf},
      {"friction.stribeck_velocity_m_per_s", friction.stribeck_velocity_m_per_s, S(0), inf, true},
      {"friction.bristle_stiffness_n_per_m", friction.bristle_stiffness_n_per_m, S(0), inf, true},
      {"friction.bristle_damping_n_s_per_m", friction.bristle_damping_n_s_per_m, S(0), inf},
      {"friction.viscous_n_s_per_m", friction.viscous_n_s_per_m, S(0), inf},
      {"flow.pressure_drop_pa", flow.pressure_drop_pa, S(0), S(500e5)},
      {"flow.area_gradient_m", flow.area_gradient_m, S(0), S(1)},
      {"flow.lap_m", flow.lap_m, S(0), spool.max_position_m, false, true},  // a valve that opens
      {"flow.damping_length_m", flow.damping_length_m, S(0), S(1)},
      {"flow.discharge_coefficient", flow.discharge_coefficient, S(0), S(1)},
      {"flow.oil_density_kg_per_m3", flow.oil_density_kg_per_m3, S(0), S(2e3), true},
      {"sensor.gain_v_per_m", sensor.gain_v_per_m, S(0), inf, true},
      {"sensor.gain_error", sensor.gain_error, S(-0.5), S(0.5)},
      {"sensor.bias_v", sensor.bias_v, -sensor.saturation_v, sensor.saturation_v},
      {"sensor.bandwidth_hz", sensor.bandwidth_hz, S(0), inf, true},
      {"sensor.saturation_v", sensor.saturation_v, S(0), inf, true},
      {"sensor.noise_density_m_per_sqrt_hz", sensor.noise_density_m_per_sqrt_hz, S(0), S(1e-3)},
      {"sensor.excitation_frequency_hz", sensor.excitation_frequency_hz, S(0), inf, true},
      {"sensor.ripple_amplitude_v", sensor.ripple_amplitude_v[0], S(0), sensor.saturation_v},
      {"sensor.ripple_amplitude_v", sensor.ripple_amplitude_v[1], S(0), sensor.saturation_v},
      {"sensor.ripple_amplitude_v", sensor.ripple_amplitude_v[2], S(0), sensor.saturation_v},
      {"sensor.resolution_v", sensor.resolution_v, S(0), S(1)},
  }};
}

template <std::floating_point S>
constexpr Validation ValveParams<S>::validate() const noexcept {
  if (const Validation v = check_ranges(ranges()); !v) return v;
  if (substeps == 0 || substeps > max_substeps) return reject(Status::out_of_range, "substeps");
  if (spool.min_position_m >= spool.max_position_m)
    return reject(Status::out_of_range, "spool.min_position_m");
  if (inner_loop != InnerLoop::ideal && inner_loop != InnerLoop::regulated_coil)
    return reject(Status::out_of_range, "inner_loop");
  if (coil_commissioning != CoilCommissioning::measured &&
      coil_commissioning != CoilCommissioning::datasheet)
    return reject(Status::out_of_range, "coil_commissioning");
  if (const Validation c = coil.validate(); !c.ok()) return c;
  if (const Validation r = regulator.validate(); !r.ok()) {
    // The regulator's own field names, under "regulator.": a static table, no string building.
    struct Name {
      const char* field;
      const char* qualified;
    };
    constexpr Name names[] = {{"resistance_ohm", "regulator.resistance_ohm"},
                              {"inductance_h", "regulator.inductance_h"},
                              {"supply_v", "regulator.supply_v"},
                              {"pwm_frequency_hz", "regulator.pwm_frequency_hz"},
                              {"bandwidth_hz", "regulator.bandwidth_hz"},
                              {"max_current_a", "regulator.max_current_a"},
                              {"law", "regulator.law"},
                              {"disturbance_bandwidth_hz", "regulator.disturbance_bandwidth_hz"},
                              {"back_emf_v_per_m_per_s", "regulator.back_emf_v_per_m_per_s"}};
    for (const Name& n : names)
      if (detail::same_name(n.field, r.field)) return reject(r.status, n.qualified);
    return reject(r.status, "regulator");
  }
  if (inner_loop == InnerLoop::regulated_coil) {
    // The regulator runs at the bridge's own clock: a whole number of plant steps per PWM period
    // and of periods per tick.
    const S per_tick = tick_s * coil.pwm_frequency_hz;
    const S per_step = step_s() * coil.pwm_frequency_hz;
    const auto periods = static_cast<unsigned>(per_tick + S(0.5));
    if (periods == 0 ||
        !(per_tick - static_cast<S>(periods) < S(1e-4) * per_tick &&
          static_cast<S>(periods) - per_tick < S(1e-4) * per_tick) ||
        !(per_step <= S(1)) || substeps % periods != 0)
      return reject(Status::out_of_range, "coil.pwm_frequency_hz");
    const S mismatch = regulator.pwm_frequency_hz - coil.pwm_frequency_hz;
    if (!(mismatch < S(1e-6) * coil.pwm_frequency_hz &&
          -mismatch < S(1e-6) * coil.pwm_frequency_hz))
      return reject(Status::out_of_range, "regulator.pwm_frequency_hz");
  }
  // An ADC step of less than a nanovolt is no ADC (and V/q would overflow): 0 reads exactly.
  if (sensor.resolution_v > S(0) && sensor.resolution_v < min_resolution_v)
    return reject(Status::out_of_range, "sensor.resolution_v");
  return {};
}

}  // namespace ehvalve
