#include <cmath>
#include <limits>
#include <string>

#include <catch2/catch.hpp>

#include <ehvalve/control/deviation_monitor.hpp>

#include "support/allocation_counter.hpp"

using ehvalve::DeviationMonitor;
using ehvalve::DeviationMonitorParams;

TEMPLATE_TEST_CASE("defaults: ±3 % of X_max for 30 ms against the reference 1.5 ms late",
                   "[deviation_monitor]", float, double) {
  using S = TestType;
  const DeviationMonitorParams<S> p;
  REQUIRE(p.validate().ok());
  REQUIRE(p.window_m == Approx(37.5e-6));
  REQUIRE(p.trip_ticks() == 300U);
  REQUIRE(p.reference_delay_ticks() == 15U);
}

// The persistence statistic alone (the mean square off) in the next three cases.
template <class S>
DeviationMonitorParams<S> persistence_only() {
  DeviationMonitorParams<S> p;
  p.mean_square_s = S(0);
  return p;
}

TEMPLATE_TEST_CASE("a deviation outside the window trips after exactly trip_ticks ticks",
                   "[deviation_monitor]", float, double) {
  using S = TestType;
  const DeviationMonitorParams<S> p = persistence_only<S>();
  DeviationMonitor<S> m(p);
  m.reset(S(0));
  REQUIRE(!m.update(S(0), S(0)));  // inside once: armed
  REQUIRE(m.armed());
  unsigned first = 0;
  for (unsigned k = 1; k <= 400 && first == 0; ++k)
    if (m.update(S(0), S(40e-6))) first = k;
  REQUIRE(first == p.trip_ticks());
  REQUIRE(m.tripped());
  REQUIRE(m.update(S(0), S(0)));  // latched until reset
  m.reset(S(0));
  REQUIRE(!m.tripped());
}

TEMPLATE_TEST_CASE(
    "after reset, a deviation that never enters the window trips settle + trip ticks later",
    "[deviation_monitor]", float, double) {
  using S = TestType;
  const DeviationMonitorParams<S> p = persistence_only<S>();
  DeviationMonitor<S> m(p);
  m.reset(S(0));
  unsigned first = 0;
  for (unsigned k = 1; k <= 2000 && first == 0; ++k)
    if (m.update(S(0), S(-2.5e-3))) first = k;              // the spool left on its rest stop
  REQUIRE(first == p.settle_ticks() + p.trip_ticks() - 1);  // the arming tick counts as outside
}

TEMPLATE_TEST_CASE("one tick back inside the window restarts the count", "[deviation_monitor]",
                   float, double) {
  using S = TestType;
  DeviationMonitor<S> m(persistence_only<S>());
  m.reset(S(0));
  for (unsigned k = 0; k < 3000; ++k) REQUIRE(!m.update(S(0), k % 299 == 0 ? S(0) : S(-1e-4)));
  REQUIRE(m.trip() == ehvalve::DeviationTrip::none);
}

// m_k = d²·(1 - (1 - g)^k) for a constant d from m = 0 (g = 1/mean_square_ticks): it first exceeds
// w² at k = ceil(ln(1 - w²/d²) / ln(1 - g)), where the persistence count still runs.
TEMPLATE_TEST_CASE(
    "the mean square trips at the tick the exponential average predicts, even where the count "
    "restarts",
    "[deviation_monitor]", float, double) {
  using S = TestType;
  const DeviationMonitorParams<S> p;
  REQUIRE(p.mean_square_ticks() == 200U);
  REQUIRE(p.following_window_m == Approx(100e-6));
  const double d = 150e-6, w = double(p.following_window_m), g = 1.0 / 200;
  const auto expected =
      static_cast<unsigned>(std::ceil(std::log(1 - w * w / (d * d)) / std::log(1 - g)));
  DeviationMonitor<S> m(p);
  m.reset(S(0));
  REQUIRE(!m.update(S(0), S(0)));  // armed
  unsigned first = 0;
  for (unsigned k = 1; k <= 1000 && first == 0; ++k)
    if (m.update(S(0), k % 150 == 0 ? S(0) : S(d))) first = k;  // back inside now and then
  // One tick inside (k = 150) pulls m down by g·m: at most one tick later than the constant case.
  REQUIRE(first >= expected);
  REQUIRE(first <= expected + 1);
  REQUIRE(m.trip() == ehvalve::DeviationTrip::mean_square);
  REQUIRE(m.mean_square_m2() > p.following_window_m * p.following_window_m);
  REQUIRE(m.outside_ticks() < p.trip_ticks());  // the persistence statistic had not tripped
}

TEMPLATE_TEST_CASE(
    "a deviation inside the following window never trips the mean square; skip() keeps the delay "
    "line",
    "[deviation_monitor]", float, double) {
  using S = TestType;
  DeviationMonitorParams<S> p;
  p.window_m = S(1);  // the persistence statistic out of the way
  DeviationMonitor<S> m(p);
  m.reset(S(0));
  for (unsigned k = 0; k < 5000; ++k)
    REQUIRE(!m.update(S(0), S(99e-6) * (k % 2 == 0 ? S(1) : S(-1))));
  REQUIRE(m.mean_square_m2() <= S(99e-6) * S(99e-6) * S(1.0001));
  // A ramp skipped for 50 ticks, then judged: the delayed reference is the ramp's, not a stale one.
  const S slope = S(1e-7);
  const auto d = static_cast<int>(p.reference_delay_ticks());
  DeviationMonitor<S> n(p);
  n.reset(S(0));
  for (int k = 0; k < 200; ++k) {
    const S r = slope * static_cast<S>(k);
    const S y = k >= d ? slope * static_cast<S>(k - d) : S(0);
    if (k >= 100 && k < 150)
      n.skip(r);
    else
      (void)n.update(r, y);
    if (k >= 150) REQUIRE(std::abs(n.deviation_m()) <= S(1e-9));
  }
}

TEMPLATE_TEST_CASE("the measurement is compared with the reference as delayed by the loop",
                   "[deviation_monitor]", float, double) {
  using S = TestType;
  const DeviationMonitorParams<S> p;
  DeviationMonitor<S> m(p);
  m.reset(S(0));
  // A ramp followed with exactly the reference delay: zero deviation, although r - y is 105 µm.
  const S slope = S(35e-3) * p.tick_s;  // 35 mm/s: a 70 % triangle at 10 Hz
  const auto d = static_cast<int>(p.reference_delay_ticks());
  for (int k = 0; k < 1000; ++k) {
    const S r = slope * static_cast<S>(k);
    const S y = k >= d ? slope * static_cast<S>(k - d) : S(0);
    REQUIRE(!m.update(r, y));
    REQUIRE(std::abs(m.deviation_m()) <= S(1e-9));
  }
}

TEMPLATE_TEST_CASE("a NaN deviation counts as outside; validate() names the bad field",
                   "[deviation_monitor]", float, double) {
  using S = TestType;
  DeviationMonitorParams<S> p;
  p.trip_delay_s = S(0);  // trips on the first tick outside
  p.settle_s = S(0);      // armed at once
  DeviationMonitor<S> m(p);
  m.reset(S(0));
  REQUIRE(!m.update(S(0), S(0)));
  REQUIRE(m.update(S(0), std::numeric_limits<S>::quiet_NaN()));
  using P = DeviationMonitorParams<S>;
  auto field = [](auto edit) {
    P q;
    edit(q);
    return std::string(DeviationMonitor<S>::validate(q).field);
  };
  REQUIRE(field([](P& q) { q.window_m = S(0); }) == "window_m");
  REQUIRE(field([](P& q) { q.tick_s = std::numeric_limits<S>::infinity(); }) == "tick_s");
  REQUIRE(field([](P& q) { q.trip_delay_s = S(-1); }) == "trip_delay_s");
  REQUIRE(field([](P& q) { q.reference_delay_s = S(0.1); }) == "reference_delay_s");  // > 128 ticks
  REQUIRE(field([](P& q) { q.settle_s = S(-1); }) == "settle_s");
  REQUIRE(field([](P& q) { q.mean_square_s = S(-1); }) == "mean_square_s");
  REQUIRE(field([](P& q) { q.following_window_m = S(0); }) == "following_window_m");
  REQUIRE(ehvalve::test::allocations_during([] {
            DeviationMonitor<S> n(DeviationMonitorParams<S>{});
            n.reset(S(0));
            for (int k = 0; k < 1000; ++k) (void)n.update(S(1e-6) * static_cast<S>(k), S(0));
          }) == 0);
}
