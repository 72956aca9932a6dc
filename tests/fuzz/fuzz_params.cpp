// libFuzzer harness for parameter validation (tests/fuzz/README.md): every run-time Params struct
// filled from fuzz bytes around its defaults; validate() must name a field or pass, and whatever it
// passes the dependent design or constructor must take: a design either reports a status or
// returns finite gains, a block built from accepted parameters ticks without a sanitizer finding
// and inside its promised range. Invariants: see tests/fuzz/README.md.
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>

#include <ehvalve/baseline/tustin_pidd2.hpp>
#include <ehvalve/control/supervisor.hpp>
#include <ehvalve/design/gain_design.hpp>
#include <ehvalve/design/predictor_design.hpp>

#include "fuzz_support.hpp"

namespace {
using namespace ehvalve;
using fuzz::around;
using fuzz::check;
using fuzz::finite;

constexpr int ticks = 64;  // per accepted block: enough to reach every branch of a tick, still µs

template <class S>
ValveParams<S> valve_params(FuzzedDataProvider& in) {
  ValveParams<S> p;
  if (!in.ConsumeBool()) return p;
  p.tick_s = around(in, p.tick_s);
  p.substeps = in.ConsumeIntegralInRange<unsigned>(0, 1001);
  p.current.delay_s = around(in, p.current.delay_s);
  p.current.jitter_a = around(in, p.current.jitter_a);
  p.current.max_current_a = around(in, p.current.max_current_a);
  p.current.slew_rate_a_per_s = around(in, S(800));
  p.hysteresis.dead_band_width_a = around(in, p.hysteresis.dead_band_width_a);
  p.hysteresis.lag_time_constant_s = around(in, p.hysteresis.lag_time_constant_s);
  p.spool.mass_kg = around(in, p.spool.mass_kg);
  p.spool.natural_frequency_hz = around(in, p.spool.natural_frequency_hz);
  p.spool.force_per_current_n_per_a = around(in, p.spool.force_per_current_n_per_a);
  p.spool.bias_current_a = around(in, p.spool.bias_current_a);
  p.spool.min_position_m = around(in, p.spool.min_position_m);
  p.spool.max_position_m = around(in, p.spool.max_position_m);
  p.friction.coulomb_n = around(in, p.friction.coulomb_n);
  p.friction.stiction_n = around(in, p.friction.stiction_n);
  p.friction.viscous_n_s_per_m = around(in, p.friction.viscous_n_s_per_m);
  p.flow.pressure_drop_pa = around(in, p.flow.pressure_drop_pa);
  p.flow.area_gradient_m = around(in, p.flow.area_gradient_m);
  p.flow.lap_m = around(in, p.flow.lap_m);
  p.flow.damping_length_m = around(in, p.flow.damping_length_m);
  p.flow.discharge_coefficient = around(in, p.flow.discharge_coefficient);
  p.flow.oil_density_kg_per_m3 = around(in, p.flow.oil_density_kg_per_m3);
  p.sensor.gain_v_per_m = around(in, p.sensor.gain_v_per_m);
  p.sensor.gain_error = around(in, p.sensor.gain_error);
  p.sensor.bias_v = around(in, p.sensor.bias_v);
  p.sensor.bandwidth_hz = around(in, p.sensor.bandwidth_hz);
  p.sensor.saturation_v = around(in, p.sensor.saturation_v);
  return p;
}

template <class S>
DigitalGainTarget<S> gain_target(FuzzedDataProvider& in) {
  DigitalGainTarget<S> t;
  if (!in.ConsumeBool()) return t;
  t.natural_frequency_hz = around(in, t.natural_frequency_hz);
  t.damping_ratio = around(in, t.damping_ratio);
  t.real_pole_ratio = around(in, t.real_pole_ratio);
  t.integral_pole_ratio = around(in, t.integral_pole_ratio);
  t.fold_delays = in.ConsumeBool();
  t.feedforward =
      in.ConsumeBool() ? ReferenceFeedforward::integral_zero : ReferenceFeedforward::model_inverse;
  return t;
}

template <class S>
bool gains_finite(const DigitalGains<S>& g) {
  for (S v : {g.length_to_current_a_per_m, g.feedforward, g.reference_rate,
              g.reference_acceleration, g.reference_jerk, g.error_delay_s, g.proportional_slope,
              g.integral, g.rate, g.acceleration})
    if (!finite(v)) return false;
  return true;
}

// A controller the parameters accept runs: I_ref in [0, I_max] on in-stroke and arbitrary inputs.
template <class S>
void run_controller(FuzzedDataProvider& in, const DigitalControllerParams<S>& p) {
  DigitalController<S> c(p);
  for (int k = 0; k < ticks && in.remaining_bytes() > 0; ++k) {
    const bool wild = in.ConsumeBool();
    const S r = wild ? fuzz::any_bits<S>(in) : fuzz::in_range(in, S(-2.5e-3), S(1.25e-3));
    const S v = wild ? fuzz::any_bits<S>(in) : fuzz::in_range(in, S(-10), S(10));
    const S out = c.step(r, v);
    check(finite(out) && out >= S(0) && out <= p.law.max_current_a);
  }
}

// A valve and a target: validate both; an accepted pair designs to finite gains or a status, and
// the controller built from them, if it validates, runs.
template <class S>
void fuzz_valve_design(FuzzedDataProvider& in) {
  const auto valve = valve_params<S>(in);
  const Validation verdict = valve.validate();
  fuzz::check_verdict(verdict);
  if (!verdict) return;
  // The exact sampled valve of any accepted valve: a verdict, or finite matrices.
  const auto sampled = sample(linearise(valve, FlowRegion::inside_lap));
  fuzz::check_verdict(sampled.status);
  if (sampled.status)
    check(sampled.A.allFinite() && sampled.B.allFinite() && sampled.C.allFinite());
  const auto target = gain_target<S>(in);
  fuzz::check_verdict(target.validate());
  const auto inside = linearise(valve, FlowRegion::inside_lap);
  const auto g = design_digital_gains(inside, target);
  fuzz::check_verdict(g.validation);
  check(!g.validation.ok() || gains_finite(g));  // no silent NaN or infinite gain
  if (!g.validation) return;
  const auto p = digital_controller_params(valve, g);  // DigitalController<S>'s composition
  const Validation controller = p.validate();
  fuzz::check_verdict(controller);
  if (!controller) return;
  run_controller<S>(in, p);
  // The closed sampled loop (what check_digital_loop() calls stable): its eigenvalues or a
  // verdict, never a NaN radius (about 1 ms). The margins' 4000-point sweep (100 ms under the
  // sanitizers) only when a byte asks for it, so that libFuzzer keeps its rate.
  for (const auto region : {FlowRegion::inside_lap, FlowRegion::beyond_lap}) {
    const auto v = linearise(valve, region);
    const auto poles = eigenvalues(closed_loop_matrix(v, p));
    fuzz::check_verdict(poles.validation);
    if (poles.validation)
      for (const auto& z : poles.values) check(finite(z.real()) && finite(z.imag()));
    if (in.ConsumeIntegral<std::uint8_t>() == 0xA5) {
      const auto c = check_digital_loop(v, p);
      check(!std::isnan(c.spectral_radius) && !std::isnan(c.gain_margin_db) &&
            !std::isnan(c.phase_margin_deg));
    }
  }
}

// design_predictor from complementary eigenvalues and free gains around the paper's: a design it
// accepts has finite gains, and a predictor built from gains that validate stays finite.
template <class S, std::size_t Order>
void fuzz_predictor(FuzzedDataProvider& in) {
  std::array<S, Order> gamma{};
  for (std::size_t k = 0; k < Order; ++k) gamma[k] = around(in, k < 2 ? S(0.4) : S(0.04));
  std::array<S, Order - 3> free{};
  for (auto& l : free) l = in.ConsumeBool() ? S(0) : around(in, S(1e-3));
  const auto d = design_predictor(gamma, free);
  fuzz::check_verdict(d.validation);
  if (!d.ok()) return;
  const auto& g = d.gains;
  check(finite(g.beta) && finite(g.l_a) && finite(g.m_a));
  for (std::size_t k = 0; k < Order - 3; ++k) check(finite(g.l_d[k]) && finite(g.m_d[k]));
  fuzz::check_verdict(g.validate());
  if (!g.validate()) return;
  EmcPredictor<S, Order> predictor(g);
  for (int k = 0; k < ticks && in.remaining_bytes() > 0; ++k) {
    const auto e = predictor.update(fuzz::in_range(in, S(-1), S(1)));
    check(finite(e.position_m) && finite(e.rate_m_per_tick) && finite(e.acceleration_m_per_tick2));
  }
}

// The whole controller parameter set around the default design: validate(), then it runs.
template <class S>
void fuzz_controller_params(FuzzedDataProvider& in) {
  static const auto nominal = make_digital_controller_params(ValveParams<S>{});
  auto p = nominal;
  p.input.sensor_gain_v_per_m = around(in, p.input.sensor_gain_v_per_m);
  p.input.sensor_bias_v = around(in, p.input.sensor_bias_v);
  p.predictor.beta = around(in, p.predictor.beta);
  p.predictor.l_a = around(in, p.predictor.l_a);
  p.predictor.m_a = around(in, p.predictor.m_a);
  p.predictor.l_d[0] = around(in, p.predictor.l_d[0]);
  p.predictor.m_d[0] = around(in, p.predictor.m_d[0]);
  p.reference.natural_frequency_hz = around(in, p.reference.natural_frequency_hz);
  p.reference.damping_ratio = around(in, p.reference.damping_ratio);
  p.reference.max_rate_m_per_s = around(in, p.reference.max_rate_m_per_s);
  // T is read where the filter's copy was; the slots of the law's copies of T and K_s (gone now
  // that the controller holds each once) are read and dropped, so the bytes of a kept input still
  // reach the fields they reached when it was found.
  if (in.ConsumeBool()) p.tick_s = around(in, p.tick_s);
  auto& law = p.law;
  if (in.ConsumeBool()) (void)around(in, p.tick_s);
  law.bias_current_a = around(in, law.bias_current_a);
  law.max_current_a = around(in, law.max_current_a);
  law.length_to_current_a_per_m = around(in, law.length_to_current_a_per_m);
  (void)around(in, p.input.sensor_gain_v_per_m);
  law.feedforward = around(in, law.feedforward);
  law.reference_rate = around(in, law.reference_rate);
  law.reference_acceleration = around(in, law.reference_acceleration);
  law.reference_jerk = around(in, law.reference_jerk);
  law.error_delay_s = around(in, law.error_delay_s);
  law.integral = around(in, law.integral);
  law.rate = around(in, law.rate);
  law.acceleration = around(in, law.acceleration);
  law.proportional.inner_slope = around(in, law.proportional.inner_slope);
  law.proportional.outer_slope = around(in, law.proportional.outer_slope);
  law.proportional.knee_v = around(in, law.proportional.knee_v);
  law.dead_band.dead_band_width_a = around(in, law.dead_band.dead_band_width_a);
  law.dead_band.dither.amplitude_a = around(in, law.dead_band.dither.amplitude_a);
  law.friction.current_a = around(in, law.friction.current_a);
  law.friction.velocity_scale_m_per_s = around(in, law.friction.velocity_scale_m_per_s);
  law.friction.lead_s = around(in, law.friction.lead_s);
  law.flow_force.current_per_position_a_per_m =
      around(in, law.flow_force.current_per_position_a_per_m);
  law.flow_force.lap_m = around(in, law.flow_force.lap_m);
  law.flow_force.max_opening_m = around(in, law.flow_force.max_opening_m);
  const Validation verdict = p.validate();
  fuzz::check_verdict(verdict);
  if (verdict) run_controller<S>(in, p);
}

// The monitors' and the supervisor's parameters: validate(), then the blocks they configure run.
template <class S>
void fuzz_monitor_params(FuzzedDataProvider& in) {
  MeasurementMonitorParams<S> m;
  m.min_voltage_v = around(in, m.min_voltage_v);
  m.max_voltage_v = around(in, m.max_voltage_v);
  m.rail_voltage_v = around(in, m.rail_voltage_v);
  m.stuck_band_v = around(in, m.stuck_band_v);
  m.stuck_ticks = in.ConsumeIntegral<unsigned>();
  m.stuck_current_a = around(in, m.stuck_current_a);
  const S tick_s = around(in, S(100e-6));  // the supervised controller's T
  DeviationMonitorParams<S> d;
  d.window_m = around(in, d.window_m);
  d.trip_delay_s = around(in, d.trip_delay_s);
  d.reference_delay_s = around(in, d.reference_delay_s);
  d.settle_s = around(in, d.settle_s);
  fuzz::check_verdict(m.validate());
  fuzz::check_verdict(d.validate(tick_s));
  const Validation deviation = DeviationMonitor<S>::validate(d, tick_s);
  fuzz::check_verdict(deviation);
  if (m.validate()) {
    MeasurementMonitor<S> monitor(m);
    for (int k = 0; k < ticks && in.remaining_bytes() > 0; ++k) {
      const auto s = monitor.update(fuzz::any_bits<S>(in), fuzz::any_bits<S>(in));
      check(static_cast<unsigned>(s) <= static_cast<unsigned>(MeasurementStatus::stuck));
    }
  }
  if (deviation) {
    DeviationMonitor<S> monitor(d, tick_s);
    monitor.reset(fuzz::any_bits<S>(in));
    for (int k = 0; k < ticks && in.remaining_bytes() > 0; ++k)
      (void)monitor.update(fuzz::any_bits<S>(in), fuzz::any_bits<S>(in));
  }
}

// The analogue controller's parameters and its Tustin discretisation: validate(), then it runs.
template <class S>
void fuzz_tustin_params(FuzzedDataProvider& in) {
  TustinPidd2Params<S> p;
  auto& a = p.analog;
  a.feedforward_gain = around(in, a.feedforward_gain);
  a.proportional.inner_slope = around(in, a.proportional.inner_slope);
  a.proportional.outer_slope = around(in, a.proportional.outer_slope);
  a.proportional.knee_v = around(in, a.proportional.knee_v);
  a.integral_gain = around(in, a.integral_gain);
  a.derivative_gain = around(in, a.derivative_gain);
  a.resistance_ohm = around(in, a.resistance_ohm);
  a.output_limit_v = around(in, a.output_limit_v);
  a.integral_time_s = around(in, a.integral_time_s);
  a.derivative_lag_s = around(in, a.derivative_lag_s);
  a.derivative_lag1_s = around(in, a.derivative_lag1_s);
  a.derivative_lag2_s = around(in, a.derivative_lag2_s);
  a.derivative_lead1_s = around(in, a.derivative_lead1_s);
  a.derivative_lead2_s = around(in, a.derivative_lead2_s);
  a.measurement_lag_s = around(in, a.measurement_lag_s);
  a.bias_current_a = around(in, a.bias_current_a);
  a.max_current_a = around(in, a.max_current_a);
  p.tick_s = around(in, p.tick_s);
  p.prewarp_hz = around(in, p.prewarp_hz);
  const Validation verdict = p.validate();
  fuzz::check_verdict(verdict);
  if (!verdict) return;
  TustinPidd2<S> c(p);
  for (int k = 0; k < ticks && in.remaining_bytes() > 0; ++k) {
    const S out =
        c.step(fuzz::in_range(in, S(-2.5e-3), S(1.25e-3)), fuzz::in_range(in, S(-10), S(10)));
    check(finite(out) && out >= S(0) && out <= a.max_current_a);
  }
}

template <class S>
void fuzz_one(FuzzedDataProvider& in) {
  switch (in.ConsumeIntegralInRange<int>(0, 6)) {
    case 0:
      fuzz_valve_design<S>(in);
      break;
    case 1:
      fuzz_predictor<S, 3>(in);
      break;
    case 2:
      fuzz_predictor<S, 4>(in);
      break;
    case 3:
      fuzz_predictor<S, 8>(in);
      break;
    case 4:
      fuzz_controller_params<S>(in);
      break;
    case 5:
      fuzz_monitor_params<S>(in);
      break;
    default:
      fuzz_tustin_params<S>(in);
      break;
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  FuzzedDataProvider in(data, size);
  if (in.ConsumeBool())
    fuzz_one<float>(in);
  else
    fuzz_one<double>(in);
  return 0;
}
