// libFuzzer harness for the controller tick (tests/fuzz/README.md): a Supervisor (float or double,
// the default design, fuzzed supervisor parameters with its innovation monitor) driven by a
// fuzz-chosen sequence of ticks and commands, or a PositionController with fuzzed but validated
// parameters stepped or coasted on arbitrary inputs. Invariants: see tests/fuzz/README.md.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <optional>

#include <ehvalve/control/supervisor.hpp>
#include <ehvalve/design/gain_design.hpp>

#include "fuzz_support.hpp"

namespace {
using namespace ehvalve;
using fuzz::check;
using fuzz::finite;

constexpr int max_ticks = 4096;  // bounded work per input, whatever its length

// The default design, once per scalar type (pole placement is host maths, not per input).
template <class S>
const DigitalControllerParams<S>& nominal() {
  static const auto p = make_digital_controller_params(ValveParams<S>{});
  return p;
}

// A sensor voltage: any bits, a special value, the previous one (a stuck sensor), or a position
// inside or just outside the stroke as the nominal LVDT reports it (so the loop runs).
template <class S>
S measurement(FuzzedDataProvider& in, S previous) {
  const SpoolParams<S> spool;
  const auto& input = nominal<S>().input;
  switch (in.ConsumeIntegralInRange<int>(0, 7)) {
    case 0:
      return fuzz::any_bits<S>(in);
    case 1:
      return fuzz::special<S>(in);
    case 2:
      return previous;
    default: {
      const S margin = S(0.2) * (spool.max_position_m - spool.min_position_m);
      const S x = fuzz::in_range(in, spool.min_position_m - margin, spool.max_position_m + margin);
      return input.sensor_gain_v_per_m * x + input.sensor_bias_v;
    }
  }
}

template <class S>
S reference(FuzzedDataProvider& in) {
  const SpoolParams<S> spool;
  switch (in.ConsumeIntegralInRange<int>(0, 3)) {
    case 0:
      return fuzz::any_bits<S>(in);
    case 1:
      return fuzz::special<S>(in);
    default:
      return fuzz::in_range(in, S(2) * spool.min_position_m, S(2) * spool.max_position_m);
  }
}

// The supervisor's parameters, and in `tick_s` a fuzzed tick for the controller, read from the
// slot of the deviation monitor's own tick (gone now that the controller's is the only one): the
// other bytes of a kept input reach the fields they reached when it was found.
template <class S>
SupervisorParams<S> supervisor_params(FuzzedDataProvider& in, std::optional<S>& tick_s) {
  SupervisorParams<S> p;
  if (!in.ConsumeBool()) return p;
  auto& m = p.measurement;
  m.min_voltage_v = fuzz::around(in, m.min_voltage_v);
  m.max_voltage_v = fuzz::around(in, m.max_voltage_v);
  m.rail_voltage_v = fuzz::around(in, m.rail_voltage_v);
  m.stuck_band_v = fuzz::around(in, m.stuck_band_v);
  m.stuck_ticks = in.ConsumeIntegralInRange<unsigned>(0, 400);
  m.stuck_current_a = fuzz::around(in, m.stuck_current_a);
  auto& n = p.innovation;
  n.noise_m = fuzz::around(in, n.noise_m);
  n.noise_ticks = in.ConsumeIntegralInRange<unsigned>(0, 4096);
  n.freeze_ratio = fuzz::around(in, n.freeze_ratio);
  n.freeze_ticks = in.ConsumeIntegralInRange<unsigned>(0, 64);
  n.window_ticks = in.ConsumeIntegralInRange<unsigned>(0, 20);
  n.sigmas = fuzz::around(in, n.sigmas);
  n.model_change_m = fuzz::around(in, n.model_change_m);
  n.persist_ticks = in.ConsumeIntegralInRange<unsigned>(0, 64);
  auto& d = p.deviation;
  d.window_m = fuzz::around(in, d.window_m);
  d.trip_delay_s = fuzz::around(in, d.trip_delay_s);
  d.reference_delay_s = fuzz::around(in, d.reference_delay_s);
  d.settle_s = fuzz::around(in, d.settle_s);
  d.mean_square_s = fuzz::around(in, d.mean_square_s);
  d.following_window_m = fuzz::around(in, d.following_window_m);
  if (in.ConsumeBool()) tick_s = fuzz::around(in, S(100e-6));
  p.min_position_m = fuzz::around(in, p.min_position_m);
  p.max_position_m = fuzz::around(in, p.max_position_m);
  p.coast_ticks = in.ConsumeIntegralInRange<unsigned>(0, 200);
  p.distrust_ticks = in.ConsumeIntegralInRange<unsigned>(0, 400);
  p.resume_ticks = in.ConsumeIntegralInRange<unsigned>(0, 8);
  p.monitor_innovation = in.ConsumeBool();
  p.fail_safe_current_a = fuzz::around(in, S(0.5));
  p.monitor_deviation = in.ConsumeBool();
  return p;
}

// The parts of a controller design a user would retune (the rest is the design's).
template <class S>
DigitalControllerParams<S> controller_params(FuzzedDataProvider& in) {
  auto p = nominal<S>();
  if (!in.ConsumeBool()) return p;
  p.input.sensor_gain_v_per_m = fuzz::around(in, p.input.sensor_gain_v_per_m);
  p.input.sensor_bias_v = fuzz::around(in, p.input.sensor_bias_v);
  p.predictor.beta = fuzz::around(in, p.predictor.beta);
  p.predictor.l_a = fuzz::around(in, p.predictor.l_a);
  p.predictor.m_a = fuzz::around(in, p.predictor.m_a);
  p.predictor.l_d[0] = fuzz::around(in, p.predictor.l_d[0]);
  p.predictor.m_d[0] = fuzz::around(in, p.predictor.m_d[0]);
  p.reference.natural_frequency_hz = fuzz::around(in, p.reference.natural_frequency_hz);
  p.reference.damping_ratio = fuzz::around(in, p.reference.damping_ratio);
  p.reference.max_rate_m_per_s = fuzz::around(in, p.reference.max_rate_m_per_s);
  auto& law = p.law;
  law.max_current_a = fuzz::around(in, law.max_current_a);
  law.bias_current_a = fuzz::around(in, law.bias_current_a);
  law.length_to_current_a_per_m = fuzz::around(in, law.length_to_current_a_per_m);
  law.feedforward = fuzz::around(in, law.feedforward);
  law.reference_rate = fuzz::around(in, law.reference_rate);
  law.reference_acceleration = fuzz::around(in, law.reference_acceleration);
  law.reference_jerk = fuzz::around(in, law.reference_jerk);
  law.error_delay_s = fuzz::around(in, law.error_delay_s);
  law.integral = fuzz::around(in, law.integral);
  law.rate = fuzz::around(in, law.rate);
  law.acceleration = fuzz::around(in, law.acceleration);
  law.proportional.inner_slope = fuzz::around(in, law.proportional.inner_slope);
  law.proportional.knee_v = fuzz::around(in, law.proportional.knee_v);
  law.dead_band.dead_band_width_a = fuzz::around(in, law.dead_band.dead_band_width_a);
  law.dead_band.dither.amplitude_a = fuzz::around(in, law.dead_band.dither.amplitude_a);
  law.friction.current_a = fuzz::around(in, law.friction.current_a);
  law.friction.lead_s = fuzz::around(in, law.friction.lead_s);
  law.flow_force.current_per_position_a_per_m =
      fuzz::around(in, law.flow_force.current_per_position_a_per_m);
  law.flow_force.lap_m = fuzz::around(in, law.flow_force.lap_m);
  return p;
}

template <class S>
void check_supervisor(const Supervisor<S>& s, S out, S max_current_a, bool valid) {
  check(static_cast<unsigned>(s.state()) <= static_cast<unsigned>(DeviceState::fault));
  check(static_cast<unsigned>(s.fault()) <= static_cast<unsigned>(Fault::sensor_drift));
  check(static_cast<unsigned>(s.innovation_status()) <=
        static_cast<unsigned>(InnovationStatus::inconsistent));
  check(!s.distrusted() || s.state() == DeviceState::active || s.state() == DeviceState::hold);
  check(!(s.innovation().noise_variance_m2() < S(0)) &&
        !std::isnan(s.innovation().noise_variance_m2()));
  check(static_cast<unsigned>(s.measurement_status()) <=
        static_cast<unsigned>(MeasurementStatus::stuck));
  check(static_cast<unsigned>(s.reference_status()) <=
        static_cast<unsigned>(ReferenceStatus::not_finite));
  check((s.state() == DeviceState::fault) == (s.fault() != Fault::none));
  check(!(out < s.output_a() || out > s.output_a()));  // what step() returned is what it holds
  if (valid) {
    check(finite(out) && out >= S(0) && out <= max_current_a);
    // Measurements are range-checked and references clamped, so no state may leave the reals.
    check(finite(s.controller().law().integral_m()));
    check(finite(s.controller().predicted_position_m()));
  } else {
    check(s.state() == DeviceState::fault && s.fault() == Fault::invalid_parameters);
    check(!(out < S(0)) && !std::isnan(out));
  }
}

template <class S>
void fuzz_supervisor(FuzzedDataProvider& in) {
  std::optional<S> tick_s;
  const auto sp = supervisor_params<S>(in, tick_s);
  auto cp = controller_params<S>(in);
  if (tick_s) cp.tick_s = *tick_s;
  const Validation verdict = Supervisor<S>::validate(sp, cp);
  fuzz::check_verdict(verdict);
  const bool valid = verdict.ok();
  Supervisor<S> s(sp, cp);
  check(s.validation().ok() == valid);
  const S i_max = cp.law.max_current_a;
  S out = s.output_a();
  S r = S(0), v = S(0);
  check_supervisor(s, out, i_max, valid);
  for (int ticks = 0; ticks < max_ticks && in.remaining_bytes() > 0;) {
    switch (in.ConsumeIntegralInRange<int>(0, 9)) {
      case 0:
        if (s.enable()) check(s.state() == DeviceState::active);
        break;
      case 1:
        if (s.hold()) check(s.state() == DeviceState::hold);
        break;
      case 2:
        if (s.disable()) check(s.state() == DeviceState::disabled);
        break;
      case 3:
        if (s.clear_fault())
          check(valid && s.state() == DeviceState::init && s.fault() == Fault::none);
        break;
      case 4:
        r = reference<S>(in);
        v = measurement<S>(in, v);
        s.reset_bumpless(r, v, fuzz::around(in, S(1.5)));
        out = s.output_a();
        break;
      case 5: {  // the same inputs for a while: lets the monitors' timers run out
        const int n = in.ConsumeIntegralInRange<int>(1, 400);
        for (int k = 0; k < n && ticks < max_ticks; ++k, ++ticks) {
          out = s.step(r, v);
          check_supervisor(s, out, i_max, valid);
        }
        break;
      }
      default:
        r = reference<S>(in);
        v = measurement<S>(in, v);
        out = s.step(r, v);
        ++ticks;
    }
    check_supervisor(s, out, i_max, valid);
  }
}

// PositionController alone: any parameters it accepts, any inputs; I_ref in [0, I_max] and no
// NaN in its integral (the only state it exposes).
template <class S>
void fuzz_controller(FuzzedDataProvider& in) {
  const auto p = controller_params<S>(in);
  const Validation verdict = p.validate();
  fuzz::check_verdict(verdict);
  if (!verdict) return;
  DigitalController<S> c(p);
  if (in.ConsumeBool())
    c.reset_bumpless(reference<S>(in), measurement<S>(in, S(0)), fuzz::around(in, S(1.5)));
  S v = S(0);
  for (int ticks = 0; ticks < max_ticks && in.remaining_bytes() > 0; ++ticks) {
    v = measurement<S>(in, v);
    const S out = in.ConsumeIntegralInRange<int>(0, 7) == 0 ? c.coast(reference<S>(in))
                                                            : c.step(reference<S>(in), v);
    check(finite(out) && out >= S(0) && out <= p.law.max_current_a);
    check(!std::isnan(c.law().integral_m()));
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  FuzzedDataProvider in(data, size);
  switch (in.ConsumeIntegralInRange<int>(0, 3)) {
    case 0:
      fuzz_supervisor<float>(in);
      break;
    case 1:
      fuzz_supervisor<double>(in);
      break;
    case 2:
      fuzz_controller<float>(in);
      break;
    default:
      fuzz_controller<double>(in);
      break;
  }
  return 0;
}
