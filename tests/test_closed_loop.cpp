// The multi-rate loop's timing (SPEC.md §1), checked against a first-order-lag plant whose tick
// responses have a closed form, and, with the valve plant, the plant-step halving of SPEC §2.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstddef>
#include <vector>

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
  [[nodiscard]] S equilibrium_current_a() const { return p.spool.bias_current_a + x / gain_m_per_a; }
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
  const S mean_factor = (S(1) + a) * (S(1) - std::pow(a, static_cast<S>(n))) / (S(2) * (S(1) - a) * static_cast<S>(n));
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
    CHECK(near(trace.y_m[k], (expected_v - plant.p.sensor.bias_v) / plant.p.sensor.gain_v_per_m, S(3e-3)));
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
      CHECK(near(trace.peak_speed_m_per_s[k + 1], std::abs(target - trace.x_m[k]) * a / plant.tau_s, S(1)));
    }
  }
}

TEMPLATE_TEST_CASE("a bumpless controller is reset once with r(0), V(0) and the equilibrium current",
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

TEMPLATE_TEST_CASE("a run continued equals one run; recording into a reserved trace allocates nothing",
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
