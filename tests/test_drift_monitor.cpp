#include <cmath>
#include <cstdint>
#include <limits>
#include <string>

#include <catch2/catch.hpp>

#include <ehvalve/control/drift_monitor.hpp>

#include "support/allocation_counter.hpp"

using ehvalve::DriftMonitor;
using ehvalve::DriftMonitorParams;

namespace {
template <class S>
constexpr S tick_s = S(100e-6);  // the supervised controller's T

// Feeds i(k) for k = 0..ticks-1; returns the 1-based update at which it tripped (0: never).
template <class S, class F, class R = S (*)(long)>
long first_trip(
    DriftMonitor<S>& m, long ticks, F current_a, R reference_m = [](long) { return S(0.2e-3); }) {
  for (long k = 0; k < ticks; ++k)
    if (m.update(current_a(k), reference_m(k))) return k + 1;
  return 0;
}
}  // namespace

TEMPLATE_TEST_CASE("defaults: 0.1 s windows, 40 mA/s, four changes of one sign", "[drift_monitor]",
                   float, double) {
  using S = TestType;
  const DriftMonitorParams<S> p;
  REQUIRE(p.validate(tick_s<S>).ok());
  const DriftMonitor<S> m(p, tick_s<S>);
  REQUIRE(m.min_change_a() == Approx(4e-3));
  REQUIRE(!m.tripped());
}

// A ramp from the first tick: the means of windows 1..5 differ by rate·W each, so the fourth
// same-sign change, at the end of window 5, trips; not one tick before.
TEMPLATE_TEST_CASE("a ramp above the rate trips at the end of the fifth window, of either sign",
                   "[drift_monitor]", float, double) {
  using S = TestType;
  const long n = 1000;
  for (const double rate : {0.085, -0.085, 0.85, -1.0}) {
    DriftMonitor<S> m(DriftMonitorParams<S>{}, tick_s<S>);
    const long at = first_trip(m, 20 * n, [&](long k) {
      return static_cast<S>(0.4 + rate * 1e-4 * static_cast<double>(k));
    });
    INFO("rate " << rate);
    REQUIRE(at == 5 * n);
    REQUIRE(m.tripped());
    REQUIRE(m.run_windows() == 4U);
    REQUIRE(std::abs(m.last_change_a()) == Approx(std::abs(rate) * 0.1).epsilon(1e-3));
    REQUIRE(m.update(S(0), S(0)));  // stays tripped
    m.reset();
    REQUIRE(!m.tripped());
    REQUIRE(m.completed_windows() == 0U);
  }
}

TEMPLATE_TEST_CASE("a ramp just below the rate never trips; just above it does", "[drift_monitor]",
                   float, double) {
  using S = TestType;
  DriftMonitor<S> below(DriftMonitorParams<S>{}, tick_s<S>);
  REQUIRE(first_trip(below, 100 * 1000, [](long k) {
            return static_cast<S>(0.036 * 1e-4 * static_cast<double>(k));
          }) == 0);
  REQUIRE(below.completed_windows() == 100U);
  DriftMonitor<S> above(DriftMonitorParams<S>{}, tick_s<S>);
  REQUIRE(first_trip(above, 100 * 1000, [](long k) {
            return static_cast<S>(0.044 * 1e-4 * static_cast<double>(k));
          }) == 5 * 1000);
}

// A step of any size, at any phase of a window, gives at most two same-sign changes (the window
// it falls in, and the next): it never trips. A 10 Hz oscillation of 0.5 A leaves the means
// constant.
TEMPLATE_TEST_CASE("steps and a periodic current never trip", "[drift_monitor]", float, double) {
  using S = TestType;
  for (const long phase : {0L, 1L, 700L, 1250L, 2499L})
    for (const double step : {0.05, -0.3, 2.0}) {
      DriftMonitor<S> m(DriftMonitorParams<S>{}, tick_s<S>);
      const long onset = 5 * 1000 + phase;
      INFO("step " << step << " at " << onset);
      REQUIRE(first_trip(m, 40 * 1000, [&](long k) {
                return static_cast<S>(k >= onset ? 0.3 + step : 0.3);
              }) == 0);
    }
  DriftMonitor<S> m(DriftMonitorParams<S>{}, tick_s<S>);
  REQUIRE(first_trip(m, 40 * 1000, [](long k) {
            return static_cast<S>(
                0.3 + 0.5 * std::sin(2 * 3.14159265358979 * 10 * 1e-4 * static_cast<double>(k)));
          }) == 0);
  REQUIRE(std::abs(m.last_change_a()) < S(1e-4));
}

// A change of sign restarts the count; a non-finite current is skipped (the window waits for a
// finite one).
TEMPLATE_TEST_CASE("a reversal restarts the count; NaN is skipped", "[drift_monitor]", float,
                   double) {
  using S = TestType;
  DriftMonitor<S> m(DriftMonitorParams<S>{}, tick_s<S>);
  // A triangle of 0.1 A/s, rising for four windows, falling for four: three same-sign changes
  // each way, the windows at the turns equal; never four in a row.
  const auto zigzag = [](long k) {
    const long p = k % 8000;
    return static_cast<S>(0.1 * 1e-4 * static_cast<double>(p < 4000 ? p : 8000 - p));
  };
  REQUIRE(first_trip(m, 60 * 1000, zigzag) == 0);
  DriftMonitor<S> n(DriftMonitorParams<S>{}, tick_s<S>);
  const S nan = std::numeric_limits<S>::quiet_NaN();
  for (int k = 0; k < 5000; ++k) REQUIRE(!n.update(nan, S(0)));
  for (int k = 0; k < 5000; ++k) REQUIRE(!n.update(S(1), nan));
  REQUIRE(n.completed_windows() == 0U);
  REQUIRE(first_trip(n, 20 * 1000, [](long k) {
            return static_cast<S>(0.2 * 1e-4 * static_cast<double>(k));
          }) == 5 * 1000);
}

// The same ramp of the integral judged only where r_x's window mean stands still: a periodic r_x
// of 1 mm at 10 Hz (whole periods per window) leaves it judged; a reference ramping at 0.12 mm/s
// (above max_reference_rate_m_per_s) is never judged; at 0.08 mm/s it is.
TEMPLATE_TEST_CASE("a change is judged only while the reference's window mean stands still",
                   "[drift_monitor]", float, double) {
  using S = TestType;
  const auto ramp = [](long k) { return static_cast<S>(0.085e-4 * static_cast<double>(k)); };
  DriftMonitor<S> periodic(DriftMonitorParams<S>{}, tick_s<S>);
  REQUIRE(first_trip(periodic, 20 * 1000, ramp, [](long k) {
            return static_cast<S>(
                1e-3 * std::sin(2 * 3.14159265358979 * 10 * 1e-4 * static_cast<double>(k)));
          }) == 5 * 1000);
  DriftMonitor<S> moving(DriftMonitorParams<S>{}, tick_s<S>);
  REQUIRE(first_trip(moving, 40 * 1000, ramp, [](long k) {
            return static_cast<S>(0.12e-3 * 1e-4 * static_cast<double>(k));
          }) == 0);
  REQUIRE(!moving.judged());
  DriftMonitor<S> slow(DriftMonitorParams<S>{}, tick_s<S>);
  REQUIRE(first_trip(slow, 40 * 1000, ramp, [](long k) {
            return static_cast<S>(0.08e-3 * 1e-4 * static_cast<double>(k));
          }) == 5 * 1000);
}

TEMPLATE_TEST_CASE("validate() names the bad field; no allocation", "[drift_monitor]", float,
                   double) {
  using S = TestType;
  using P = DriftMonitorParams<S>;
  auto field = [](auto edit, S tick = tick_s<S>) {
    P q;
    edit(q);
    return std::string(q.validate(tick).field ? q.validate(tick).field : "");
  };
  const S nan = std::numeric_limits<S>::quiet_NaN();
  REQUIRE(field([](P&) {}).empty());
  REQUIRE(field([](P&) {}, nan) == "tick_s");
  REQUIRE(field([](P&) {}, S(0)) == "tick_s");
  REQUIRE(field([&](P& q) { q.window_s = nan; }) == "window_s");
  REQUIRE(field([](P& q) { q.window_s = S(50e-6); }) == "window_s");  // below one tick
  REQUIRE(field([](P& q) { q.window_s = S(101); }) == "window_s");    // above 10⁶ ticks
  REQUIRE(field([&](P& q) { q.min_rate_a_per_s = nan; }) == "min_rate_a_per_s");
  REQUIRE(field([](P& q) { q.min_rate_a_per_s = S(0); }) == "min_rate_a_per_s");
  REQUIRE(field([](P& q) { q.windows = 0; }) == "windows");
  REQUIRE(field([](P& q) { q.windows = 1001; }) == "windows");
  REQUIRE(field([&](P& q) { q.max_reference_rate_m_per_s = nan; }) == "max_reference_rate_m_per_s");
  REQUIRE(field([](P& q) { q.max_reference_rate_m_per_s = S(-1e-3); }) ==
          "max_reference_rate_m_per_s");
  // The longest window, 10⁶ ticks, is counted as such (not as one tick).
  P longest;
  longest.window_s = S(100);
  REQUIRE(longest.validate(tick_s<S>).ok());
  REQUIRE(DriftMonitor<S>(longest, tick_s<S>).min_change_a() == Approx(0.04 * 100).epsilon(1e-3));
  REQUIRE(ehvalve::test::allocations_during([] {
            DriftMonitor<S> m(DriftMonitorParams<S>{}, tick_s<S>);
            for (int k = 0; k < 20000; ++k) (void)m.update(S(1e-5) * static_cast<S>(k), S(0));
            m.reset();
          }) == 0);
}
