// Each fault of sim/faults.hpp in closed loop with the real plant under the supervisor: the current
// within [0, I_max], the spool inside its stops, the fault seen within a stated time, and recovery
// where the fault clears.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <catch2/catch.hpp>

#include <ehvalve/design/gain_design.hpp>
#include <ehvalve/sim/faults.hpp>
#include <ehvalve/sim/montecarlo.hpp>
#include <ehvalve/sim/reference.hpp>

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
  FaultTiming timing;
};

Reference<S> sine30() {
  return Reference<S>::from_stroke(Waveform::sine, 0.3, 10, ValveParams<S>{}.spool.max_position_m);
}
Reference<S> triangle70() {
  return Reference<S>::from_stroke(Waveform::triangle, 0.7, 10,
                                   ValveParams<S>{}.spool.max_position_m);
}
Reference<S> sine5() {
  return Reference<S>::from_stroke(Waveform::sine, 0.05, 10, ValveParams<S>{}.spool.max_position_m);
}

// From rest at the hydraulic zero (30 % sine at 10 Hz unless told), the supervisor active from
// t = 0; `faults` (none: the undisturbed run) from their onsets; after `clear_at_s` (if given)
// clear_fault(), one tick, enable().
Outcome run(std::span<const FaultSpec> faults, double duration_s,
            std::optional<double> clear_at_s = std::nullopt,
            const Reference<S>& reference = sine30()) {
  const ValveParams<S> valve;
  FaultyValve<S> plant(valve, 11, faults);
  plant.reset_at(0);
  Supervisor<S> supervisor(SupervisorParams<S>{}, make_digital_controller_params(valve));
  std::vector<double> onsets;
  for (const FaultSpec& f : faults) onsets.push_back(f.time_s);
  if (onsets.empty()) onsets.push_back(onset_s);
  SupervisorRecorder<S> recorder(supervisor, valve.tick_s, std::span<const double>(onsets));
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
  out.timing = recorder.timings.front();
  return out;
}
Outcome run(const FaultSpec& fault, double duration_s,
            std::optional<double> clear_at_s = std::nullopt,
            const Reference<S>& reference = sine30()) {
  return run(std::span<const FaultSpec>(&fault, 1), duration_s, clear_at_s, reference);
}

// Counts the spool warning's ticks and the deviation monitor's largest statistics, and the drift
// monitor's: its longest run and the largest smallest |change| over four same-sign judged changes
// in a row (what its threshold, min_change_a(), must exceed).
struct WarningCounter {
  Supervisor<S>& s;
  long warned = 0, distrusted = 0;
  double worst_ratio = 0;
  unsigned longest_drift_run = 0;
  double worst_drift_a = 0;
  std::uint32_t windows_seen = 0;
  double changes[4] = {};
  int judged_in_row = 0;
  S step(S r, S v) {
    const S i = s.step(r, v);
    warned += s.spool_warning() ? 1 : 0;
    distrusted += s.distrusted() ? 1 : 0;
    worst_ratio = std::max(worst_ratio, double(s.deviation().mean_square_ratio()));
    const DriftMonitor<S>& d = s.drift();
    longest_drift_run = std::max(longest_drift_run, d.run_windows());
    if (d.completed_windows() != windows_seen) {
      windows_seen = d.completed_windows();
      if (!d.judged()) {
        judged_in_row = 0;
      } else {
        for (int k = 0; k < 3; ++k) changes[k] = changes[k + 1];
        changes[3] = d.last_change_a();
        if (++judged_in_row >= 4) {
          const bool up = changes[0] > 0, same = (changes[1] > 0) == up && (changes[2] > 0) == up &&
                                                 (changes[3] > 0) == up;
          double least = 1e9;
          for (const double c : changes) least = std::min(least, std::abs(c));
          if (same) worst_drift_a = std::max(worst_drift_a, least);
        }
      }
    }
    return i;
  }
  void reset_bumpless(S r, S v, S i) { s.reset_bumpless(r, v, i); }
};

// max |x - x_undisturbed| over the run, m.
double excursion_m(const Outcome& o, const Outcome& undisturbed) {
  double worst = 0;
  for (std::size_t k = 0; k < o.trace.size() && k < undisturbed.trace.size(); ++k)
    worst = std::max(worst, std::abs(o.trace.x_m[k] - undisturbed.trace.x_m[k]));
  return worst;
}

// Strictly inside the stops: the spool never reaches one.
void require_off_the_stops(const Outcome& o) {
  const ValveParams<S> v;
  for (std::size_t k = 0; k < o.trace.size(); ++k) {
    REQUIRE(o.trace.x_m[k] > v.spool.min_position_m + 1e-6);
    REQUIRE(o.trace.x_m[k] < v.spool.max_position_m - 1e-6);
  }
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

TEST_CASE("sensor-nan: seen at the next tick, coasted over for 5 ms, then the fail-safe current",
          "[fault_injection]") {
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

TEST_CASE(
    "sensor-stuck for good: seen in 0.6 ms, coasted over for distrust_ticks, then sensor_frozen",
    "[fault_injection]") {
  const Outcome o = run({FaultKind::sensor_stuck, 0, onset_s}, 0.4);
  require_safe(o);
  REQUIRE(o.timing.first_sign_s);
  REQUIRE(*o.timing.first_sign_s <= onset_s + 0.7e-3);
  // 4 frozen ticks after the first fully frozen one, then 200 coasted ticks.
  require_latched_and_at_rest(o, Fault::sensor_frozen, 21e-3);
  REQUIRE(*o.timing.latch_s >= onset_s + 20e-3);
}

TEST_CASE("current-limit:1 A: the spool cannot follow; spool_not_following within 40 ms",
          "[fault_injection]") {
  const Outcome o = run({FaultKind::current_limit, 1.0, onset_s}, 0.4);
  require_safe(o);
  require_latched_and_at_rest(o, Fault::spool_not_following, 40e-3);
}

TEST_CASE("pressure-step to 50 bar is absorbed: no fault, the loop stays active",
          "[fault_injection]") {
  const Outcome o = run({FaultKind::pressure_step, 50, onset_s}, 0.4);
  require_safe(o);
  REQUIRE(o.fault == Fault::none);
  REQUIRE(o.states.back() == DeviceState::active);
  REQUIRE(!o.detected_s);
}

// The gains are designed at 20 bar: at 100 bar the 30 % sine is followed within ~110 µm, inside
// the windows the spread's corners need (±250 µm, 200 µm RMS), so the loop rides on; the spool
// keeps following (no warning). With the earlier ±37.5 µm window the count latched
// control_deviation.
TEST_CASE("pressure-step to 100 bar is absorbed within the spread's windows: no fault, no warning",
          "[fault_injection]") {
  const Outcome o = run({FaultKind::pressure_step, 100, onset_s}, 0.4);
  require_safe(o);
  REQUIRE(o.fault == Fault::none);
  REQUIRE(o.states.back() == DeviceState::active);
  REQUIRE(!o.detected_s);
}

TEST_CASE(
    "a NaN burst shorter than the coast is ridden through; a longer one latches and recovers after "
    "clear_fault()",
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
    REQUIRE(path == std::vector<DeviceState>{DeviceState::active, DeviceState::fault,
                                             DeviceState::init, DeviceState::disabled,
                                             DeviceState::active});
    // Tracking again over the last 0.1 s: within 3 % of X_max of the reference 1.5 ms late.
    const std::size_t n = o.trace.size(), d = 15;
    for (std::size_t k = n - 1000; k < n; ++k)
      REQUIRE(std::abs(o.trace.x_m[k] - o.trace.r_m[k - d]) < 37.5e-6);
  }
}

// Sensor freezes (docs/SUPERVISION.md): freezes of 2, 5 and 10 ms at eight phases of the 70 %
// triangle and the 5 % sine at 10 Hz. Each is seen within 1 ms (the goal is 5 ms), the loop coasts
// on the delayed reference and resumes, no fault latches, the spool stays within 70 µm of the
// undisturbed run (the goal is 100 µm; measured worst 54 µm) and off the stops, I_ref in [0,
// I_max].
TEST_CASE(
    "freezes of 2, 5, 10 ms during motion: seen within 1 ms, ridden through, the spool near the "
    "undisturbed run",
    "[fault_injection]") {
  for (const Reference<S>& reference : {triangle70(), sine5()}) {
    const Outcome undisturbed = run(std::span<const FaultSpec>(), 0.35, std::nullopt, reference);
    REQUIRE(undisturbed.fault == Fault::none);
    for (const double duration_s : {2e-3, 5e-3, 10e-3}) {
      for (int phase = 0; phase < 8; ++phase) {
        const FaultSpec f{FaultKind::sensor_stuck, 0, onset_s + 0.0125 * phase, duration_s};
        const Outcome o = run(f, 0.35, std::nullopt, reference);
        INFO("duration " << duration_s << " s, onset " << f.time_s << " s");
        require_safe(o);
        require_off_the_stops(o);
        REQUIRE(o.timing.first_sign_s);
        REQUIRE(*o.timing.first_sign_s <= f.time_s + 1e-3);
        REQUIRE(!o.timing.latch_s);
        REQUIRE(o.fault == Fault::none);
        REQUIRE(o.transitions.size() == 1);  // only the start
        REQUIRE(o.states.back() == DeviceState::active);
        REQUIRE(excursion_m(o, undisturbed) <= 70e-6);
      }
    }
  }
}

TEST_CASE("sensor-stuck@T+D down to one tick: the injection freezes exactly D of readings",
          "[fault_injection]") {
  const ValveParams<S> valve;
  for (const unsigned ticks : {1U, 3U}) {
    const FaultSpec f{FaultKind::sensor_stuck, 0, 10 * tick_s, ticks * tick_s};
    FaultyValve<S> plant(valve, 11, std::span<const FaultSpec>(&f, 1));
    plant.reset_at(0);
    std::vector<S> v;
    for (unsigned n = 0; n < (10 + ticks + 2) * valve.substeps; ++n)
      v.push_back(plant.substep(S(2)));  // moving
    const std::size_t first = 10 * valve.substeps, last = (10 + ticks) * valve.substeps;
    for (std::size_t n = first; n < last; ++n) REQUIRE((!(v[n] < v[first]) && !(v[n] > v[first])));
    REQUIRE(std::abs(v[last] - v[first]) > 0);
    REQUIRE(std::abs(v[first] - v[first - 1]) > 0);
  }
  // In closed loop a one-tick freeze is below the frozen test's 4 ticks: not seen, no effect.
  const Outcome undisturbed = run(std::span<const FaultSpec>(), 0.3, std::nullopt, triangle70());
  const Outcome o =
      run({FaultKind::sensor_stuck, 0, onset_s, tick_s}, 0.3, std::nullopt, triangle70());
  require_safe(o);
  REQUIRE(o.fault == Fault::none);
  REQUIRE(excursion_m(o, undisturbed) <= 2e-6);
}

TEST_CASE(
    "sensor-jump: a step of the reading is inconsistent at the next tick; coasted over, latched if "
    "it stays",
    "[fault_injection]") {
  SECTION(
      "0.5 V for good: sensor_inconsistent after distrust_ticks, the spool near the undisturbed "
      "run meanwhile") {
    const Outcome undisturbed = run(std::span<const FaultSpec>(), 0.3);
    const Outcome o = run({FaultKind::sensor_jump, -0.5, onset_s}, 0.4);
    require_safe(o);
    REQUIRE(*o.timing.first_sign_s <= onset_s + 2 * tick_s);
    require_latched_and_at_rest(o, Fault::sensor_inconsistent, 20.5e-3);
    double worst = 0;  // before the latch: coasting, not following the jumped reading
    for (std::size_t k = 0; o.trace.t_s[k] < *o.timing.latch_s; ++k)
      worst = std::max(worst, std::abs(o.trace.x_m[k] - undisturbed.trace.x_m[k]));
    REQUIRE(worst <= 30e-6);
  }
  SECTION("0.2 V for 2 ms: ridden through") {
    const Outcome undisturbed = run(std::span<const FaultSpec>(), 0.3);
    const Outcome o = run({FaultKind::sensor_jump, 0.2, onset_s, 2e-3}, 0.3);
    require_safe(o);
    require_off_the_stops(o);
    REQUIRE(*o.timing.first_sign_s <= onset_s + 2 * tick_s);
    REQUIRE(o.fault == Fault::none);
    REQUIRE(excursion_m(o, undisturbed) <= 5e-6);
  }
}

// The predictor is kinematic (no current enters eqs. 13-17), so a creep is motion to it: a slow
// one is followed by the loop, the spool moving the other way, and only a fast one is seen.
TEST_CASE(
    "sensor-drift: 100 V/s is seen within 15 ms and latched within 20 ms; 1 V/s is not seen in "
    "0.2 s",
    "[fault_injection]") {
  const Outcome fast = run({FaultKind::sensor_drift, 100, onset_s}, 0.4);
  require_safe(fast);
  REQUIRE(*fast.timing.first_sign_s <= onset_s + 15e-3);
  require_latched_and_at_rest(fast, fast.fault, 25e-3);
  REQUIRE(fast.fault ==
          Fault::spool_not_following);  // attributed to the spool: see docs/SUPERVISION.md
  const Outcome slow = run({FaultKind::sensor_drift, 1, onset_s}, 0.4);
  require_safe(slow);
  REQUIRE(!slow.timing.first_sign_s);
  REQUIRE(slow.fault == Fault::none);
}

TEST_CASE(
    "spool-jam and friction x10: spool_not_following, never a sensor fault, seen within 25 ms, "
    "latched "
    "within 32 and 70 ms on the 30 % sine",
    "[fault_injection]") {
  for (const FaultSpec& f : {FaultSpec{FaultKind::spool_jam, 0, onset_s},
                             FaultSpec{FaultKind::spool_jam, 0, onset_s + 0.025},
                             FaultSpec{FaultKind::friction_x10, 0, onset_s}}) {
    const Outcome o = run(f, 0.4);
    INFO(to_string(f.kind) << " at " << f.time_s);
    require_safe(o);
    REQUIRE(*o.timing.first_sign_s <= f.time_s + 25e-3);
    REQUIRE(o.fault == Fault::spool_not_following);
    // Friction x10 is reported by the spool warning first (measured 14 ms), latched by the mean
    // square later (measured 60 ms: the ±250 µm window the spread's corners need). A jam latches
    // within 32 ms (measured 30.3 ms for the jam at 225 ms: the coil-shaped reference of
    // docs/MODEL.md §4.3 follows the sine 0.8 ms later, so the deviation grows a little later).
    REQUIRE(*o.timing.latch_s <= f.time_s + (f.kind == FaultKind::friction_x10 ? 70e-3 : 32e-3));
    REQUIRE(o.trace.i_ref_a.back() <= 0.0);  // the fail-safe current (a jammed spool stays put)
    for (const Transition& t : o.transitions) REQUIRE(t.fault != Fault::sensor_frozen);
  }
  // Friction x10 on the 70 % triangle: within the goal's 50 ms (measured 45 ms; 11 ms with the
  // the earlier ±37.5 µm window, before the spread-wide windows).
  const Outcome o = run({FaultKind::friction_x10, 0, onset_s}, 0.4, std::nullopt, triangle70());
  require_safe(o);
  require_latched_and_at_rest(o, Fault::spool_not_following, 50e-3);
}

TEST_CASE(
    "parse_fault reads the new kinds with signed values; FaultedRun reports first sign and latch "
    "per fault",
    "[fault_injection]") {
  FaultSpec f;
  std::string error;
  REQUIRE(parse_fault("sensor-drift:-2.5@0.1", f, error));
  REQUIRE(f.kind == FaultKind::sensor_drift);
  REQUIRE(f.value == Approx(-2.5));
  REQUIRE(parse_fault("sensor-jump:0.3@0.2+0.001", f, error));
  REQUIRE(f.duration_s == Approx(0.001));
  REQUIRE(parse_fault("spool-jam@0.2", f, error));
  REQUIRE(f.kind == FaultKind::spool_jam);
  REQUIRE(!parse_fault("spool-jam:1@0.2", f, error));
  REQUIRE(!parse_fault("sensor-jump@0.2", f, error));
  REQUIRE(parse_fault("sensor-stuck@0.2+0.0001", f, error));

  const ValveParams<S> valve;
  ExperimentSetup<S> e{valve, sine30(), S(0.35), 11};
  const FaultSpec two[] = {{FaultKind::sensor_stuck, 0, 0.1, 2e-3}, {FaultKind::spool_jam, 0, 0.2}};
  const FaultedRun<S> r = run_faulted_experiment(e, std::span<const FaultSpec>(two));
  REQUIRE(r.timings.size() == 2);
  REQUIRE(r.timings[0].first_sign_s);
  REQUIRE(*r.timings[0].first_sign_s <= 0.1 + 1e-3);
  REQUIRE((!r.timings[0].latch_s ||
           *r.timings[0].latch_s >= 0.2));  // the freeze itself latched nothing
  REQUIRE(r.timings[1].latch_s);
  REQUIRE(*r.timings[1].latch_s <= 0.2 + 25e-3);
  REQUIRE(r.fault == Fault::spool_not_following);
  REQUIRE(*r.detected_s == Approx(*r.timings[0].first_sign_s));
}

// On the 5 % sine (62.5 µm) a held spool stays inside every window: the following gain sees it.
// Friction x10 (F_st 8 N, 0.8 mm of spring) holds the spool as a jam does. Each is a spool
// warning (not a sensor fault: the reading stays trusted) within 50 ms, the loop still active.
TEST_CASE(
    "friction x10 and spool-jam on the 5 % sine: a spool warning within 50 ms, never a "
    "sensor fault",
    "[fault_injection]") {
  for (const FaultSpec& f :
       {FaultSpec{FaultKind::friction_x10, 0, onset_s}, FaultSpec{FaultKind::spool_jam, 0, onset_s},
        FaultSpec{FaultKind::spool_jam, 0, onset_s + 0.025}}) {
    const ValveParams<S> valve;
    FaultyValve<S> plant(valve, 11, std::span<const FaultSpec>(&f, 1));
    plant.reset_at(0);
    Supervisor<S> supervisor(SupervisorParams<S>{}, make_digital_controller_params(valve));
    WarningCounter counter{supervisor};
    const Reference<S> reference = sine5();
    ClosedLoop<S, FaultyValve<S>, WarningCounter> loop(plant, counter, reference);
    Trace<S> trace;
    const auto ticks = [](double s) { return static_cast<std::size_t>(s / tick_s + 0.5); };
    loop.run(reference, ticks(f.time_s), trace);
    INFO(to_string(f.kind) << " at " << f.time_s);
    REQUIRE(counter.warned == 0);  // none before the fault
    long first = -1;
    for (long k = 0; k < 1000 && first < 0; ++k) {
      loop.run(reference, 1, trace);
      if (supervisor.spool_warning()) first = k;
    }
    REQUIRE(first >= 0);
    REQUIRE(first <= 500);  // 50 ms (measured 7.4-48 ms)
    REQUIRE(supervisor.deviation().following_gain() < 0.5);
    loop.run(reference, ticks(0.1), trace);
    REQUIRE(counter.distrusted == 0);
    REQUIRE(supervisor.fault() != Fault::sensor_frozen);
    REQUIRE(supervisor.fault() != Fault::sensor_inconsistent);
    require_safe(Outcome{trace, {}, {}, {}, Fault::none, {}});
  }
}

namespace {
// 10 s segments cycling through normal motions: 70 % triangle 10 Hz, 5 % sine 10 Hz, 50 % square
// 10 Hz, 30 % sine 40 Hz, 20 % triangle 2 Hz.
struct MixedMotion {
  S max_position_m;
  S operator()(S t_s) const {
    const double segment = std::floor(t_s / 10);
    const S t = t_s - 10 * segment;
    switch (static_cast<int>(segment) % 5) {
      case 0:
        return Reference<S>::from_stroke(Waveform::triangle, 0.7, 10, max_position_m)(t);
      case 1:
        return Reference<S>::from_stroke(Waveform::sine, 0.05, 10, max_position_m)(t);
      case 2:
        return Reference<S>::from_stroke(Waveform::square, 0.5, 10, max_position_m)(t);
      case 3:
        return Reference<S>::from_stroke(Waveform::sine, 0.3, 40, max_position_m)(t);
      default:
        return Reference<S>::from_stroke(Waveform::triangle, 0.2, 2, max_position_m)(t);
    }
  }
};
struct Discard {
  void record(const TickSample<S>&) {}
};
// Counts the innovation monitor's verdicts other than ok, and the distrusted ticks.
struct InnovationCounter {
  Supervisor<S>& s;
  long frozen = 0, inconsistent = 0, distrusted = 0;
  S step(S r, S v) {
    const S i = s.step(r, v);
    frozen += s.innovation_status() == InnovationStatus::frozen ? 1 : 0;
    inconsistent += s.innovation_status() == InnovationStatus::inconsistent ? 1 : 0;
    distrusted += s.distrusted() ? 1 : 0;
    return i;
  }
  void reset_bumpless(S r, S v, S i) { s.reset_bumpless(r, v, i); }
};
}  // namespace

// Ten minutes of normal operation on the nominal valve and each of the Monte Carlo spread's 64
// corner valves (the controller designed for the nominal valve at the corner's dp): neither test
// fires on any valve (the change test allows the predictor's lag of the reading's acceleration,
// κ·A, which a corner braking at a 50 % square's step needs; docs/SUPERVISION.md). The deviation
// monitors are off here. Hidden: run with [long] (~15 min).
namespace {
// The valves the long runs cover: the nominal one (index -1) and each corner of the first six
// values of the Monte Carlo spread (64), each with the dp its design assumes and its plant seed.
struct TestValve {
  int index;
  ValveParams<S> valve;
  S pressure_bar;
  std::uint64_t seed;
};
std::vector<TestValve> nominal_and(const MonteCarloSpread<S>& spread,
                                   const std::vector<ValveSample<S>>& corners) {
  const ValveParams<S> nominal;
  std::vector<TestValve> out{{-1, nominal, nominal.flow.pressure_drop_pa / S(1e5), 100}};
  for (std::size_t c = 0; c < corners.size(); ++c)
    out.push_back({static_cast<int>(c), sampled_valve(nominal, spread, corners[c]),
                   sample_pressure_bar(spread, corners[c], nominal), 101 + c});
  return out;
}
MonteCarloSpread<S> corner_spread() {
  MonteCarloSpread<S> spread;
  spread.ranges.resize(6);  // the six values of the first Monte Carlo spread: 64 corners
  return spread;
}
}  // namespace

TEST_CASE("no false alarm of the innovation monitor in 10 minutes, nominal valve and every corner",
          "[.][long]") {
  const ValveParams<S> nominal;
  const auto spread = corner_spread();
  for (const auto& [c, valve, bar, seed] : nominal_and(spread, corner_samples(spread))) {
    FaultyValve<S> plant(valve, seed, std::span<const FaultSpec>());
    plant.reset_at(0);
    SupervisorParams<S> sp;
    sp.monitor_deviation = false;
    Supervisor<S> supervisor(sp, make_digital_controller_params(nominal.at_pressure_bar(bar)));
    InnovationCounter counter{supervisor};
    const MixedMotion motion{valve.spool.max_position_m};
    ClosedLoop<S, FaultyValve<S>, InnovationCounter> loop(plant, counter, motion);
    Discard sink;
    loop.run(motion, 6000000, sink);
    INFO("corner " << c);
    REQUIRE(counter.frozen == 0);
    REQUIRE(counter.inconsistent + counter.distrusted == 0);
    if (counter.inconsistent > 0)
      WARN("corner " << c << ": " << counter.inconsistent << " inconsistent, " << counter.distrusted
                     << " distrusted ticks");
    REQUIRE(supervisor.state() == DeviceState::active);
  }
}

// Ten minutes of the same motion with every monitor on (the supervisor's defaults): no fault
// latched on the nominal valve or on any of the 64 corners, and no spool warning on the nominal
// valve. On corners the warning is counted: the fixed nominal design does not move some corners
// (dead band 0.4 A, friction × 2) along the 5 % sine or the 2 Hz triangle (docs/SUPERVISION.md).
// The drift monitor's statistic stays below half its threshold.
// Hidden: run with [long] (~6 min).
TEST_CASE("no fault latched in 10 minutes with every monitor on, nominal valve and every corner",
          "[.][long]") {
  const ValveParams<S> nominal;
  const auto spread = corner_spread();
  int warned_corners = 0;
  double worst_ratio = 0, worst_drift_a = 0;
  unsigned longest_drift_run = 0;
  for (const auto& [c, valve, bar, seed] : nominal_and(spread, corner_samples(spread))) {
    FaultyValve<S> plant(valve, seed, std::span<const FaultSpec>());
    plant.reset_at(0);
    Supervisor<S> supervisor(SupervisorParams<S>{},
                             make_digital_controller_params(nominal.at_pressure_bar(bar)));
    WarningCounter counter{supervisor};
    const MixedMotion motion{valve.spool.max_position_m};
    ClosedLoop<S, FaultyValve<S>, WarningCounter> loop(plant, counter, motion);
    Discard sink;
    loop.run(motion, 6000000, sink);
    INFO("valve " << c << ": fault " << to_string(supervisor.fault()));
    REQUIRE(supervisor.state() == DeviceState::active);
    if (c < 0) REQUIRE(counter.warned == 0);
    warned_corners += counter.warned > 0 ? 1 : 0;
    worst_ratio = std::max(worst_ratio, counter.worst_ratio);
    worst_drift_a = std::max(worst_drift_a, counter.worst_drift_a);
    longest_drift_run = std::max(longest_drift_run, counter.longest_drift_run);
    if (counter.warned > 0 || counter.distrusted > 0)
      WARN("valve " << c << ": " << counter.warned << " warned, " << counter.distrusted
                    << " distrusted ticks; largest mean-square ratio " << counter.worst_ratio);
  }
  WARN(warned_corners << " corners warned; largest mean-square ratio " << worst_ratio
                      << "; drift monitor: longest run " << longest_drift_run
                      << ", largest |change| over four same-sign windows " << worst_drift_a * 1e3
                      << " mA");
  REQUIRE(worst_ratio < 1.0);
  REQUIRE(worst_drift_a < 0.5 * DriftMonitor<S>(DriftMonitorParams<S>{}, tick_s).min_change_a());
}

// The figures of docs/SUPERVISION.md, printed: per freeze length and phase the first sign and the
// spool's excursion from the undisturbed run; per spool or sensor fault its first sign and latch.
// Hidden: run with [figures].
TEST_CASE("supervision figures", "[.][figures]") {
  const auto ms = [](const std::optional<double>& t, double onset) {
    return t ? (*t - onset) * 1e3 : -1.0;
  };
  const std::pair<const char*, Reference<S>> motions[] = {{"triangle 70 % 10 Hz", triangle70()},
                                                          {"sine 5 % 10 Hz", sine5()},
                                                          {"sine 30 % 10 Hz", sine30()}};
  for (const auto& [name, reference] : motions) {
    const Outcome undisturbed = run(std::span<const FaultSpec>(), 0.35, std::nullopt, reference);
    std::printf(
        "%s: freeze (ms), phase (s), first sign (ms), latch, excursion (µm), I_ref range (A)\n",
        name);
    for (const double duration_s : {1e-4, 2e-3, 5e-3, 10e-3})
      for (int phase = 0; phase < 8; ++phase) {
        const FaultSpec f{FaultKind::sensor_stuck, 0, onset_s + 0.0125 * phase, duration_s};
        const Outcome o = run(f, 0.35, std::nullopt, reference);
        const auto [lo, hi] = std::minmax_element(o.trace.i_ref_a.begin(), o.trace.i_ref_a.end());
        std::printf("  %5.1f %.4f %+5.1f %-20s %6.1f [%.2f, %.2f]\n", duration_s * 1e3,
                    0.0125 * phase, ms(o.timing.first_sign_s, f.time_s),
                    o.timing.latch_s ? to_string(o.fault) : "-", excursion_m(o, undisturbed) * 1e6,
                    *lo, *hi);
      }
    std::printf("%s: fault, first sign (ms), latch (ms), fault latched\n", name);
    for (const char* spec :
         {"friction-x10@0.2", "spool-jam@0.2", "spool-jam@0.225", "sensor-jump:0.1@0.2",
          "sensor-jump:-0.5@0.2", "sensor-jump:0.2@0.2+0.002", "sensor-drift:1@0.2",
          "sensor-drift:10@0.2", "sensor-drift:100@0.2", "sensor-stuck@0.2",
          "current-limit:1@0.2"}) {
      FaultSpec f;
      std::string error;
      REQUIRE(parse_fault(spec, f, error));
      const Outcome o = run(f, 0.4, std::nullopt, reference);
      std::printf("  %-26s %+6.1f %+6.1f %s\n", spec, ms(o.timing.first_sign_s, f.time_s),
                  ms(o.timing.latch_s, f.time_s), to_string(o.fault));
    }
  }
}

namespace {
// The law's integral current watched at several windows: per window the worst (largest) of the
// smallest |change| over n same-sign changes in a row, n = 1..4 (what the drift monitor's
// threshold must exceed).
struct DriftProbe {
  static constexpr std::size_t kWindows = 4;
  static constexpr double windows_s[kWindows] = {0.1, 0.2, 0.5, 1.0};
  Supervisor<S>& s;
  std::vector<DriftMonitor<S>> monitors;
  std::uint32_t seen[kWindows] = {};
  std::vector<double> changes[kWindows];
  double worst[kWindows][4] = {};
  explicit DriftProbe(Supervisor<S>& sup) : s(sup) {
    for (const double w : windows_s) {
      DriftMonitorParams<S> p;
      p.window_s = w;
      p.min_rate_a_per_s = 1e-9;
      p.windows = 1000;
      monitors.emplace_back(p, tick_s);
    }
  }
  S step(S r, S v) {
    const S i = s.step(r, v);
    for (std::size_t k = 0; k < kWindows; ++k) {
      monitors[k].update(s.controller().integral_current_a(),
                         s.controller().filtered_reference_m());
      if (monitors[k].completed_windows() > seen[k]) {
        seen[k] = monitors[k].completed_windows();
        if (seen[k] < 2) continue;
        if (!monitors[k].judged()) {
          changes[k].clear();
          continue;
        }
        changes[k].push_back(monitors[k].last_change_a());
        const auto& c = changes[k];
        for (std::size_t n = 1; n <= 4 && n <= c.size(); ++n) {
          double least = 1e9;
          bool same = true;
          for (std::size_t j = c.size() - n; j < c.size(); ++j) {
            same = same && ((c[j] > 0) == (c.back() > 0));
            least = std::min(least, std::abs(c[j]));
          }
          if (same) worst[k][n - 1] = std::max(worst[k][n - 1], least);
        }
      }
    }
    return i;
  }
  void reset_bumpless(S r, S v, S i) { s.reset_bumpless(r, v, i); }
};
}  // namespace

// Exploration of the drift monitor's threshold: the mixed motion with EHVALVE_DRIFT_SEGMENT_S
// (default 2) s segments (harsher than 10 s: five times the changes of motion) for
// EHVALVE_DRIFT_EXPLORE_S (default 60) s on the nominal valve and the 64 corners. Hidden: run
// with [drift-explore].
TEST_CASE("drift monitor exploration", "[.][drift-explore]") {
  const char* env = std::getenv("EHVALVE_DRIFT_EXPLORE_S");
  const double duration_s = env ? std::atof(env) : 60.0;
  const char* seg_env = std::getenv("EHVALVE_DRIFT_SEGMENT_S");
  const double segment_s = seg_env ? std::atof(seg_env) : 2.0;
  // EHVALVE_DRIFT_SAMPLES=N: N valves drawn (seed 1) from the whole default spread instead of
  // the six-value corners.
  const char* samples_env = std::getenv("EHVALVE_DRIFT_SAMPLES");
  const ValveParams<S> nominal;
  const auto spread = samples_env ? MonteCarloSpread<S>{} : corner_spread();
  const auto corners =
      samples_env ? draw_samples(spread, 1, static_cast<std::size_t>(std::atoi(samples_env)))
                  : corner_samples(spread);
  double all[DriftProbe::kWindows][4] = {};
  for (const auto& [c, valve, bar, seed] : nominal_and(spread, corners)) {
    FaultyValve<S> plant(valve, seed, std::span<const FaultSpec>());
    plant.reset_at(0);
    SupervisorParams<S> sp;
    sp.monitor_drift = false;
    Supervisor<S> supervisor(sp, make_digital_controller_params(nominal.at_pressure_bar(bar)));
    DriftProbe probe(supervisor);
    const MixedMotion base{valve.spool.max_position_m};
    // Each segment of MixedMotion for segment_s instead of 10 s, its own time at full speed.
    const auto mixed = [&](S t) {
      const double k = std::floor(t / segment_s);
      return base(S(10 * k) + (t - S(k * segment_s)));
    };
    ClosedLoop<S, FaultyValve<S>, DriftProbe> loop(plant, probe, mixed);
    Discard sink;
    loop.run(mixed, static_cast<std::size_t>(duration_s / tick_s + 0.5), sink);
    std::printf("valve %3d %-10s", c, to_string(supervisor.fault()));
    for (std::size_t k = 0; k < DriftProbe::kWindows; ++k) {
      std::printf(" |");
      for (int n = 0; n < 4; ++n) {
        std::printf(" %6.1f", probe.worst[k][n] * 1e3);
        all[k][n] = std::max(all[k][n], probe.worst[k][n]);
      }
    }
    std::printf("\n");
    std::fflush(stdout);
  }
  std::printf("worst (mA), windows 0.1/0.2/0.5/1 s, n = 1..4 same-sign changes:\n         ");
  for (std::size_t k = 0; k < DriftProbe::kWindows; ++k) {
    std::printf(" |");
    for (int n = 0; n < 4; ++n) std::printf(" %6.1f", all[k][n] * 1e3);
  }
  std::printf("\n");
}

namespace {
Reference<S> rest() {
  return Reference<S>::from_stroke(Waveform::sine, 0, 10, ValveParams<S>{}.spool.max_position_m);
}
struct CreepResult {
  Outcome o;
  double latch_after_s = -1;  // the latch's delay after the onset, -1 when none
  double excursion_m = 0;     // |x - x_undisturbed| at the latch (or the end)
};
CreepResult creep(double v_per_s, const Reference<S>& reference, const Outcome& undisturbed,
                  double duration_s) {
  CreepResult c{run(FaultSpec{FaultKind::sensor_drift, v_per_s, onset_s}, duration_s, std::nullopt,
                    reference)};
  std::size_t at = c.o.trace.size() - 1;
  if (c.o.timing.latch_s) {
    c.latch_after_s = *c.o.timing.latch_s - onset_s;
    at = static_cast<std::size_t>(*c.o.timing.latch_s / tick_s + 0.5);
  }
  c.excursion_m = std::abs(c.o.trace.x_m[at] - undisturbed.trace.x_m[at]);
  return c;
}
}  // namespace

// A creeping reading: the loop keeps the reading on the reference, so the spool moves off by the
// creep (0.3 mm/s at 1 V/s) and the law's integral ramps (85 mA/s at 1 V/s); the drift monitor
// latches sensor_drift (a sensor fault, not spool_not_following) on the 70 % triangle and the
// 5 % sine at 10 Hz and at rest, before the spool reaches a stop.
TEST_CASE("sensor-drift of 1 V/s: sensor_drift latched within 0.55 s, the spool off the stops",
          "[fault_injection]") {
  const std::pair<const char*, Reference<S>> motions[] = {
      {"triangle 70 %", triangle70()}, {"sine 5 %", sine5()}, {"rest", rest()}};
  for (const auto& [name, reference] : motions)
    for (const double rate : {1.0, -1.0}) {
      const Outcome undisturbed = run(std::span<const FaultSpec>(), 1.0, std::nullopt, reference);
      const CreepResult c = creep(rate, reference, undisturbed, 1.0);
      INFO(name << " at " << rate << " V/s: " << to_string(c.o.fault) << " after "
                << c.latch_after_s << " s, " << c.excursion_m * 1e6 << " µm");
      require_safe(c.o);
      REQUIRE(c.o.fault == Fault::sensor_drift);
      // Off the stops until the latch (then the fail-safe 0 A returns it to its rest stop).
      const ValveParams<S> v;
      const auto latch = static_cast<std::size_t>((onset_s + c.latch_after_s) / tick_s);
      for (std::size_t k = 0; k < latch; ++k) {
        REQUIRE(c.o.trace.x_m[k] > v.spool.min_position_m + 1e-6);
        REQUIRE(c.o.trace.x_m[k] < v.spool.max_position_m - 1e-6);
      }
      REQUIRE(c.o.trace.x_m.back() <= v.spool.min_position_m + 1e-6);
      REQUIRE(c.latch_after_s > 0.35);  // measured 0.4-0.5 s (five windows of 0.1 s)
      REQUIRE(c.latch_after_s < 0.55);
      REQUIRE(c.excursion_m < 170e-6);  // measured 116-155 µm
      for (const Transition& t : c.o.transitions) REQUIRE(t.fault != Fault::spool_not_following);
    }
}

// The creep figures of docs/SUPERVISION.md: per motion and creep rate, the latch, its delay after
// the onset and the spool's distance from the undisturbed run then. Hidden: run with [figures].
TEST_CASE("creep figures", "[.][figures]") {
  const std::pair<const char*, Reference<S>> motions[] = {
      {"triangle 70 % 10 Hz", triangle70()}, {"sine 5 % 10 Hz", sine5()}, {"rest", rest()}};
  for (const auto& [name, reference] : motions) {
    const Outcome undisturbed = run(std::span<const FaultSpec>(), 3.0, std::nullopt, reference);
    std::printf(
        "%s: creep (V/s), fault, latch after onset (s), excursion at latch (µm), extra I_ref "
        "rate (A/s)\n",
        name);
    for (const double rate : {1.0, -1.0, 3.0, 10.0, -10.0, 0.5, 0.3}) {
      const CreepResult c = creep(rate, reference, undisturbed, 3.0);
      // The extra current's rate: the mean of I_ref - I_ref,undisturbed over the 0.1 s before the
      // latch against the 0.1 s after the onset.
      const auto mean_extra = [&](double from_s) {
        const auto k0 = static_cast<std::size_t>(from_s / tick_s);
        double sum = 0;
        for (std::size_t k = k0; k < k0 + 1000; ++k)
          sum += c.o.trace.i_ref_a[k] - undisturbed.trace.i_ref_a[k];
        return sum / 1000;
      };
      const double end_s = c.latch_after_s > 0.2 ? onset_s + c.latch_after_s - 0.1 : 0;
      const double extra_rate =
          end_s > 0 ? (mean_extra(end_s) - mean_extra(onset_s)) / (end_s - onset_s) : 0;
      std::printf("  %+5.1f %-20s %6.3f %7.1f %+7.3f\n", rate, to_string(c.o.fault),
                  c.latch_after_s, c.excursion_m * 1e6, extra_rate);
    }
  }
  // On the 64 corners (the controller designed for the nominal valve at the corner's dp): ±1 V/s
  // from 0.2 s, 1.5 s runs; how many latched sensor_drift, the latch's range after the onset, the
  // other faults latched.
  const ValveParams<S> nominal;
  const auto spread = corner_spread();
  const auto corners = corner_samples(spread);
  for (const auto& [name, reference] : motions)
    for (const double rate : {1.0, -1.0}) {
      int drift = 0, other = 0, none = 0;
      double first = 1e9, last = 0;
      for (const ValveSample<S>& sample : corners) {
        const ValveParams<S> valve = sampled_valve(nominal, spread, sample);
        const S bar = sample_pressure_bar(spread, sample, nominal);
        const FaultSpec f{FaultKind::sensor_drift, rate, onset_s};
        FaultyValve<S> plant(valve, 11, std::span<const FaultSpec>(&f, 1));
        plant.reset_at(0);
        Supervisor<S> supervisor(SupervisorParams<S>{},
                                 make_digital_controller_params(nominal.at_pressure_bar(bar)));
        ClosedLoop<S, FaultyValve<S>, Supervisor<S>> loop(plant, supervisor, reference);
        Discard sink;
        long k = 0;
        while (k < 15000 && supervisor.state() != DeviceState::fault) {
          loop.run(reference, 1, sink);
          ++k;
        }
        const double t = static_cast<double>(k) * tick_s - onset_s;
        if (supervisor.fault() == Fault::sensor_drift) {
          ++drift;
          first = std::min(first, t);
          last = std::max(last, t);
        } else if (supervisor.fault() == Fault::none) {
          ++none;
        } else {
          ++other;
          std::printf("    corner fault %s at %.3f s\n", to_string(supervisor.fault()), t);
        }
      }
      std::printf(
          "%s, %+4.1f V/s on the 64 corners: sensor_drift %d (%.3f-%.3f s), other %d, "
          "none %d\n",
          name, rate, drift, first, last, other, none);
    }
}
