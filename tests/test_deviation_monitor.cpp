#include <cmath>
#include <limits>
#include <string>

#include <catch2/catch.hpp>

#include <ehvalve/control/deviation_monitor.hpp>

#include "support/allocation_counter.hpp"

using ehvalve::DeviationMonitor;
using ehvalve::DeviationMonitorParams;

namespace {
template <class S>
constexpr S tick_s = S(100e-6);  // the supervised controller's T
}  // namespace

TEMPLATE_TEST_CASE("defaults: ±20 % of X_max for 30 ms against the reference 1.5 ms late",
                   "[deviation_monitor]", float, double) {
  using S = TestType;
  const DeviationMonitorParams<S> p;
  REQUIRE(p.validate(tick_s<S>).ok());
  REQUIRE(p.window_m == Approx(250e-6));
  REQUIRE(p.following_window_m == Approx(200e-6));
  REQUIRE(p.step_settle_ticks(tick_s<S>) == 300U);
  REQUIRE(p.following_span_ticks(tick_s<S>) == 50U);
  REQUIRE(p.following_ticks(tick_s<S>) == 200U);
  REQUIRE(p.trip_ticks(tick_s<S>) == 300U);
  REQUIRE(p.reference_delay_ticks(tick_s<S>) == 15U);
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
  DeviationMonitor<S> m(p, tick_s<S>);
  m.reset(S(0));
  REQUIRE(!m.update(S(0), S(0)));  // inside once: armed
  REQUIRE(m.armed());
  unsigned first = 0;
  for (unsigned k = 1; k <= 400 && first == 0; ++k)
    if (m.update(S(0), S(260e-6))) first = k;
  REQUIRE(first == p.trip_ticks(tick_s<S>));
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
  DeviationMonitor<S> m(p, tick_s<S>);
  m.reset(S(0));
  unsigned first = 0;
  for (unsigned k = 1; k <= 2000 && first == 0; ++k)
    if (m.update(S(0), S(-2.5e-3))) first = k;  // the spool left on its rest stop
  REQUIRE(first == p.settle_ticks(tick_s<S>) + p.trip_ticks(tick_s<S>) -
                       1);  // the arming tick counts as outside
}

TEMPLATE_TEST_CASE("one tick back inside the window restarts the count", "[deviation_monitor]",
                   float, double) {
  using S = TestType;
  DeviationMonitor<S> m(persistence_only<S>(), tick_s<S>);
  m.reset(S(0));
  for (unsigned k = 0; k < 3000; ++k) REQUIRE(!m.update(S(0), k % 299 == 0 ? S(0) : S(-3e-4)));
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
  REQUIRE(p.mean_square_ticks(tick_s<S>) == 200U);
  REQUIRE(p.following_window_m == Approx(200e-6));
  const double d = 300e-6, w = double(p.following_window_m), g = 1.0 / 200;
  const auto expected =
      static_cast<unsigned>(std::ceil(std::log(1 - w * w / (d * d)) / std::log(1 - g)));
  DeviationMonitor<S> m(p, tick_s<S>);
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
  REQUIRE(m.outside_ticks() <
          p.trip_ticks(tick_s<S>));  // the persistence statistic had not tripped
}

TEMPLATE_TEST_CASE(
    "a deviation inside the following window never trips the mean square; skip() keeps the delay "
    "line",
    "[deviation_monitor]", float, double) {
  using S = TestType;
  DeviationMonitorParams<S> p;
  p.window_m = S(1);  // the persistence statistic out of the way
  DeviationMonitor<S> m(p, tick_s<S>);
  m.reset(S(0));
  for (unsigned k = 0; k < 5000; ++k)
    REQUIRE(!m.update(S(0), S(199e-6) * (k % 2 == 0 ? S(1) : S(-1))));
  REQUIRE(m.mean_square_m2() <= S(199e-6) * S(199e-6) * S(1.0001));
  // A ramp skipped for 50 ticks, then judged: the delayed reference is the ramp's, not a stale one.
  const S slope = S(1e-7);
  const auto d = static_cast<int>(p.reference_delay_ticks(tick_s<S>));
  DeviationMonitor<S> n(p, tick_s<S>);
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
  DeviationMonitor<S> m(p, tick_s<S>);
  m.reset(S(0));
  // A ramp followed with exactly the reference delay: zero deviation, although r - y is 105 µm.
  const S slope = S(35e-3) * tick_s<S>;  // 35 mm/s: a 70 % triangle at 10 Hz
  const auto d = static_cast<int>(p.reference_delay_ticks(tick_s<S>));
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
  DeviationMonitor<S> m(p, tick_s<S>);
  m.reset(S(0));
  REQUIRE(!m.update(S(0), S(0)));
  REQUIRE(m.update(S(0), std::numeric_limits<S>::quiet_NaN()));
  using P = DeviationMonitorParams<S>;
  auto field = [](auto edit, S tick = tick_s<S>) {
    P q;
    edit(q);
    return std::string(DeviationMonitor<S>::validate(q, tick).field);
  };
  REQUIRE(field([](P& q) { q.window_m = S(0); }) == "window_m");
  REQUIRE(field([](P&) {}, std::numeric_limits<S>::infinity()) == "tick_s");
  REQUIRE(field([](P&) {}, S(0)) == "tick_s");
  REQUIRE(field([](P& q) { q.trip_delay_s = S(-1); }) == "trip_delay_s");
  REQUIRE(field([](P& q) { q.reference_delay_s = S(0.1); }) == "reference_delay_s");  // > 128 ticks
  REQUIRE(field([](P& q) { q.settle_s = S(-1); }) == "settle_s");
  REQUIRE(field([](P& q) { q.mean_square_s = S(-1); }) == "mean_square_s");
  REQUIRE(field([](P& q) { q.following_window_m = S(0); }) == "following_window_m");
  REQUIRE(field([](P& q) { q.step_allowance = S(-1); }) == "step_allowance");
  REQUIRE(field([](P& q) { q.step_settle_s = std::numeric_limits<S>::quiet_NaN(); }) ==
          "step_settle_s");
  REQUIRE(field([](P& q) { q.following_span_s = S(0); }) == "following_span_s");
  REQUIRE(field([](P& q) { q.following_span_s = S(12e-3); }) == "following_span_s");  // D + M
  REQUIRE(field([](P& q) { q.following_time_s = S(-1); }) == "following_time_s");
  REQUIRE(field([](P& q) { q.following_error = S(0); }) == "following_error");
  REQUIRE(field([](P& q) { q.noise_m = S(0); }) == "noise_m");
  REQUIRE(ehvalve::test::allocations_during([] {
            DeviationMonitor<S> n(DeviationMonitorParams<S>{}, tick_s<S>);
            n.reset(S(0));
            for (int k = 0; k < 1000; ++k) (void)n.update(S(1e-6) * static_cast<S>(k), S(0));
          }) == 0);
}

// A step h of r: E = |r(i) - r(i - D)| = h for the D ticks the step is in the delay line, then
// E decays by (1 - 1/settle) per tick; the allowance a = step_allowance·E widens both windows.
TEMPLATE_TEST_CASE(
    "a reference step widens the windows by the allowance, which decays as predicted",
    "[deviation_monitor]", float, double) {
  using S = TestType;
  const DeviationMonitorParams<S> p;
  DeviationMonitor<S> m(p, tick_s<S>);
  m.reset(S(0));
  const S h = S(1.25e-3);
  const auto d = p.reference_delay_ticks(tick_s<S>);
  const double decay = 1.0 - 1.0 / double(p.step_settle_ticks(tick_s<S>));
  for (unsigned k = 0; k < 20; ++k) REQUIRE(!m.update(S(0), S(0)));
  REQUIRE(!(m.step_allowance_m() > S(0)));
  // An overshoot of 0.4·h 40 % decaying over the settle time, 1 ms after the step: inside.
  for (unsigned k = 0; k < 2000; ++k) {
    const double expected =
        double(p.step_allowance) * double(h) * (k < d ? 1.0 : std::pow(decay, double(k - d + 1)));
    const S y = k < d ? S(0) : h + S(0.4) * h * static_cast<S>(std::pow(decay, double(k - d)));
    REQUIRE(!m.update(h, y));
    REQUIRE(double(m.step_allowance_m()) == Approx(expected).epsilon(1e-3).margin(1e-12));
  }
  // The same overshoot without the allowance trips the mean square (0.5 mm > 0.2 mm RMS).
  DeviationMonitorParams<S> q = p;
  q.step_allowance = S(0);
  DeviationMonitor<S> n(q, tick_s<S>);
  n.reset(S(0));
  bool tripped = false;
  for (unsigned k = 0; k < 2000 && !tripped; ++k)
    tripped =
        n.update(h, k < d ? S(0) : h + S(0.4) * h * static_cast<S>(std::pow(decay, double(k - d))));
  REQUIRE(tripped);
  REQUIRE(n.trip() == ehvalve::DeviationTrip::mean_square);
}

// ĝ = E[Δy·Δr_d]/E[Δr_d²]: y = c·r(i - D) gives exactly c; a held y drops it below 0.5 at most
// M + N·ln 2 ≈ 189 ticks later (the product's average halved), sooner since the first M
// differences Δy = y_held - y(i - M) run against the reference's (measured: 116 ticks); a
// reference at rest is not judged.
TEMPLATE_TEST_CASE("the following gain: c for a scaled spool, a warning for a held one",
                   "[deviation_monitor]", float, double) {
  using S = TestType;
  const DeviationMonitorParams<S> p;
  const auto d = static_cast<int>(p.reference_delay_ticks(tick_s<S>));
  const S amplitude = S(62.5e-6), w = S(2 * 3.14159265358979 * 10) * tick_s<S>;  // 5 % at 10 Hz
  const auto r_at = [&](int k) { return amplitude * std::sin(w * static_cast<S>(k)); };
  const S noise2 = S(0.5e-6) * S(0.5e-6);  // a run-time tick noise of 0.5 µm (measured: 0.42 µm)
  for (const S c : {S(1), S(0.3)}) {
    DeviationMonitor<S> m(p, tick_s<S>);
    m.reset(S(0));
    for (int k = 0; k < 3000; ++k) (void)m.update(r_at(k), k >= d ? c * r_at(k - d) : S(0), noise2);
    REQUIRE(m.following_judged());
    REQUIRE(m.following_gain() == Approx(c).epsilon(0.02));
    REQUIRE(m.not_following() == (c < p.following_gain_min));
  }
  DeviationMonitor<S> m(p, tick_s<S>);
  m.reset(S(0));
  for (int k = 0; k < 3000; ++k) (void)m.update(r_at(k), k >= d ? r_at(k - d) : S(0), noise2);
  REQUIRE(!m.not_following());
  const S held = r_at(3000 - d);
  int first = -1;
  for (int k = 3000; k < 4000 && first < 0; ++k) {
    (void)m.update(r_at(k), held, noise2);
    if (m.not_following()) first = k - 3000;
  }
  INFO("warning after " << first << " ticks");
  REQUIRE(first >= static_cast<int>(p.following_span_ticks(tick_s<S>)));
  REQUIRE(first <= 189);
  REQUIRE(!m.tripped());  // 62.5 µm of motion: inside both windows, a warning only
  // With the datasheet's noise bound (2.8 µm) the 5 % sine is too small to judge.
  DeviationMonitor<S> coarse(p, tick_s<S>);
  coarse.reset(S(0));
  for (int k = 0; k < 3000; ++k) (void)coarse.update(r_at(k), k >= d ? S(0.3) * r_at(k - d) : S(0));
  REQUIRE(!coarse.following_judged());
  REQUIRE(!coarse.not_following());
  // At rest: nothing to judge, ĝ reads 1.
  DeviationMonitor<S> rest(p, tick_s<S>);
  rest.reset(S(1e-4));
  for (int k = 0; k < 1000; ++k) (void)rest.update(S(1e-4), S(1e-4));
  REQUIRE(!rest.following_judged());
  REQUIRE(rest.following_gain() == Approx(1.0));
  REQUIRE(!rest.not_following());
}
