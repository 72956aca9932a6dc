#include <limits>
#include <random>
#include <string>

#include <catch2/catch.hpp>

#include <ehvalve/control/controller_concepts.hpp>
#include <ehvalve/control/supervisor.hpp>
#include <ehvalve/design/gain_design.hpp>

#include "support/allocation_counter.hpp"

using ehvalve::DeviceState;
using ehvalve::Fault;
using ehvalve::Supervisor;
using ehvalve::SupervisorParams;

namespace {
template <class S>
const ehvalve::DigitalControllerParams<S>& design() {
  static const auto p = ehvalve::make_digital_controller_params(ehvalve::ValveParams<S>{});
  return p;
}
// The sensor voltage of a position as the controller's input stage reads it.
template <class S>
S volts(S x_m) {
  return design<S>().input.sensor_gain_v_per_m * x_m + design<S>().input.sensor_bias_v;
}
// Bit-for-bit the same output (exact comparison without -Wfloat-equal).
template <class S>
bool identical(S a, S b) {
  return !(a < b) && !(a > b);
}
template <class S>
constexpr S not_a_number = std::numeric_limits<S>::quiet_NaN();
}  // namespace

TEMPLATE_TEST_CASE("init -> disabled on the first valid reading; init -> fault on an invalid one",
                   "[supervisor]", float, double) {
  using S = TestType;
  Supervisor<S> a(SupervisorParams<S>{}, design<S>());
  REQUIRE(a.validation().ok());
  REQUIRE(a.state() == DeviceState::init);
  REQUIRE(!a.enable());  // refused before the sensor has been seen
  REQUIRE(identical(a.step(S(0), volts(S(-2.5e-3))), S(0)));
  REQUIRE(a.state() == DeviceState::disabled);

  Supervisor<S> b(SupervisorParams<S>{}, design<S>());
  REQUIRE(identical(b.step(S(0), S(10)), S(0)));  // open LVDT: saturated
  REQUIRE(b.state() == DeviceState::fault);
  REQUIRE(b.fault() == Fault::sensor_at_rail);
}

TEMPLATE_TEST_CASE(
    "disabled -> active is bumpless; active -> hold freezes the reference; hold -> active; disable",
    "[supervisor]", float, double) {
  using S = TestType;
  SupervisorParams<S> sp;
  sp.fail_safe_current_a = S(0.4);
  Supervisor<S> s(sp, design<S>());
  (void)s.step(S(0), volts(S(-2.5e-3)));
  REQUIRE(s.state() == DeviceState::disabled);
  REQUIRE(s.output_a() == Approx(0.4));
  REQUIRE(s.enable());
  REQUIRE(s.state() == DeviceState::active);
  const S first = s.step(S(0), volts(S(-2.5e-3)));
  // The integral preset to the current being output: the controller's own bumpless start (0.4 A,
  // or under the dither policy its centre, 0.4 A - w/2).
  ehvalve::DigitalController<S> alone(design<S>());
  alone.reset_bumpless(S(0), volts(S(-2.5e-3)), S(0.4));
  REQUIRE(first == Approx(alone.step(S(0), volts(S(-2.5e-3)))).epsilon(1e-4));
  for (int k = 0; k < 50; ++k) (void)s.step(S(0), volts(S(-2.5e-3)));
  REQUIRE(s.output_a() > S(0.5));  // the loop acts: the spool is 2.5 mm short of the reference

  REQUIRE(s.hold());
  REQUIRE(s.state() == DeviceState::hold);
  // In hold, a new reference does not reach the controller: the same output as with the old one.
  Supervisor<S> twin = s;
  const S held = s.step(S(1e-3), volts(S(-2.5e-3)));
  REQUIRE(identical(held, twin.step(S(0), volts(S(-2.5e-3)))));
  REQUIRE(s.enable());
  REQUIRE(s.state() == DeviceState::active);
  REQUIRE(s.disable());
  REQUIRE(s.state() == DeviceState::disabled);
  REQUIRE(s.step(S(0), volts(S(-2.5e-3))) == Approx(0.4));
}

TEMPLATE_TEST_CASE("disabled -> hold closes the loop on the measured position", "[supervisor]",
                   float, double) {
  using S = TestType;
  Supervisor<S> s(SupervisorParams<S>{}, design<S>());
  (void)s.step(S(0), volts(S(1e-4)));
  REQUIRE(s.hold());
  REQUIRE(s.state() == DeviceState::hold);
  Supervisor<S> twin = s;
  // Held at the measured 0.1 mm: the commanded reference does not matter.
  for (int k = 0; k < 100; ++k)
    REQUIRE(identical(s.step(S(1e-3), volts(S(1e-4))), twin.step(S(-1e-3), volts(S(1e-4)))));
}

TEMPLATE_TEST_CASE(
    "an invalid reading is coasted over for coast_ticks, then the fault latches at the fail-safe "
    "current",
    "[supervisor]", float, double) {
  using S = TestType;
  const SupervisorParams<S> sp;
  Supervisor<S> s(sp, design<S>());
  s.reset_bumpless(S(0), volts(S(0)), S(1.6));
  REQUIRE(s.state() == DeviceState::active);
  for (int k = 0; k < 20; ++k) (void)s.step(S(0), volts(S(0)));
  SECTION("a burst shorter than coast_ticks: the loop resumes, no fault") {
    for (unsigned k = 0; k < sp.coast_ticks; ++k) {
      const S i = s.step(S(0), not_a_number<S>);
      REQUIRE(s.state() == DeviceState::active);
      REQUIRE(s.coasted_ticks() == k + 1);
      REQUIRE(i > S(1.0));  // coasting on the prediction keeps holding, not dropping the spool
    }
    (void)s.step(S(0), volts(S(0)));
    REQUIRE(s.coasted_ticks() == 0);
    REQUIRE(s.fault() == Fault::none);
  }
  SECTION("one tick more: fault, fail-safe current, latched until clear_fault()") {
    for (unsigned k = 0; k < sp.coast_ticks; ++k)
      (void)s.step(S(0), std::numeric_limits<S>::infinity());
    REQUIRE(s.state() == DeviceState::active);
    REQUIRE(identical(s.step(S(0), not_a_number<S>), sp.fail_safe_current_a));
    REQUIRE(s.state() == DeviceState::fault);
    REQUIRE(s.fault() == Fault::sensor_not_finite);
    for (int k = 0; k < 10; ++k) REQUIRE(identical(s.step(S(0), volts(S(0))), S(0)));
    REQUIRE(s.state() == DeviceState::fault);
    REQUIRE(!s.enable());
    REQUIRE(s.clear_fault());
    REQUIRE(s.state() == DeviceState::init);
    REQUIRE(s.fault() == Fault::none);
    (void)s.step(S(0), volts(S(0)));
    REQUIRE(s.state() == DeviceState::disabled);
    REQUIRE(s.enable());
  }
}

TEMPLATE_TEST_CASE("a stuck sensor and a lasting deviation latch their faults", "[supervisor]",
                   float, double) {
  using S = TestType;
  SupervisorParams<S> sp;
  sp.monitor_innovation = false;  // the measurement and deviation monitors alone
  Supervisor<S> s(sp, design<S>());
  s.reset_bumpless(S(0), volts(S(0)), S(1.5));
  SECTION("stuck: the reading frozen while the reference (and so the current) moves") {
    // The plain reference filter: the coil-shaped one (docs/MODEL.md §4.3) turns a 5 kHz toggle
    // into a current that hardly moves, which is no stuck sensor's sign.
    auto plain = design<S>();
    plain.reference = ehvalve::ReferenceFilterParams<S>{};
    Supervisor<S> u(sp, plain);
    u.reset_bumpless(S(0), volts(S(0)), S(1.5));
    int ticks = 0;
    while (u.state() == DeviceState::active && ticks < 1000) {
      (void)u.step(S(5e-4) * static_cast<S>(ticks % 2 == 0),
                   volts(S(0)));  // a 0.5 mm square at 5 kHz
      ++ticks;
    }
    REQUIRE(u.fault() == Fault::sensor_stuck);
    REQUIRE(ticks <= static_cast<int>(sp.measurement.stuck_ticks) + 5);
  }
  SECTION("deviation: the measurement 0.3 mm off (after 5 ticks on target), noise moving it") {
    int ticks = 0;
    while (s.state() == DeviceState::active && ticks < 1000) {
      (void)s.step(S(0), volts(ticks < 5 ? S(0) : S(3e-4) + S(1e-6) * static_cast<S>(ticks % 3)));
      ++ticks;
    }
    // 300-302 µm against a 200 µm following window: the mean square (m_k = d²(1 - 0.995^k))
    // trips first, at k = ceil(ln(1 - (200/d)²)/ln(0.995)) = 116..118 ticks, before the 300-tick
    // count.
    REQUIRE(s.fault() == Fault::spool_not_following);
    REQUIRE(ticks >= 5 + 115);
    REQUIRE(ticks <= 5 + 118);
  }
  SECTION("deviation, the mean square off: the count trips after trip_ticks") {
    SupervisorParams<S> q = sp;
    q.deviation.mean_square_s = S(0);
    Supervisor<S> t(q, design<S>());
    t.reset_bumpless(S(0), volts(S(0)), S(1.5));
    int ticks = 0;
    while (t.state() == DeviceState::active && ticks < 1000) {
      (void)t.step(S(0), volts(ticks < 5 ? S(0) : S(2.6e-4) + S(1e-6) * static_cast<S>(ticks % 3)));
      ++ticks;
    }
    REQUIRE(t.fault() == Fault::control_deviation);
    REQUIRE(ticks == 5 + static_cast<int>(q.deviation.trip_ticks(design<S>().tick_s)));
  }
}

namespace {
// A reading with white noise of σ = 0.5 µm around a position, as the LVDT's tick mean gives it.
template <class S>
struct NoisyReading {
  std::mt19937 rng{3};
  std::normal_distribution<double> n{0, 0.5e-6};
  S operator()(double x_m) { return volts(static_cast<S>(x_m + n(rng))); }
};

// A controller of the user's own that satisfies the concept: counts its calls, records whether a
// NaN ever reached it, and outputs a fixed current (the supervisor must not need more of it).
template <class S>
struct CountingController {
  struct Params {
    S max_current_a = S(3);
    [[nodiscard]] constexpr ehvalve::Validation validate() const noexcept { return {}; }
  };
  explicit constexpr CountingController(const Params& p) noexcept : max_(p.max_current_a) {}
  constexpr S step(S r, S v) noexcept {
    ++steps;
    saw_nan = saw_nan || !ehvalve::is_finite(v) || !ehvalve::is_finite(r);
    predicted_ = measured_position_m(v);
    return S(1);
  }
  constexpr S coast(S r) noexcept {
    ++coasts;
    filtered_ = r;
    return S(1.25);
  }
  constexpr void reset_bumpless(S r, S v, S) noexcept {
    filtered_ = r;
    predicted_ = measured_position_m(v);
  }
  [[nodiscard]] constexpr S measured_position_m(S v) const noexcept {
    return v;
  }  // K_s = 1, b_0 = 0
  [[nodiscard]] constexpr S predicted_position_m() const noexcept { return predicted_; }
  [[nodiscard]] constexpr S filtered_reference_m() const noexcept { return filtered_; }
  [[nodiscard]] constexpr S max_current_a() const noexcept { return max_; }
  [[nodiscard]] constexpr S tick_s() const noexcept { return S(100e-6); }
  S max_;
  S predicted_ = S(0), filtered_ = S(0);
  int steps = 0, coasts = 0;
  bool saw_nan = false;
};
}  // namespace

static_assert(ehvalve::PredictiveControl<ehvalve::DigitalController<float>, float>);
static_assert(
    ehvalve::PredictiveControl<
        ehvalve::PositionController<double, 6, ehvalve::NoDeadBandCompensation<double>>, double>);
static_assert(ehvalve::PredictiveControl<CountingController<float>, float>);
static_assert(
    !ehvalve::PredictiveControl<ehvalve::Pidd2Law<float>, float>);  // no input stage, no model
// The drift monitor watches a controller that reports its integral current; one without (the
// user's own above) is supervised without it.
static_assert(ehvalve::IntegralCurrentControl<ehvalve::DigitalController<float>, float>);
static_assert(!ehvalve::IntegralCurrentControl<CountingController<float>, float>);

TEMPLATE_TEST_CASE(
    "over any controller of the concept: an invalid reading is coasted over by coast(), never a "
    "NaN",
    "[supervisor]", float, double) {
  using S = TestType;
  using C = CountingController<S>;
  SupervisorParams<S> sp;
  sp.monitor_deviation = false;
  Supervisor<S, C> s(sp, typename C::Params{});
  REQUIRE(s.validation().ok());
  s.reset_bumpless(S(0), S(0), S(1));
  REQUIRE(identical(s.step(S(0), S(1e-4)), S(1)));
  for (unsigned k = 0; k < sp.coast_ticks; ++k)
    REQUIRE(identical(s.step(S(0), not_a_number<S>), S(1.25)));
  REQUIRE(s.controller().coasts == static_cast<int>(sp.coast_ticks));
  REQUIRE(s.controller().steps == 1);
  REQUIRE(!s.controller().saw_nan);
  REQUIRE(identical(s.step(S(0), not_a_number<S>), sp.fail_safe_current_a));
  REQUIRE(s.fault() == Fault::sensor_not_finite);
}

TEMPLATE_TEST_CASE(
    "a reading that freezes is distrusted within freeze_ticks, coasted over, and trusted again "
    "after it moves",
    "[supervisor]", float, double) {
  using S = TestType;
  SupervisorParams<S> sp;
  Supervisor<S> s(sp, design<S>());
  NoisyReading<S> reading;
  s.reset_bumpless(S(0), volts(S(0)), S(1.5));
  for (int k = 0; k < 2000; ++k) (void)s.step(S(0), reading(0));  // the noise learnt
  REQUIRE(s.innovation().noise_variance_m2() == Approx(0.25e-12).epsilon(0.15));
  const S frozen = reading(0);
  SECTION("a 10 ms freeze: distrusted at the 4th frozen tick, ridden through, no fault") {
    (void)s.step(S(0), frozen);  // the first reading of the value: nothing to compare yet
    for (unsigned k = 1; k <= 100; ++k) {
      (void)s.step(S(0), frozen);
      REQUIRE(s.distrusted() == (k >= sp.innovation.freeze_ticks));
      REQUIRE(s.state() == DeviceState::active);
    }
    for (unsigned k = 1; k <= sp.resume_ticks; ++k) {
      (void)s.step(S(0), reading(0));
      REQUIRE(s.distrusted() == (k < sp.resume_ticks));
    }
    REQUIRE(s.fault() == Fault::none);
  }
  SECTION(
      "a lasting freeze: sensor_frozen after distrust_ticks coasted ticks, the fail-safe current") {
    int ticks = 0;
    while (s.state() == DeviceState::active && ticks < 1000) {
      (void)s.step(S(0), frozen);
      ++ticks;
    }
    REQUIRE(s.fault() == Fault::sensor_frozen);
    REQUIRE(ticks == static_cast<int>(sp.innovation.freeze_ticks + sp.distrust_ticks) + 1);
    REQUIRE(identical(s.output_a(), sp.fail_safe_current_a));
  }
  SECTION("a jump of the reading: inconsistent at once, and it stays so: sensor_inconsistent") {
    int ticks = 0;
    while (s.state() == DeviceState::active && ticks < 1000) {
      (void)s.step(S(0), reading(100e-6));
      REQUIRE((s.distrusted() || s.state() == DeviceState::fault));
      ++ticks;
    }
    REQUIRE(s.fault() == Fault::sensor_inconsistent);
    REQUIRE(ticks == static_cast<int>(sp.distrust_ticks) + 1);
  }
  SECTION("a jump that comes back within the threshold is trusted again after resume_ticks") {
    (void)s.step(S(0), reading(100e-6));
    REQUIRE(s.innovation_status() == ehvalve::InnovationStatus::inconsistent);
    for (unsigned k = 1; k <= 10; ++k) (void)s.step(S(0), reading(0));
    REQUIRE(!s.distrusted());
    REQUIRE(s.fault() == Fault::none);
  }
}

TEMPLATE_TEST_CASE(
    "a reference outside the stroke is clamped and reported; a NaN one holds the last",
    "[supervisor]", float, double) {
  using S = TestType;
  const SupervisorParams<S> sp;
  Supervisor<S> s(sp, design<S>());
  Supervisor<S> at_stop(sp, design<S>());
  s.reset_bumpless(S(0), volts(S(0)), S(1.5));
  at_stop.reset_bumpless(S(0), volts(S(0)), S(1.5));
  REQUIRE(identical(s.step(S(5e-3), volts(S(0))), at_stop.step(sp.max_position_m, volts(S(0)))));
  REQUIRE(s.reference_status() == ehvalve::ReferenceStatus::clamped);
  REQUIRE(at_stop.reference_status() == ehvalve::ReferenceStatus::ok);
  REQUIRE(identical(s.step(not_a_number<S>, volts(S(0))),
                    at_stop.step(sp.max_position_m, volts(S(0)))));
  REQUIRE(s.reference_status() == ehvalve::ReferenceStatus::not_finite);
  (void)s.step(S(-1), volts(S(0)));
  REQUIRE(s.reference_status() == ehvalve::ReferenceStatus::clamped);
}

TEMPLATE_TEST_CASE("invalid parameters: validate() names the field and the device stays in fault",
                   "[supervisor]", float, double) {
  using S = TestType;
  using P = SupervisorParams<S>;
  auto field = [](auto edit) {
    P p;
    edit(p);
    return std::string(Supervisor<S>::validate(p, design<S>()).field);
  };
  REQUIRE(field([](P& p) { p.fail_safe_current_a = S(4); }) ==
          "fail_safe_current_a");  // above I_max
  REQUIRE(field([](P& p) { p.fail_safe_current_a = S(-1); }) == "fail_safe_current_a");
  REQUIRE(field([](P& p) { p.max_position_m = p.min_position_m; }) == "min_position_m");
  REQUIRE(field([](P& p) { p.deviation.trip_delay_s = S(-1); }) == "trip_delay_s");
  REQUIRE(field([](P& p) { p.measurement.stuck_current_a = not_a_number<S>; }) ==
          "stuck_current_a");
  REQUIRE(field([](P& p) { p.coast_ticks = 1000000; }) == "coast_ticks");
  REQUIRE(field([](P& p) { p.resume_ticks = 0; }) == "resume_ticks");
  REQUIRE(field([](P& p) { p.innovation.window_ticks = 0; }) == "window_ticks");
  REQUIRE(field([](P& p) { p.drift.window_s = S(0); }) == "window_s");
  REQUIRE(field([](P& p) { p.drift.min_rate_a_per_s = not_a_number<S>; }) == "min_rate_a_per_s");
  auto bad_design = design<S>();
  bad_design.predictor.beta = S(3);
  REQUIRE(std::string(Supervisor<S>::validate(P{}, bad_design).field) == "beta");
  // The deviation monitor counts in the controller's one tick: a 20 ms tick makes its 5 ms
  // following span zero ticks, which it rejects.
  auto slow_design = design<S>();
  slow_design.tick_s = S(20e-3);
  slow_design.reference.natural_frequency_hz = S(20);
  REQUIRE(slow_design.validate());
  REQUIRE(std::string(Supervisor<S>::validate(P{}, slow_design).field) == "following_span_s");

  P p;
  p.fail_safe_current_a = S(7);
  Supervisor<S> s(p, design<S>());
  REQUIRE(s.state() == DeviceState::fault);
  REQUIRE(s.fault() == Fault::invalid_parameters);
  REQUIRE(!s.clear_fault());
  s.reset_bumpless(S(0), volts(S(0)), S(1.5));
  REQUIRE(s.state() == DeviceState::fault);
  // Invalid parameters are not trusted for the fail-safe value either: 0 A, the spring's rest.
  REQUIRE(identical(s.step(S(0), volts(S(0))), S(0)));
  REQUIRE(identical(s.output_a(), S(0)));
}

TEMPLATE_TEST_CASE(
    "random inputs with NaN and inf, random commands: I_ref in [0, I_max], zero heap",
    "[supervisor]", float, double) {
  using S = TestType;
  const auto& params = design<S>();
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  std::uniform_int_distribution<int> pick(0, 99);
  const S specials[] = {not_a_number<S>,
                        std::numeric_limits<S>::infinity(),
                        -std::numeric_limits<S>::infinity(),
                        std::numeric_limits<S>::max(),
                        -std::numeric_limits<S>::max(),
                        S(10),
                        S(-10)};
  int states[5] = {};
  const std::size_t allocations = ehvalve::test::allocations_during([&] {
    Supervisor<S> s(SupervisorParams<S>{}, params);
    for (int k = 0; k < 200000; ++k) {
      const int c = pick(rng);
      if (c == 0) (void)s.enable();
      if (c == 1) (void)s.hold();
      if (c == 2 && pick(rng) < 20) (void)s.disable();
      if (c == 3) (void)s.clear_fault();
      states[static_cast<int>(s.state())] += 1;  // init only lasts from clear_fault() to the tick
      const S r = pick(rng) < 3 ? specials[pick(rng) % 7] : static_cast<S>(3e-3 * u(rng));
      const S v = pick(rng) < 3 ? specials[pick(rng) % 7]
                                : static_cast<S>(2 + 6 * u(rng));  // inside the range
      const S i = s.step(r, v);
      REQUIRE(i >= S(0));
      REQUIRE(i <= params.law.max_current_a);
    }
  });
  REQUIRE(allocations == 0);
  for (const int n : states) REQUIRE(n > 0);  // every state visited
}

namespace {
// CountingController whose filtered reference is the reference itself (a design without a
// pre-filter): what the deviation monitor compares the reading with.
template <class S>
struct UnfilteredController : CountingController<S> {
  using CountingController<S>::CountingController;
  constexpr S step(S r, S v) noexcept {
    this->filtered_ = r;
    return CountingController<S>::step(r, v);
  }
};
}  // namespace

static_assert(ehvalve::PredictiveControl<UnfilteredController<double>, double>);

// Over any controller of the concept: a reading that follows the 5 % sine 1.5 ms late gives no
// warning and ĝ ≈ 1; held (with its noise) it is the spool warning within M + N·ln 2 = 189 ticks,
// the reading still trusted and nothing latched; following again, the warning clears.
TEMPLATE_TEST_CASE("the spool warning: a held spool is warned of, not latched, and cleared",
                   "[supervisor]", float, double) {
  using S = TestType;
  using C = UnfilteredController<S>;
  ehvalve::Supervisor<S, C> s(SupervisorParams<S>{}, typename C::Params{});
  REQUIRE(s.validation().ok());
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0, 0.5e-6);
  const auto r_at = [](int k) {
    return 62.5e-6 * std::sin(2 * 3.14159265358979 * 10 * 1e-4 * double(k));
  };
  s.reset_bumpless(S(0), S(0), S(1));
  int k = 0;
  for (; k < 3000; ++k) {
    (void)s.step(static_cast<S>(r_at(k)), static_cast<S>(r_at(k - 15) + noise(rng)));
    if (k >= 500) REQUIRE(!s.spool_warning());
  }
  REQUIRE(s.deviation().following_judged());
  REQUIRE(double(s.deviation().following_gain()) == Approx(1.0).margin(0.15));
  const double held = r_at(k - 15);
  int warned = -1;
  for (int j = 0; j < 1000; ++j, ++k) {
    (void)s.step(static_cast<S>(r_at(k)), static_cast<S>(held + noise(rng)));
    if (warned < 0 && s.spool_warning()) warned = j;
    REQUIRE(!s.distrusted());
  }
  INFO("warned after " << warned << " ticks");
  REQUIRE(warned >= 50);
  REQUIRE(warned <= 189);
  REQUIRE(s.state() == DeviceState::active);
  REQUIRE(s.fault() == Fault::none);
  int cleared = -1;
  for (int j = 0; j < 1000; ++j, ++k) {
    (void)s.step(static_cast<S>(r_at(k)), static_cast<S>(r_at(k - 15) + noise(rng)));
    if (cleared < 0 && !s.spool_warning()) cleared = j;
  }
  REQUIRE(cleared >= 0);
  REQUIRE(cleared <= 400);
  REQUIRE(!s.spool_warning());
}

// A reading that creeps at 0.1 mm/s with no plant behind it, the reference at rest: the error
// grows, the law's integral ramps and the drift monitor latches sensor_drift (a sensor fault)
// before the deviation monitor's 250 µm window is reached; with monitor_drift off the deviation
// monitor latches instead, later. The CountingController (no integral) never latches it.
TEMPLATE_TEST_CASE("a creeping reading latches sensor_drift before any deviation", "[supervisor]",
                   float, double) {
  using S = TestType;
  const auto creep = [](auto& s, int max_ticks) {
    NoisyReading<S> reading;
    s.reset_bumpless(S(0), volts(S(0)), S(1.5));
    int ticks = 0;
    while (s.state() == DeviceState::active && ticks < max_ticks) {
      (void)s.step(S(0), reading(0.1e-3 * 1e-4 * ticks));
      ++ticks;
    }
    return ticks;
  };
  Supervisor<S> s(SupervisorParams<S>{}, design<S>());
  const int ticks = creep(s, 40000);
  INFO("latched after " << ticks << " ticks");
  REQUIRE(s.fault() == Fault::sensor_drift);
  REQUIRE(ticks >= 5000);   // five windows at least
  REQUIRE(ticks <= 10000);  // the reading 100 µm off: inside every deviation window
  REQUIRE(s.drift().tripped());
  SupervisorParams<S> off;
  off.monitor_drift = false;
  Supervisor<S> t(off, design<S>());
  const int later = creep(t, 40000);
  REQUIRE(t.fault() != Fault::sensor_drift);
  REQUIRE(later > ticks);
  REQUIRE(std::string(ehvalve::to_string(Fault::sensor_drift)) == "sensor_drift");
}
