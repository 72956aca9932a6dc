// The valve plant: inner current loop (eq. 1's ideal delay line, or the coil under the drive's
// current regulator), dead band and lag (eq. 6), spool (eq. 2) and LVDT (eq. 7), advanced
// together one plant step h = T/N at a time.
#pragma once
#include <algorithm>
#include <cmath>
#include <concepts>
#include <cstddef>
#include <cstdint>

#include <ehvalve/control/coil_identification.hpp>
#include <ehvalve/control/current_regulator.hpp>
#include <ehvalve/plant/coil.hpp>
#include <ehvalve/plant/current_loop.hpp>
#include <ehvalve/plant/first_order_lag.hpp>
#include <ehvalve/plant/lvdt.hpp>
#include <ehvalve/plant/play_operator.hpp>
#include <ehvalve/plant/spool.hpp>
#include <ehvalve/plant/valve_params.hpp>
#include <ehvalve/status.hpp>

namespace ehvalve {

// Which effects the plant models; the default is all of them. Tests turn single ones off.
struct PlantOptions {
  bool friction = true;
  bool flow_force = true;
  bool current_jitter = true;
  bool sensor_noise = true;
  bool sensor_ripple = true;
  bool current_sense_noise = true;  // the regulated coil's current-sense noise (CoilParams)

  // Every physical effect, no random or periodic disturbance.
  [[nodiscard]] static constexpr PlantOptions noiseless() noexcept {
    return PlantOptions{.current_jitter = false,
                        .sensor_noise = false,
                        .sensor_ripple = false,
                        .current_sense_noise = false};
  }
};

// The drive's commissioning test (control/coil_identification.hpp, for the drive's settings) in the
// place of the current regulator: it ignores the reference and returns the test's bridge voltage.
// ValvePlant runs it on a copy of itself before the loops, so the spool is free: should the test's
// current lift it off its rest stop, the back-EMF of its motion enters the response, and the
// drive, which reads its LVDT through the test, stops that try (and tries at half the current).
template <std::floating_point S>
class CoilCommissioningBridge {
 public:
  explicit constexpr CoilCommissioningBridge(const CurrentRegulatorParams<S>& drive) noexcept
      : test_(CoilIdentificationParams<S>::for_drive(drive), drive) {}
  constexpr S step(S /*reference_a*/, S measured_a, S /*velocity*/) noexcept {
    return test_.step(measured_a);
  }
  constexpr void reset(S /*reference_a*/, S /*voltage_v*/) noexcept {}
  [[nodiscard]] constexpr bool saturated() const noexcept { return false; }
  constexpr void note_position_m(S position_m) noexcept { test_.note_position_m(position_m); }
  [[nodiscard]] constexpr bool done() const noexcept { return test_.done(); }
  [[nodiscard]] constexpr CoilEstimate<S> estimate() const noexcept { return test_.estimate(); }
  // The PWM periods the whole test takes at most (for_drive changes no period count).
  [[nodiscard]] static constexpr unsigned max_periods() noexcept {
    return CoilIdentificationParams<S>{}.max_periods();
  }

 private:
  CoilIdentification<S> test_;
};

// What ValvePlant runs its commissioning through: a regulator-shaped block that reads the position
// and ends with an estimate (CoilCommissioningBridge; a firmware build may substitute a noinline
// one, as it does the regulator).
template <class B, class S>
concept CoilCommissioningBlock = CurrentRegulatorBlock<B, S> && requires(B b, const B cb, S x) {
  b.note_position_m(x);
  { cb.done() } -> std::convertible_to<bool>;
  { cb.estimate() } -> std::convertible_to<CoilEstimate<S>>;
  { B::max_periods() } -> std::convertible_to<unsigned>;
};

// One sub-step [t_n, t_n+1): the spool, kicked by the lagged current at t_n (the staggered
// reading of semi-implicit Euler, x at t_n and v at t_n+1/2, keeps it second order where the
// forces are smooth); the inner loop -> play operator -> exact lag; the LVDT, driven by the
// spool's mean position over the step. Halving the step changes an open-loop response by ~2e-4
// of its size. The inner loop (ValveParams::inner_loop):
// - ideal: eq. 1's delay line, jitter redrawn at the first sub-step of every tick (counted from
//   construction or reset_at);
// - regulated_coil: the coil (coil.hpp: u = R(ϑ)·i + L·di/dt + φ·ẋ, with the spool's mean
//   velocity over the step for the back-EMF) under `Regulator`, which runs once per PWM period
//   (10 sub-steps at the default 5 µs step and 20 kHz: two periods per tick, the first at the
//   tick start) on the sensed current; its voltage takes effect at the next period boundary (one
//   period of computation delay, in RegulatedCoil). A firmware build may substitute its own
//   (noinline) regulator type, and its own commissioning block.
// Constructed powered off: I = 0, c_b = -w/2, c = 0, resting on X_min.
template <std::floating_point S, CurrentRegulatorBlock<S> Regulator = CurrentRegulator<S>,
          CoilCommissioningBlock<S> Commissioning = CoilCommissioningBridge<S>>
class ValvePlant {
 public:
  // Delay-line capacity in plant steps: tau = 0.2 ms fits down to h = 0.2 us (N = 500).
  static constexpr std::size_t delay_capacity = 1024;

  explicit ValvePlant(const ValveParams<S>& params, std::uint64_t seed = 1) noexcept
      : ValvePlant(params, PlantOptions{}, seed) {}

  ValvePlant(const ValveParams<S>& params, const PlantOptions& options,
             std::uint64_t seed = 1) noexcept
      : ValvePlant(params, options, seed, stream_seed(seed, 3)) {}

  // The parameters' verdict, or (ideal loop) current.delay_s when tau/h needs more than
  // delay_capacity steps.
  [[nodiscard]] constexpr Validation validation() const noexcept {
    const Validation v = params_.validate();
    return v.ok() && !regulated() ? current_.validation() : v;
  }

  // Advances one plant step (params().step_s()) with the current reference held; returns V_m.
  S substep(S current_reference_a) noexcept {
    // The spool first: its kick is the lagged current at t_n, which this step's coil current
    // does not change; the coil then sees the step's mean velocity (x⁺ - x)/h for its back-EMF.
    const S lagged_at_start_a = lag_.output();
    const S position_before_m = spool_.position_m();
    spool_.step(lagged_at_start_a);
    S coil_a;
    if (regulated()) {
      coil_a = coil_.substep(current_reference_a,
                             (spool_.position_m() - position_before_m) * inverse_step_);
    } else {
      if (substep_in_tick_ == 0) current_.draw_jitter();
      coil_a = current_.step(current_reference_a);
    }
    substep_in_tick_ = substep_in_tick_ + 1 == params_.substeps ? 0 : substep_in_tick_ + 1;
    lag_.step(play_.step(coil_a));
    return sensor_.step(S(0.5) * (position_before_m + spool_.position_m()));
  }

  // Static equilibrium at `position_m` (clamped to the stops): spring and flow force balanced by
  // phi*c, bristles relaxed, the dead band on its rising-current edge (I = c + w/2), the inner loop
  // settled at that current (the delay line full of it; or the coil at I, the bridge at R(ϑ)·I and
  // the regulator's state holding it), the sensor settled; the next sub-step starts a tick.
  void reset_at(S position_m) noexcept {
    spool_.reset(position_m);
    const S lagged_a = spool_.holding_current_a(spool_.position_m());
    lag_.reset(lagged_a);
    play_.reset(lagged_a);
    equilibrium_current_a_ = lagged_a + S(0.5) * params_.hysteresis.dead_band_width_a;
    current_.reset(equilibrium_current_a_);
    coil_.reset(equilibrium_current_a_);
    if (regulated()) equilibrium_current_a_ = coil_.equilibrium_reference_a();  // I + sense offset
    sensor_.reset(spool_.position_m());
    substep_in_tick_ = 0;
  }

  // Run-time changes of the operating condition, exact at the step they are made: the state
  // (motion, bristles, current, lag, sensor) carries over. The pressure drop is in Pa.
  void set_pressure_drop_pa(S pressure_drop_pa) noexcept {
    params_.flow.pressure_drop_pa = pressure_drop_pa;
    spool_.set_flow_force(flow_params(params_, options_));
  }
  void set_friction(const FrictionParams<S>& friction) noexcept {
    params_.friction = friction;
    spool_.set_friction(friction);
  }

  // A new coil temperature ϑ (regulated_coil): R(ϑ) = R_20·(1 + α·(ϑ - 20 °C)), the state carried
  // over; the regulator keeps its design values.
  void set_coil_temperature_c(S temperature_c) noexcept {
    params_.coil.temperature_c = temperature_c;
    coil_.set_resistance(params_.coil.resistance_at_temperature_ohm());
  }

  // The current reference that holds reset_at's position (may exceed I_max at very high dp); with
  // the regulated coil it includes the current sense's offset.
  [[nodiscard]] constexpr S equilibrium_current_a() const noexcept {
    return equilibrium_current_a_;
  }

  [[nodiscard]] constexpr S position_m() const noexcept { return spool_.position_m(); }
  [[nodiscard]] constexpr S velocity_m_per_s() const noexcept { return spool_.velocity_m_per_s(); }
  // The true coil current I.
  [[nodiscard]] constexpr S coil_current_a() const noexcept {
    return regulated() ? coil_.current_a() : current_.current_a();
  }
  // regulated_coil: the bridge's mean voltage over the present PWM period, and whether it is a
  // regulator output clamped to the supply (the "voltage use"); ideal loop: 0 and false.
  [[nodiscard]] constexpr S coil_voltage_v() const noexcept {
    return regulated() ? coil_.voltage_v() : S(0);
  }
  [[nodiscard]] constexpr bool coil_voltage_saturated() const noexcept {
    return regulated() && coil_.voltage_saturated();
  }
  [[nodiscard]] constexpr bool regulated() const noexcept {
    return params_.inner_loop == InnerLoop::regulated_coil;
  }
  // How far the commissioning test moved the spool off its rest stop, m (0 without the test;
  // the test assumes 0, control/coil_identification.hpp).
  [[nodiscard]] constexpr S commissioning_travel_m() const noexcept {
    return commissioning_.travel_m;
  }
  // The commissioning test's verdict: ok (or no test run), else the field it names (the regulator
  // then runs at the datasheet's L̂).
  [[nodiscard]] constexpr Validation commissioning_validation() const noexcept {
    return commissioning_.validation;
  }
  [[nodiscard]] constexpr const RegulatedCoil<S, Regulator>& regulated_coil() const noexcept {
    return coil_;
  }
  [[nodiscard]] constexpr S lagged_current_a() const noexcept { return lag_.output(); }
  [[nodiscard]] constexpr S sensor_voltage_v() const noexcept { return sensor_.output_v(); }
  [[nodiscard]] constexpr const ValveParams<S>& params() const noexcept { return params_; }

 private:
  template <std::floating_point T, CurrentRegulatorBlock<T> R, CoilCommissioningBlock<T> C>
  friend class ValvePlant;

  // The coil's sense noise from `coil_seed` (stream 3 of the plant's seed; the commissioning
  // bench's, stream 4 of it).
  ValvePlant(const ValveParams<S>& params, const PlantOptions& options, std::uint64_t seed,
             std::uint64_t coil_seed) noexcept
      : params_(params),
        options_(options),
        commissioning_(commission(params, options, seed)),
        current_(jitter_params(params, options), params.step_s(), stream_seed(seed, 1)),
        coil_(params.coil, commissioning_.regulator, params.spool.force_per_current_n_per_a,
              params.step_s(), steps_per_period(params), coil_seed, options.current_sense_noise),
        play_(params.hysteresis.dead_band_width_a, -S(0.5) * params.hysteresis.dead_band_width_a),
        lag_(params.hysteresis.lag_time_constant_s, params.step_s()),
        spool_(params.spool, params.friction, flow_params(params, options), params.step_s(),
               options.friction),
        sensor_(sensor_params(params, options), params.step_s(), stream_seed(seed, 2)) {
    sensor_.reset(spool_.position_m());
  }

  static constexpr CurrentLoopParams<S> jitter_params(const ValveParams<S>& p,
                                                      const PlantOptions& o) noexcept {
    CurrentLoopParams<S> c = p.current;
    if (!o.current_jitter) c.jitter_a = S(0);
    return c;
  }
  // What the drive's commissioning found: the regulator it runs (valve.regulator with the L̂ its
  // test measured, or as given with CoilCommissioning::datasheet) and how far the test moved the
  // spool.
  struct CommissioningResult {
    CurrentRegulatorParams<S> regulator;
    S travel_m = S(0);
    Validation validation{};  // the test's verdict (ok without a test)
  };
  // The test runs on a copy of this plant (same physics, the coil's sense on its own noise
  // stream) powered off and resting on X_min, for the test's bounded number of PWM periods; the
  // drive reads its position through it (a moved spool fails the test: the datasheet's L̂).
  static CommissioningResult commission(const ValveParams<S>& p, const PlantOptions& o,
                                        std::uint64_t seed) noexcept {
    if (p.coil_commissioning != CoilCommissioning::measured ||
        p.inner_loop != InnerLoop::regulated_coil || !p.validate().ok())
      return {p.regulator};
    ValveParams<S> bench_valve = p;
    bench_valve.coil_commissioning = CoilCommissioning::datasheet;  // the bench runs the test
    // The coil's sense on stream 4, the rest of the bench's noise apart from the plant's (stream
    // 5).
    ValvePlant<S, Commissioning, Commissioning> bench(bench_valve, o, stream_seed(seed, 5),
                                                      stream_seed(seed, 4));
    Commissioning& test = bench.coil_.regulator();
    const std::size_t steps = std::size_t(Commissioning::max_periods()) * steps_per_period(p);
    const S rest_m = bench.position_m();
    const unsigned per_period = steps_per_period(p);
    S travel_m = S(0);
    for (std::size_t k = 0; k < steps && !test.done(); ++k) {
      // The drive's position reading, once per PWM period: the LVDT at its nominal gain and bias.
      if (k % per_period == 0)
        test.note_position_m((bench.sensor_voltage_v() - p.sensor.bias_v) / p.sensor.gain_v_per_m);
      (void)bench.substep(S(0));
      travel_m = std::max(travel_m, std::abs(bench.position_m() - rest_m));
    }
    const CoilEstimate<S> measured = test.estimate();
    return {commissioned_regulator(p.regulator, measured), travel_m, measured.validation};
  }
  // Plant steps per PWM period (validate() checks it is whole when the coil is regulated).
  static unsigned steps_per_period(const ValveParams<S>& p) noexcept {
    const S n = S(1) / (p.coil.pwm_frequency_hz * p.step_s());
    return n >= S(1) && n <= S(1e5) ? static_cast<unsigned>(std::lround(n)) : 1U;
  }
  static constexpr FlowForceParams<S> flow_params(const ValveParams<S>& p,
                                                  const PlantOptions& o) noexcept {
    FlowForceParams<S> f = p.flow;
    if (!o.flow_force) f.pressure_drop_pa = S(0);  // k_f = b_f = 0
    return f;
  }
  static constexpr SensorParams<S> sensor_params(const ValveParams<S>& p,
                                                 const PlantOptions& o) noexcept {
    SensorParams<S> s = p.sensor;
    if (!o.sensor_noise) s.noise_density_m_per_sqrt_hz = S(0);
    if (!o.sensor_ripple) s.ripple_amplitude_v.fill(S(0));
    return s;
  }

  ValveParams<S> params_;
  PlantOptions options_;
  CommissioningResult commissioning_;
  CurrentLoop<S, delay_capacity> current_;
  RegulatedCoil<S, Regulator> coil_;
  PlayOperator<S> play_;
  FirstOrderLag<S> lag_;
  Spool<S> spool_;
  Lvdt<S> sensor_;
  S equilibrium_current_a_ = S(0);
  S inverse_step_ = S(1) / params_.step_s();
  unsigned substep_in_tick_ = 0;
};

}  // namespace ehvalve
