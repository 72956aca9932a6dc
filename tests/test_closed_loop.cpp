// The multi-rate loop's timing (docs/MODEL.md §1), checked against a first-order-lag plant whose
// tick responses have a closed form, and, with the valve plant, the plant-step halving of
// docs/MODEL.md §2.
#include <cmath>
#include <cstddef>
#include <utility>
#include <vector>

#include <catch2/catch.hpp>

#include <ehvalve/plant/valve_params.hpp>
#include <ehvalve/sim/closed_loop.hpp>
#include <ehvalve/sim/reference.hpp>

#include "support/allocation_counter.hpp"
#include "support/tolerance.hpp"

namespace {

using ehvalve::TickSample;
using ehvalve::Trace;
using ehvalve::ValveParams;

// x' = (g (I - I_0) - x)/tau, integrated exactly per step; ideal current (I = I_ref, no delay);
// a linear sensor V = K_s (1 + dK_s) x + b_0 with the valve's sensor gain error and bias.
template <class S>
struct LagPlant {
  ValveParams<S> p{};
  S gain_m_per_a = S(1e-3);
  S tau_s = S(1e-3);
  S x = S(0);
  S current = p.spool.bias_current_a;

  [[nodiscard]] S target(S i) const { return gain_m_per_a * (i - p.spool.bias_current_a); }
  [[nodiscard]] S decay() const { return std::exp(-p.step_s() / tau_s); }
  [[nodiscard]] S voltage(S xm) const {
    return p.sensor.gain_v_per_m * (S(1) + p.sensor.gain_error) * xm + p.sensor.bias_v;
  }

  S substep(S i_ref) {
    current = i_ref;
    x = target(i_ref) + (x - target(i_ref)) * decay();
    return voltage(x);
  }
  [[nodiscard]] S position_m() const { return x; }
  [[nodiscard]] S velocity_m_per_s() const { return (target(current) - x) / tau_s; }
  [[nodiscard]] S coil_current_a() const { return current; }
  [[nodiscard]] S sensor_voltage_v() const { return voltage(x); }
  [[nodiscard]] S equilibrium_current_a() const {
    return p.spool.bias_current_a + x / gain_m_per_a;
  }
  [[nodiscard]] const ValveParams<S>& params() const { return p; }
};

// Returns a scripted current each tick and remembers what it was given.
template <class S>
struct ScriptedTick {
  std::vector<S> currents;
  std::vector<S> references, measurements;
  std::vector<S> bumpless;  // r, V, I of each reset_bumpless call
  S step(S r, S y) {
    references.push_back(r);
    measurements.push_back(y);
    return currents[(measurements.size() - 1) % currents.size()];
  }
  void reset_bumpless(S r, S v, S i) { bumpless.insert(bumpless.end(), {r, v, i}); }
};

template <class S>
struct ScriptedSubstep {
  std::vector<S> references, voltages;
  S substep(S r, S v) {
    references.push_back(r);
    voltages.push_back(v);
    return S(1.5) + S(0.01) * static_cast<S>(voltages.size() % 7);
  }
};

template <class S>
struct Proportional {
  S bias_a, gain_a_per_v;
  S step(S r, S y) { return bias_a + gain_a_per_v * (S(3300) * r - y); }
};

template <class S>
bool near(S a, S b, S scale) {
  return std::abs(a - b) <= S(10) * ehvalve::test::relative_tolerance<S>() * scale;
}

}  // namespace

static_assert(ehvalve::Plant<LagPlant<double>, double>);
static_assert(ehvalve::TickController<ScriptedTick<float>, float>);
static_assert(ehvalve::BumplessController<ScriptedTick<float>, float>);
static_assert(ehvalve::SubstepController<ScriptedSubstep<double>, double>);
static_assert(!ehvalve::TickController<ScriptedSubstep<double>, double>);
static_assert(!ehvalve::BumplessController<Proportional<double>, double>);
static_assert(!ehvalve::Plant<Proportional<double>, double>);
static_assert(ehvalve::ReferenceSignal<ehvalve::Reference<float>, float>);

TEMPLATE_TEST_CASE("measurement is the tick mean; the current is held from the next tick",
                   "[closed_loop]", float, double) {
  using S = TestType;
  LagPlant<S> plant;
  plant.x = S(0.3e-3);
  ScriptedTick<S> ctrl{{S(1.2), S(1.9), S(1.5), S(2.4), S(0.7)}, {}, {}, {}};
  const ehvalve::Reference<S> ref{ehvalve::Waveform::sine, S(1e-3), S(50), S(0)};
  const std::size_t ticks = 40;
  const Trace<S> trace = ehvalve::simulate<S>(plant, ctrl, ref, ticks);
  REQUIRE(trace.size() == ticks);
  REQUIRE(ctrl.measurements.size() == ticks);

  const unsigned n = plant.p.substeps;
  const S a = plant.decay();
  // the trapezoidal tick mean of d a^j over the plant steps j = 1..N, relative to d
  const S mean_factor = (S(1) + a) * (S(1) - std::pow(a, static_cast<S>(n))) /
                        (S(2) * (S(1) - a) * static_cast<S>(n));
  S x = S(0.3e-3);
  S expected_v = plant.voltage(x);  // k = 0: the present sensor voltage
  S expected_i = plant.p.spool.bias_current_a;
  for (std::size_t k = 0; k < ticks; ++k) {
    const S t = static_cast<S>(k) * plant.p.tick_s;
    CHECK(near(trace.t_s[k], t, S(1e-2)));
    CHECK(near(trace.r_m[k], ref(t), S(1e-3)));
    CHECK(near(ctrl.references[k], ref(t), S(1e-3)));
    CHECK(near(ctrl.measurements[k], expected_v, S(10)));
    // nominal K_s and b_0: the sensor's +0.5 % gain error shows in y_m
    CHECK(near(trace.y_m[k], (expected_v - plant.p.sensor.bias_v) / plant.p.sensor.gain_v_per_m,
               S(3e-3)));
    CHECK(near(trace.x_m[k], x, S(1e-3)));
    CHECK(near(trace.i_a[k], expected_i, S(3)));  // the current of the previous tick
    const S i_ref = ctrl.currents[k % ctrl.currents.size()];
    CHECK(near(trace.i_ref_a[k], i_ref, S(3)));
    // Over [t_k, t_{k+1}) the plant relaxes towards the target of I_ref(k), in closed form.
    CHECK(near(trace.v_m_per_s[k], (plant.target(expected_i) - x) / plant.tau_s, S(1)));
    const S target = plant.target(i_ref);
    expected_v = plant.voltage(target + (x - target) * mean_factor);
    x = target + (x - target) * std::pow(a, static_cast<S>(n));
    expected_i = i_ref;
    if (k + 1 < ticks) {
      // the fastest plant step of the tick is its first: |x(t_k + h) - target|/tau
      CHECK(near(trace.peak_speed_m_per_s[k + 1], std::abs(target - trace.x_m[k]) * a / plant.tau_s,
                 S(1)));
    }
  }
}

TEMPLATE_TEST_CASE("the drive reads the tick mean rounded to its ADC step", "[closed_loop]", float,
                   double) {
  using S = TestType;
  // The scripted currents ignore the readings: both runs move the plant alike.
  const auto readings = [](S resolution_v) {
    LagPlant<S> plant;
    plant.x = S(0.3e-3);
    plant.p.sensor.resolution_v = resolution_v;
    ScriptedTick<S> ctrl{{S(1.2), S(1.9), S(1.5), S(2.4), S(0.7)}, {}, {}, {}};
    const ehvalve::Reference<S> ref{ehvalve::Waveform::sine, S(1e-3), S(50), S(0)};
    (void)ehvalve::simulate<S>(plant, ctrl, ref, 40);
    return ctrl.measurements;
  };
  const S q = S(20) / S(4096);  // 12 bits over +-10 V
  const std::vector<S> exact = readings(S(0)), rounded = readings(q);
  REQUIRE(rounded.size() == exact.size());
  S largest = S(0);
  for (std::size_t k = 0; k < exact.size(); ++k) {
    const S steps = rounded[k] / q;
    CHECK(std::abs(steps - std::round(steps)) <= S(1e-4));    // a whole number of steps
    CHECK(std::abs(rounded[k] - exact[k]) <= S(0.5001) * q);  // the nearest
    largest = std::max(largest, std::abs(rounded[k] - exact[k]));
  }
  CHECK(largest > S(0.1) * q);         // it rounded
  CHECK(readings(S(1e-12)) == exact);  // below a nanovolt: no ADC (a spread from 0 may sample it)
  // An analogue controller has no ADC: it and the trace see the voltages themselves.
  const auto analogue = [](S resolution_v) {
    LagPlant<S> plant;
    plant.x = S(0.3e-3);
    plant.p.sensor.resolution_v = resolution_v;
    ScriptedSubstep<S> ctrl;
    const ehvalve::Reference<S> ref{ehvalve::Waveform::sine, S(1e-3), S(50), S(0)};
    const Trace<S> t = ehvalve::simulate<S>(plant, ctrl, ref, 40);
    return std::pair{ctrl.voltages, t.y_m};
  };
  CHECK(analogue(q) == analogue(S(0)));
}

TEMPLATE_TEST_CASE(
    "a bumpless controller is reset once with r(0), V(0) and the equilibrium current",
    "[closed_loop]", float, double) {
  using S = TestType;
  LagPlant<S> plant;
  plant.x = S(-0.2e-3);
  ScriptedTick<S> ctrl{{S(1.4)}, {}, {}, {}};
  const ehvalve::Reference<S> ref{ehvalve::Waveform::step, S(0.5e-3), S(0), S(0)};
  ehvalve::ClosedLoop<S, LagPlant<S>, ScriptedTick<S>> loop(plant, ctrl, ref);
  REQUIRE(ctrl.bumpless.size() == 3);
  CHECK(near(ctrl.bumpless[0], ref(S(0)), S(1e-3)));
  CHECK(near(ctrl.bumpless[1], plant.sensor_voltage_v(), S(1)));
  CHECK(near(ctrl.bumpless[2], plant.equilibrium_current_a(), S(1)));
  Trace<S> trace;
  loop.run(ref, 5, trace);
  CHECK(ctrl.bumpless.size() == 3);
}

TEMPLATE_TEST_CASE("a substep controller sees r(t) and the latest voltage at every plant step",
                   "[closed_loop]", float, double) {
  using S = TestType;
  LagPlant<S> plant;
  ScriptedSubstep<S> ctrl;
  const ehvalve::Reference<S> ref{ehvalve::Waveform::triangle, S(1e-3), S(100), S(0)};
  const std::size_t ticks = 6;
  const unsigned n = plant.p.substeps;
  const Trace<S> trace = ehvalve::simulate<S>(plant, ctrl, ref, ticks);
  REQUIRE(ctrl.voltages.size() == ticks * n);

  LagPlant<S> replay;  // the same plant driven by the same currents
  S v = replay.sensor_voltage_v();
  for (std::size_t c = 0; c < ctrl.voltages.size(); ++c) {
    const S t = static_cast<S>(c / n) * plant.p.tick_s + static_cast<S>(c % n) * plant.p.step_s();
    CHECK(near(ctrl.references[c], ref(t), S(1e-3)));
    CHECK(near(ctrl.voltages[c], v, S(10)));
    const S i_ref = S(1.5) + S(0.01) * static_cast<S>((c + 1) % 7);
    if (c % n == 0) CHECK(near(trace.i_ref_a[c / n], i_ref, S(3)));
    v = replay.substep(i_ref);
  }
}

TEMPLATE_TEST_CASE(
    "a run continued equals one run; recording into a reserved trace allocates nothing",
    "[closed_loop]", float, double) {
  using S = TestType;
  const ehvalve::Reference<S> ref{ehvalve::Waveform::square, S(0.5e-3), S(100), S(0)};
  LagPlant<S> plant_a, plant_b;
  Proportional<S> ctrl_a{S(1.5), S(0.2)}, ctrl_b{S(1.5), S(0.2)};
  const Trace<S> whole = ehvalve::simulate<S>(plant_a, ctrl_a, ref, 200);

  ehvalve::ClosedLoop<S, LagPlant<S>, Proportional<S>> loop(plant_b, ctrl_b, ref);
  Trace<S> parts;
  parts.reserve(200);
  std::size_t allocations = 0;
  allocations += ehvalve::test::allocations_during([&] { loop.run(ref, 120, parts); });
  allocations += ehvalve::test::allocations_during([&] { loop.run(ref, 80, parts); });
  CHECK(allocations == 0);
  REQUIRE(parts.size() == 200);
  CHECK(loop.time_s() == Approx(200 * plant_b.p.tick_s));
  CHECK(parts.x_m == whole.x_m);
  CHECK(parts.y_m == whole.y_m);
  CHECK(parts.i_ref_a == whole.i_ref_a);
  CHECK(parts.peak_speed_m_per_s == whole.peak_speed_m_per_s);
}

#include <algorithm>

#include <ehvalve/design/gain_design.hpp>
#include <ehvalve/plant/valve.hpp>
#include <ehvalve/sim/metrics.hpp>

namespace {

// A stable tick controller for the valve, only good enough to settle a square wave: feedforward
// b*r from the equilibrium, PID on the measured position (derivative on the measurement, for the
// 50 Hz spring), and the play inverse of docs/MODEL.md §4.3 driven by the direction of the control
// current (a narrow play of eps_a sets the direction), so that the 0.3 A dead band does not stall
// it.
template <class S>
struct SettlingPid {
  S b_a_per_m, gain_v_per_m, bias_v, tick_s, dead_band_a;
  S kp = S(0.5), ki_per_tick = S(0.002), kd_s = S(4e-3), eps_a = S(0.02);
  S lagged_a = S(0), integral_a = S(0), u_prev_a = S(0), direction = S(1), y_prev_m = S(0);

  void reset_bumpless(S, S v, S current_a) {  // at rest on the rising edge: c = I - w/2
    lagged_a = current_a - S(0.5) * dead_band_a;
    u_prev_a = lagged_a;
    direction = S(1);
    integral_a = S(0);
    y_prev_m = (v - bias_v) / gain_v_per_m;
  }
  S step(S r, S v) {
    const S y = (v - bias_v) / gain_v_per_m, e = r - y;
    integral_a += ki_per_tick * b_a_per_m * e;
    const S u = lagged_a + b_a_per_m * (r + kp * e - kd_s * (y - y_prev_m) / tick_s) + integral_a;
    y_prev_m = y;
    direction = std::clamp(direction + (u - u_prev_a) / eps_a, S(-1), S(1));
    u_prev_a = u;
    return std::clamp(u + S(0.5) * dead_band_a * direction, S(0), S(3));
  }
};

// docs/MODEL.md §5's metrics of a 0.5 s, 50 % stroke, 10 Hz square-wave run of the noiseless valve
// (the default inner loop, the regulated coil) under the library's default digital controller.
template <class S>
std::vector<double> square_wave_metrics(unsigned substeps) {
  ValveParams<S> p{};
  p.substeps = substeps;
  ehvalve::ValvePlant<S> plant(p, ehvalve::PlantOptions::noiseless());
  plant.reset_at(S(0));
  auto controller = ehvalve::make_digital_controller(ValveParams<S>{});
  const auto ref = ehvalve::Reference<S>::from_stroke(ehvalve::Waveform::square, S(0.5), S(10),
                                                      p.spool.max_position_m);
  const Trace<S> tr = ehvalve::simulate<S>(plant, controller, ref, 5000);
  const auto x = ehvalve::tracking<S>(tr.r_m, tr.x_m, p.tick_s, ref.period_s());
  const auto y = ehvalve::tracking<S>(tr.r_m, tr.y_m, p.tick_s, ref.period_s());
  const auto s = ehvalve::slew_rate<S>(tr.r_m, tr.x_m, tr.peak_speed_m_per_s, p.tick_s);
  REQUIRE(x.delay.status == ehvalve::Status::ok);
  REQUIRE(s.status == ehvalve::Status::ok);
  CHECK(s.transitions == 9);
  // settled: the last 10 ms of a half period within 8 % of the stroke amplitude (41 µm remain in
  // double, 47 µm in float: friction after the step, which the integral works off slowly; 30 µm
  // before the coil-shaped reference of docs/MODEL.md §4.3, whose slower step leaves the spool
  // less push)
  S worst = S(0);
  for (std::size_t k = 4400; k < 4500; ++k)
    worst = std::max(worst, std::abs(tr.x_m[k] - tr.r_m[k]));
  CAPTURE(static_cast<double>(worst) * 1e6);  // µm
  CHECK(worst < S(0.08) * ref.amplitude_m);
  return {
      x.delay.delay_s, x.residual.rms,      x.residual.max_abs,  x.eq9.max_abs,     y.delay.delay_s,
      y.residual.rms,  y.residual.max_abs,  s.slew_rate_m_per_s, s.transit_10_90_s, s.t10_s,
      s.t90_s,         s.peak_speed_m_per_s};
}

}  // namespace

static_assert(ehvalve::Plant<ehvalve::ValvePlant<float>, float>);

TEMPLATE_TEST_CASE("halving the plant step changes the square-wave metrics by less than 1 %",
                   "[closed_loop][valve]", float, double) {
  const std::vector<double> n20 = square_wave_metrics<TestType>(20);
  const std::vector<double> n40 = square_wave_metrics<TestType>(40);
  for (std::size_t i = 0; i < n20.size(); ++i) {
    INFO("metric " << i << ": " << n20[i] << " at N = 20, " << n40[i] << " at N = 40");
    CHECK(std::abs(n40[i] - n20[i]) < 0.01 * std::abs(n40[i]));
  }
}

TEMPLATE_TEST_CASE("the closed loop with the valve allocates nothing per tick",
                   "[closed_loop][valve]", float, double) {
  using S = TestType;
  const ValveParams<S> p{};
  ehvalve::ValvePlant<S> plant(p);
  plant.reset_at(S(0));
  SettlingPid<S> pid{p.spool.current_per_position_a_per_m(), p.sensor.gain_v_per_m, p.sensor.bias_v,
                     p.tick_s, p.hysteresis.dead_band_width_a};
  const auto ref = ehvalve::Reference<S>::from_stroke(ehvalve::Waveform::sine, S(0.05), S(20),
                                                      p.spool.max_position_m);
  ehvalve::ClosedLoop<S, ehvalve::ValvePlant<S>, SettlingPid<S>> loop(plant, pid, ref);
  Trace<S> trace;
  trace.reserve(1000);
  CHECK(ehvalve::test::allocations_during([&] { loop.run(ref, 1000, trace); }) == 0);
  CHECK(trace.size() == 1000);
}
