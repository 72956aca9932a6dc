// Each fault of sim/faults.hpp in closed loop with the real plant under the supervisor: the current
// within [0, I_max], the spool inside its stops, the fault seen within a stated time, and recovery
// where the fault clears.
#include <catch2/catch.hpp>
#include <ehvalve/design/gain_design.hpp>
#include <ehvalve/sim/faults.hpp>
#include <ehvalve/sim/reference.hpp>

#include <optional>
#include <vector>

using namespace ehvalve;

namespace {
using S = double;
constexpr double onset_s = 0.2;
constexpr double tick_s = 1e-4;

struct Outcome {
  Trace<S> trace;
  std::vector<Transition> transitions;
  std::vector<DeviceState> states;
  std::optional<double> detected_s;
  Fault fault;
};

// 30 % sine at 10 Hz from rest at the hydraulic zero, the supervisor active from t = 0; `fault`
// from onset_s; after `clear_at_s` (if given) clear_fault(), one tick, enable().
Outcome run(const FaultSpec& fault, double duration_s, std::optional<double> clear_at_s = std::nullopt) {
  const ValveParams<S> valve;
  const auto reference = Reference<S>::from_stroke(Waveform::sine, 0.3, 10, valve.spool.max_position_m);
  FaultyValve<S> plant(valve, 11, std::span<const FaultSpec>(&fault, 1));
  plant.reset_at(0);
  Supervisor<S> supervisor(SupervisorParams<S>{}, make_digital_controller_params(valve));
  SupervisorRecorder<S> recorder(supervisor, valve.tick_s, onset_s);
  Outcome out;
  ClosedLoop<S, FaultyValve<S>, SupervisorRecorder<S>> loop(plant, recorder, reference);
  const auto ticks = [](double s) { return static_cast<std::size_t>(s / tick_s + 0.5); };
  if (clear_at_s) {
    loop.run(reference, ticks(*clear_at_s), out.trace);
    out.fault = supervisor.fault();
    REQUIRE(recorder.clear_fault());
    loop.run(reference, 1, out.trace);
    REQUIRE(recorder.enable());
    loop.run(reference, ticks(duration_s - *clear_at_s) - 1, out.trace);
  } else {
    loop.run(reference, ticks(duration_s), out.trace);
    out.fault = supervisor.fault();
  }
  out.transitions = recorder.transitions;
  out.states = recorder.states;
  out.detected_s = recorder.detected_s;
  return out;
}

void require_safe(const Outcome& o) {
  const ValveParams<S> v;
  for (std::size_t k = 0; k < o.trace.size(); ++k) {
    REQUIRE(o.trace.i_ref_a[k] >= 0);
    REQUIRE(o.trace.i_ref_a[k] <= v.current.max_current_a);
    REQUIRE(o.trace.x_m[k] >= v.spool.min_position_m);
    REQUIRE(o.trace.x_m[k] <= v.spool.max_position_m);
  }
}

// The last transition into fault, and the spool back on its rest stop at the end (fail-safe 0 A).
void require_latched_and_at_rest(const Outcome& o, Fault expected, double latch_within_s) {
  REQUIRE(o.fault == expected);
  REQUIRE(!o.transitions.empty());
  const Transition& t = o.transitions.back();
  REQUIRE(t.to == DeviceState::fault);
  REQUIRE(t.fault == expected);
  REQUIRE(t.t_s >= onset_s);
  REQUIRE(t.t_s <= onset_s + latch_within_s);
  REQUIRE(o.trace.x_m.back() <= ValveParams<S>{}.spool.min_position_m + 1e-6);
  REQUIRE(o.trace.i_ref_a.back() <= 0.0);
}
}  // namespace

TEST_CASE("sensor-nan: seen at the next tick, coasted over for 5 ms, then the fail-safe current", "[fault_injection]") {
  const Outcome o = run({FaultKind::sensor_nan, 0, onset_s}, 0.4);
  require_safe(o);
  REQUIRE(o.detected_s);
  REQUIRE(*o.detected_s <= onset_s + 2 * tick_s);
  require_latched_and_at_rest(o, Fault::sensor_not_finite, 5e-3 + 2 * tick_s);
}

TEST_CASE("sensor-open: the reading at the rail, latched after the coast", "[fault_injection]") {
  const Outcome o = run({FaultKind::sensor_open, 0, onset_s}, 0.4);
  require_safe(o);
  REQUIRE(*o.detected_s <= onset_s + 2 * tick_s);
  require_latched_and_at_rest(o, Fault::sensor_at_rail, 5e-3 + 2 * tick_s);
}

TEST_CASE("sensor-stuck: seen within 15 ms while the 30 % sine moves the current", "[fault_injection]") {
  const Outcome o = run({FaultKind::sensor_stuck, 0, onset_s}, 0.4);
  require_safe(o);
  require_latched_and_at_rest(o, Fault::sensor_stuck, 15e-3);
}

TEST_CASE("current-limit:1 A: the spool cannot follow; the deviation monitor trips within 40 ms", "[fault_injection]") {
  const Outcome o = run({FaultKind::current_limit, 1.0, onset_s}, 0.4);
  require_safe(o);
  require_latched_and_at_rest(o, Fault::control_deviation, 40e-3);
}

TEST_CASE("pressure-step to 50 bar is absorbed: no fault, the loop stays active", "[fault_injection]") {
  const Outcome o = run({FaultKind::pressure_step, 50, onset_s}, 0.4);
  require_safe(o);
  REQUIRE(o.fault == Fault::none);
  REQUIRE(o.states.back() == DeviceState::active);
  REQUIRE(!o.detected_s);
}

// The gains are designed at 20 bar: at 100 bar the 30 % sine is followed within ~60 µm, and ten
// times the friction gives stick-slip of ~0.25 mm; both stay outside ±3 % long enough to trip.
TEST_CASE("pressure-step to 100 bar and friction x10 degrade tracking: the deviation monitor trips within 100 ms",
          "[fault_injection]") {
  for (const FaultSpec& f : {FaultSpec{FaultKind::pressure_step, 100, onset_s}, FaultSpec{FaultKind::friction_x10, 0, onset_s}}) {
    const Outcome o = run(f, 0.4);
    require_safe(o);
    require_latched_and_at_rest(o, Fault::control_deviation, 100e-3);
  }
}

TEST_CASE("a NaN burst shorter than the coast is ridden through; a longer one latches and recovers after clear_fault()",
          "[fault_injection]") {
  SECTION("2 ms of NaN: no fault") {
    const Outcome o = run({FaultKind::sensor_nan, 0, onset_s, 2e-3}, 0.4);
    require_safe(o);
    REQUIRE(*o.detected_s <= onset_s + 2 * tick_s);
    REQUIRE(o.fault == Fault::none);
    REQUIRE(o.transitions.size() == 1);  // only the start: disabled -> active
  }
  SECTION("20 ms of NaN, cleared at 0.3 s: fault -> init -> disabled -> active, tracking again") {
    const Outcome o = run({FaultKind::sensor_nan, 0, onset_s, 20e-3}, 0.6, 0.3);
    require_safe(o);
    REQUIRE(o.fault == Fault::sensor_not_finite);
    REQUIRE(o.states.back() == DeviceState::active);
    std::vector<DeviceState> path;
    for (const Transition& t : o.transitions) path.push_back(t.to);
    REQUIRE(path == std::vector<DeviceState>{DeviceState::active, DeviceState::fault, DeviceState::init,
                                             DeviceState::disabled, DeviceState::active});
    // Tracking again over the last 0.1 s: within 3 % of X_max of the reference 1.5 ms late.
    const std::size_t n = o.trace.size(), d = 15;
    for (std::size_t k = n - 1000; k < n; ++k) REQUIRE(std::abs(o.trace.x_m[k] - o.trace.r_m[k - d]) < 37.5e-6);
  }
}
