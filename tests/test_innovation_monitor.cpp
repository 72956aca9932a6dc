#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <string>

#include <catch2/catch.hpp>

#include <ehvalve/control/emc_predictor.hpp>
#include <ehvalve/control/innovation_monitor.hpp>
#include <ehvalve/design/gain_design.hpp>

#include "support/allocation_counter.hpp"

using ehvalve::InnovationMonitor;
using ehvalve::InnovationMonitorParams;
using ehvalve::InnovationStatus;

namespace {
// White tick noise of σ around a ramp of `rate` m/tick; the "prediction" is the ramp itself, so
// e_m is the noise alone (a predictor that follows perfectly).
template <class S>
struct Ramp {
  std::mt19937 rng{5};
  std::normal_distribution<double> n;
  double rate;
  long k = 0;
  Ramp(double sigma, double rate_m_per_tick) : n(0, sigma), rate(rate_m_per_tick) {}
  double truth() const { return rate * static_cast<double>(k); }
  S next() {
    ++k;
    return static_cast<S>(truth() + n(rng));
  }
};

// One tick of a Ramp into a monitor: the reading, then the prediction of the same tick.
template <class S>
InnovationStatus feed(InnovationMonitor<S>& m, Ramp<S>& y) {
  const S v = y.next();
  return m.update(v, static_cast<S>(y.truth()));
}
}  // namespace

TEMPLATE_TEST_CASE("the noise estimate is the variance of white tick noise (second difference / 6)",
                   "[innovation_monitor]", float, double) {
  using S = TestType;
  InnovationMonitor<S> m(InnovationMonitorParams<S>{});
  REQUIRE(InnovationMonitorParams<S>{}.validate().ok());
  REQUIRE(m.noise_variance_m2() <= S(0));  // nothing learnt yet
  Ramp<S> y(0.5e-6, 3e-6);                 // a 70 % triangle's speed
  for (int k = 0; k < 20000; ++k) {
    const S v = y.next();
    REQUIRE(m.update(v, static_cast<S>(y.truth())) == InnovationStatus::ok);
  }
  // The exponential average over 1024 ticks of a χ²-like variable: ±(√2/√(2·1024)) ≈ 3 % (1σ).
  REQUIRE(m.noise_variance_m2() == Approx(0.25e-12).epsilon(0.12));
}

TEMPLATE_TEST_CASE("readings whose differences overflow teach nothing: the estimates stay finite",
                   "[innovation_monitor]", float, double) {
  using S = TestType;
  InnovationMonitor<S> m(InnovationMonitorParams<S>{});
  const S huge = std::numeric_limits<S>::max() / S(2);
  // Alternating ±max/2: d1 = ∓max, d2 = ∓2·max overflows (what a wide-open range check passes).
  for (int k = 0; k < 50; ++k) {
    const S y = k % 2 == 0 ? huge : -huge;
    (void)m.update(y, y);
    REQUIRE(std::isfinite(m.noise_variance_m2()));
    REQUIRE(m.noise_variance_m2() >= S(0));
    REQUIRE(std::isfinite(m.acceleration_m_per_tick2()));
  }
  // Back to a quiet reading, it learns its noise again and calls it ok.
  Ramp<S> y(0.5e-6, 3e-6);
  InnovationStatus last = InnovationStatus::inconsistent;
  for (int k = 0; k < 3000; ++k) {
    const S v = y.next();
    last = m.update(v, static_cast<S>(y.truth()));
  }
  REQUIRE(last == InnovationStatus::ok);
  REQUIRE(m.noise_variance_m2() > S(0));
}

TEMPLATE_TEST_CASE("a reading that freezes while the spool moves is frozen at exactly freeze_ticks",
                   "[innovation_monitor]", float, double) {
  using S = TestType;
  const InnovationMonitorParams<S> p;
  for (const double rate :
       {0.0, 0.4e-6, 3.5e-6}) {  // standing still, the 5 % sine's and the triangle's speeds
    InnovationMonitor<S> m(p);
    Ramp<S> y(0.5e-6, rate);
    for (int k = 0; k < 3000; ++k) (void)feed(m, y);
    const S frozen = y.next();
    (void)m.update(frozen, static_cast<S>(y.truth()));
    for (unsigned k = 1; k <= 50; ++k) {
      ++y.k;
      const InnovationStatus s = m.update(frozen, static_cast<S>(y.truth()));
      REQUIRE(m.still_ticks() == (k < p.freeze_ticks ? k : p.freeze_ticks));
      REQUIRE((s == InnovationStatus::frozen) == (k >= p.freeze_ticks));
    }
    REQUIRE(feed(m, y) != InnovationStatus::frozen);  // moving again
  }
}

// P(|Δy| < ε·n) per tick for white noise: Δy ~ N(0, 2σ²) and n = √6·σ, so p = erf(ε·√6/2) ≈ 1.38ε.
TEMPLATE_TEST_CASE(
    "live white noise is never frozen nor inconsistent; still ticks occur at the rate ε predicts",
    "[innovation_monitor]", float, double) {
  using S = TestType;
  InnovationMonitorParams<S> p;
  p.freeze_ratio = S(0.05);  // large enough to count the single still ticks (p ≈ 0.07)
  p.freeze_ticks = 8;        // p⁸ ≈ 5e-10: none in 2·10⁵ ticks
  InnovationMonitor<S> m(p);
  Ramp<S> y(0.5e-6, 0.0);
  long still = 0;
  const long n = 200000;
  for (long k = 0; k < n; ++k) {
    const S v = y.next();
    const InnovationStatus s = m.update(v, static_cast<S>(y.truth()));
    if (k > 2000) {
      REQUIRE(s == InnovationStatus::ok);
      still += m.still_ticks() > 0 ? 1 : 0;
    }
  }
  const double expected = std::erf(0.05 * std::sqrt(6.0) / 2) * static_cast<double>(n - 2001);
  REQUIRE(static_cast<double>(still) == Approx(expected).epsilon(0.15));
}

TEMPLATE_TEST_CASE(
    "a one-tick step of the model error beyond k·√(n²/3) + a is inconsistent; one below is not",
    "[innovation_monitor]", float, double) {
  using S = TestType;
  const InnovationMonitorParams<S> p;
  for (const double factor : {0.7, 1.3}) {
    InnovationMonitor<S> m(p);
    Ramp<S> y(0.5e-6, 1e-6);
    for (int k = 0; k < 3000; ++k) (void)feed(m, y);
    const double threshold = std::sqrt(double(m.threshold2()));
    REQUIRE(threshold == Approx(std::sqrt(49 * 0.25e-12 * 6 / 3 + 50e-6 * 50e-6)).epsilon(0.01));
    const S jumped = static_cast<S>(static_cast<double>(y.next()) + factor * threshold);
    const InnovationStatus s = m.update(jumped, static_cast<S>(y.truth()));
    REQUIRE((s == InnovationStatus::inconsistent) == (factor > 1));
    // A step that is judged ok teaches the acceleration allowance (κ·A): the threshold after it.
    const double after = std::sqrt(double(m.threshold2()));
    REQUIRE(after >= threshold);
    REQUIRE(m.within_threshold(S(0.99) * static_cast<S>(after)));
    REQUIRE(!m.within_threshold(S(1.01) * static_cast<S>(after)));
  }
}

TEMPLATE_TEST_CASE(
    "a reading without noise is never called frozen; reset() keeps the noise estimate",
    "[innovation_monitor]", float, double) {
  using S = TestType;
  InnovationMonitor<S> m(InnovationMonitorParams<S>{});
  for (int k = 0; k < 1000; ++k) REQUIRE(m.update(S(1e-4), S(1e-4)) == InnovationStatus::ok);
  Ramp<S> y(0.5e-6, 0.0);
  for (int k = 0; k < 3000; ++k) (void)m.update(y.next(), S(0));
  const S learnt = m.noise_variance_m2();
  m.reset();
  REQUIRE(m.noise_variance_m2() == Approx(learnt));
  for (int k = 0; k < 3; ++k)
    REQUIRE(m.update(S(1e-4), S(1e-4)) == InnovationStatus::ok);  // history refilled
  REQUIRE(m.update(S(1e-4), S(1e-4)) == InnovationStatus::ok);    // 2nd still tick
  REQUIRE(m.update(S(1e-4), S(1e-4)) == InnovationStatus::ok);
  REQUIRE(m.update(S(1e-4), S(1e-4)) ==
          InnovationStatus::frozen);  // the 4th: the noise is known now
  m.reset_noise();
  REQUIRE(m.noise_variance_m2() <= S(0));
}

TEMPLATE_TEST_CASE("validate() names the bad field; the tick allocates nothing",
                   "[innovation_monitor]", float, double) {
  using S = TestType;
  using P = InnovationMonitorParams<S>;
  auto field = [](auto edit) {
    P q;
    edit(q);
    return std::string(q.validate().field);
  };
  REQUIRE(field([](P& q) { q.noise_m = std::numeric_limits<S>::quiet_NaN(); }) == "noise_m");
  REQUIRE(field([](P& q) { q.noise_m = S(0); }) == "noise_m");
  REQUIRE(field([](P& q) { q.noise_ticks = 0; }) == "noise_ticks");
  REQUIRE(field([](P& q) { q.freeze_ratio = S(1); }) == "freeze_ratio");
  REQUIRE(field([](P& q) { q.window_ticks = P::max_window + 1; }) == "window_ticks");
  REQUIRE(field([](P& q) { q.sigmas = S(-1); }) == "sigmas");
  REQUIRE(field([](P& q) { q.model_change_m = std::numeric_limits<S>::infinity(); }) ==
          "model_change_m");
  REQUIRE(field([](P& q) { q.persist_ticks = 0; }) == "persist_ticks");
  REQUIRE(ehvalve::test::allocations_during([] {
            InnovationMonitor<S> m(P{});
            for (int k = 0; k < 5000; ++k) (void)m.update(S(1e-6) * static_cast<S>(k % 7), S(0));
          }) == 0);
}

TEMPLATE_TEST_CASE("a window of W ticks sees a stopped reading's ramp |v|·W",
                   "[innovation_monitor]", float, double) {
  using S = TestType;
  InnovationMonitorParams<S> p;
  p.window_ticks = 8;
  p.model_change_m = S(10e-6);
  p.freeze_ticks = 0;  // the change test alone
  InnovationMonitor<S> m(p);
  Ramp<S> y(0.2e-6, 3.5e-6);
  for (int k = 0; k < 3000; ++k) (void)feed(m, y);
  const double held = static_cast<double>(y.next());
  (void)m.update(static_cast<S>(held), static_cast<S>(y.truth()));
  int first = 0;
  for (int k = 1; k <= 8 && first == 0; ++k) {
    ++y.k;  // the model keeps predicting motion, the reading holds
    if (m.update(static_cast<S>(held), static_cast<S>(y.truth())) == InnovationStatus::inconsistent)
      first = k;
  }
  // threshold ≈ √(49·0.24e-12/3·... + 1e-10) ≈ 10.1 µm: the ramp passes it at 3 ticks (10.5 µm).
  REQUIRE(first >= 3);
  REQUIRE(first <= 4);
}

// κ from the predictor's gains: the default design's predictor, fed a spool whose acceleration
// steps from 0 to a, changes its model error by at most 9.1·a in one tick (18 ticks after the
// step); the default κ = 10 covers it with 10 % to spare.
TEMPLATE_TEST_CASE("the acceleration allowance κ covers the default predictor's lag",
                   "[innovation_monitor]", float, double) {
  using S = TestType;
  const auto params = ehvalve::make_digital_controller_params(ehvalve::ValveParams<S>{});
  ehvalve::EmcPredictor<S, 4> predictor(params.predictor);
  predictor.reset(S(0));
  const double a = 1e-6;  // m/tick²
  double previous = 0, peak = 0;
  for (int k = 0; k < 400; ++k) {
    const double y = 0.5 * a * double(k) * double(k);
    const double e = y - double(predictor.predicted_position_m());
    (void)predictor.update(static_cast<S>(y));
    peak = std::max(peak, std::abs(e - previous));
    previous = e;
  }
  const InnovationMonitorParams<S> p;
  INFO("peak one-tick change of e_m: " << peak / a << " a");
  REQUIRE(peak <= double(p.acceleration_lag_ticks) * a);
  REQUIRE(peak >= 0.85 * double(p.acceleration_lag_ticks) * a);
}

// A spool braking at A = 8 µm/tick² (harder than a corner valve at a 50 % square's step) whose
// model error changes by up to 0.95·κ·A + nothing else per tick: allowed with κ, inconsistent
// without; a 0.2 mm jump during the braking is still seen at its first tick.
TEMPLATE_TEST_CASE("the change test allows the lag of a braking spool, not a jump",
                   "[innovation_monitor]", float, double) {
  using S = TestType;
  for (const bool with_lag : {true, false}) {
    InnovationMonitorParams<S> p;
    if (!with_lag) p.acceleration_lag_ticks = S(0);
    REQUIRE(p.validate().ok());
    InnovationMonitor<S> m(p);
    std::mt19937 rng(9);
    std::normal_distribution<double> noise(0, 0.4e-6);
    const double A = 8e-6;
    double lag = 0;
    int flagged = 0;
    for (int k = 0; k < 160; ++k) {
      const double y = -0.5 * A * double(k) * double(k) + noise(rng);
      // The model error grows by 0.95·κ·A per tick once the braking is established.
      lag += 0.95 * 10 * A * std::min(1.0, double(k) / 100.0);
      const InnovationStatus s = m.update(static_cast<S>(y), static_cast<S>(y - lag));
      if (k >= 100 && s != InnovationStatus::ok) ++flagged;
    }
    INFO("with the lag allowance: " << with_lag);
    if (with_lag) {
      REQUIRE(flagged == 0);
      REQUIRE(double(m.acceleration_m_per_tick2()) == Approx(A).epsilon(0.05));
      // The jump: at its first tick, while the allowance stays what the braking taught.
      const double y = -0.5 * A * 160.0 * 160.0 + 2e-4;
      lag += 0.95 * 10 * A;
      REQUIRE(m.update(static_cast<S>(y), static_cast<S>(y - 2e-4 - lag)) ==
              InnovationStatus::inconsistent);
    } else {
      REQUIRE(flagged > 50);
    }
  }
}
