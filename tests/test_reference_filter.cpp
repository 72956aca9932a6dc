#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <numbers>
#include <string>

#include <catch2/catch.hpp>

#include <ehvalve/control/reference_filter.hpp>
#include <ehvalve/design/gain_design.hpp>

#include "support/allocation_counter.hpp"
#include "support/tolerance.hpp"

using ehvalve::ReferenceFilter;
using ehvalve::ReferenceFilterParams;

namespace {
template <class S>
constexpr S tick_s = S(100e-6);  // the loop's T, which the filter's owner holds
}  // namespace

TEMPLATE_TEST_CASE("a sine through the reference filter matches its trapezoidal transfer function",
                   "[reference_filter]", float, double) {
  using S = TestType;
  ReferenceFilterParams<S> p;
  p.max_rate_m_per_s = S(0);  // linear
  REQUIRE(p.validate(tick_s<S>).ok());
  for (const double f : {10.0, 100.0, 400.0, 1250.0}) {
    ReferenceFilter<S> filter(p, tick_s<S>);
    filter.reset(S(0));
    // Fit the steady-state fundamental over whole periods after the transient.
    const double T = 1e-4;
    const int settle = 2000, n = static_cast<int>(std::lround(40.0 / (f * T)));  // whole periods
    std::complex<double> acc = 0;
    for (int k = 0; k < settle + n; ++k) {
      const double t = k * T;
      const S y = filter.step(static_cast<S>(std::sin(2 * std::numbers::pi * f * t))).position_m;
      if (k >= settle) acc += double(y) * std::polar(1.0, -2 * std::numbers::pi * f * t);
    }
    const std::complex<double> measured = acc * 2.0 / double(n) * std::complex<double>(0, 1);
    const std::complex<double> expected =
        ehvalve::reference_filter_response(ReferenceFilterParams<double>{}, f, 100e-6);
    REQUIRE(std::abs(measured - expected) < (sizeof(S) == 4 ? 2e-4 : 1e-6));
  }
}

TEMPLATE_TEST_CASE("reset(value) starts in steady state; DC gain is exactly one",
                   "[reference_filter]", float, double) {
  using S = TestType;
  ReferenceFilter<S> filter(ReferenceFilterParams<S>{}, tick_s<S>);
  filter.reset(S(0.3e-3));
  for (int k = 0; k < 100; ++k) {
    const auto out = filter.step(S(0.3e-3));
    REQUIRE(out.position_m == Approx(S(0.3e-3)).epsilon(ehvalve::test::relative_tolerance<S>()));
    REQUIRE(std::abs(out.rate_m_per_s) <= S(sizeof(S) == 4 ? 1e-6 : 1e-12));  // rounding only
  }
  filter.reset(S(0));
  typename ReferenceFilter<S>::Output out{};
  for (int k = 0; k < 20000; ++k) out = filter.step(S(1e-3));
  REQUIRE(out.position_m == Approx(S(1e-3)).epsilon(1e-5));
}

TEMPLATE_TEST_CASE("the rate and acceleration outputs are the derivatives of the position output",
                   "[reference_filter]", float, double) {
  using S = TestType;
  ReferenceFilterParams<S> p;
  ReferenceFilter<S> filter(p, tick_s<S>);
  filter.reset(S(0));
  const double T = 1e-4, f = 20.0, a = 1e-3;
  double previous_position = 0, previous_rate = 0;
  for (int k = 0; k < 3000; ++k) {
    const auto out = filter.step(static_cast<S>(a * std::sin(2 * std::numbers::pi * f * k * T)));
    if (k > 1000) {  // trapezoid: the mean of two rates is the position's difference quotient
      REQUIRE((double(out.position_m) - previous_position) / T ==
              Approx(0.5 * (double(out.rate_m_per_s) + previous_rate))
                  .margin(sizeof(S) == 4 ? 2e-4 : 1e-9));
    }
    previous_position = double(out.position_m);
    previous_rate = double(out.rate_m_per_s);
  }
  // Low-frequency delay 2ζ/ω + τ_in (default 1.02 + 0.2 ms at 250 Hz).
  REQUIRE(p.delay_s() == Approx(2 * 0.8 / (2 * std::numbers::pi * 250) + 0.2e-3).epsilon(1e-5));
}

TEMPLATE_TEST_CASE("the slew limit turns a jump into a ramp of the set rate", "[reference_filter]",
                   float, double) {
  using S = TestType;
  ReferenceFilterParams<S> p;
  p.max_rate_m_per_s = S(0.5);
  ReferenceFilter<S> filter(p, tick_s<S>);
  filter.reset(S(0));
  S peak_rate = S(0);
  REQUIRE(ehvalve::test::allocations_during([&] {
            for (int k = 0; k < 400; ++k)
              peak_rate = std::max(peak_rate, filter.step(S(2e-3)).rate_m_per_s);
          }) == 0);
  // The filter's own ramp response overshoots the input's rate by 1.6 % at ζ = 0.8.
  REQUIRE(peak_rate <= S(0.5) * S(1.02));
  REQUIRE(peak_rate >= S(0.5) * S(0.99));
  p.natural_frequency_hz = S(6000);
  REQUIRE(p.validate(tick_s<S>).status == ehvalve::Status::out_of_range);
}

TEMPLATE_TEST_CASE("the input stage spreads a jump's jerk over ticks", "[reference_filter]", float,
                   double) {
  using S = TestType;
  // Without it r̈_x jumps by ω²·Δ in the tick a (slew-limited) jump arrives; with it by ω²·g·Δ,
  // g = T/(τ_in + T), at most: the jerk feedforward then asks g times the current.
  const auto peak_jerk = [](S input_time_constant_s) {
    ReferenceFilterParams<S> p;
    p.input_time_constant_s = input_time_constant_s;
    ReferenceFilter<S> filter(p, tick_s<S>);
    filter.reset(S(0));
    S peak = S(0);
    for (int k = 0; k < 100; ++k)
      peak = std::max(peak, std::abs(filter.step(S(62.5e-6)).jerk_m_per_s3));
    return double(peak);
  };
  const ReferenceFilterParams<S> p;
  const double w2 = std::pow(2 * std::numbers::pi * 250, 2), g = 1e-4 / (0.2e-3 + 1e-4);
  const double jump = 50e-6;  // the slew limit's step per tick, 0.5 m/s · T
  // (The trapezoid lets r_x move within the tick too, so the jumps are a little smaller.)
  REQUIRE(peak_jerk(S(0)) <= w2 * jump / 1e-4);
  REQUIRE(peak_jerk(S(0)) >= 0.7 * w2 * jump / 1e-4);
  REQUIRE(peak_jerk(p.input_time_constant_s) <= g * w2 * jump / 1e-4);
  REQUIRE(peak_jerk(p.input_time_constant_s) < 0.4 * peak_jerk(S(0)));
  ReferenceFilterParams<S> bad;
  bad.input_time_constant_s = S(-1e-3);
  REQUIRE(std::string(bad.validate(tick_s<S>).field) == "input_time_constant_s");
}

TEMPLATE_TEST_CASE("the damping ratio is bounded: a huge one would overflow the filter's step",
                   "[reference_filter]", float, double) {
  using S = TestType;
  ReferenceFilterParams<S> p;
  p.damping_ratio = S(100);
  REQUIRE(p.validate(tick_s<S>).ok());
  ReferenceFilter<S> filter(p, tick_s<S>);
  filter.reset(S(0));
  S last = S(0);
  for (int k = 0; k < 100; ++k) last = filter.step(S(1e-3)).position_m;
  REQUIRE(std::isfinite(static_cast<double>(last)));
  p.damping_ratio = S(100.5);
  REQUIRE(p.validate(tick_s<S>).status == ehvalve::Status::out_of_range);
  REQUIRE(std::string(p.validate(tick_s<S>).field) == "damping_ratio");
  p.damping_ratio = std::numeric_limits<S>::max();  // the fuzzer's case (tests/fuzz/regressions)
  REQUIRE(std::string(p.validate(tick_s<S>).field) == "damping_ratio");
}

TEMPLATE_TEST_CASE("the acceleration limit makes a jump a move that never asks more acceleration",
                   "[reference_filter]", float, double) {
  using S = TestType;
  ReferenceFilterParams<S> p;
  p.max_rate_m_per_s = S(0.5);
  p.max_acceleration_m_per_s2 = S(200);
  p.input_time_constant_s = S(0);
  REQUIRE(p.validate(tick_s<S>).ok());
  ReferenceFilter<S> filter(p, tick_s<S>);
  filter.reset(S(0));
  S peak_acceleration = S(0), highest = S(0);
  int at_90 = -1;
  REQUIRE(ehvalve::test::allocations_during([&] {
            for (int k = 0; k < 300; ++k) {
              const auto out = filter.step(S(1.25e-3));
              peak_acceleration = std::max(peak_acceleration, std::abs(out.acceleration_m_per_s2));
              highest = std::max(highest, out.position_m);
              if (at_90 < 0 && out.position_m >= S(0.9 * 1.25e-3)) at_90 = k;
            }
          }) == 0);
  // The filter's own response overshoots its input's acceleration by a few per cent at ζ = 0.8;
  // the slew limit alone would have asked ω²·T·0.5 m/s ≈ 123 km/s² in its first tick.
  REQUIRE(peak_acceleration <= S(200) * S(1.05));
  REQUIRE(peak_acceleration >= S(200) * S(0.9));
  // No overshoot of the shaped input: the filter's own step overshoot (1.6 %) at most.
  REQUIRE(highest <= S(1.25e-3) * S(1.017));
  // The time-optimal move of 1.25 mm at 200 m/s² reaches 90 % after 3.9 ms (peak rate 0.5 m/s
  // not reached), plus the filter's 1 ms delay.
  REQUIRE(at_90 >= 45);
  REQUIRE(at_90 <= 52);
  p.max_acceleration_m_per_s2 = S(-1);
  REQUIRE(std::string(p.validate(tick_s<S>).field) == "max_acceleration_m_per_s2");
  p.max_acceleration_m_per_s2 = std::numeric_limits<S>::infinity();
  REQUIRE(p.validate(tick_s<S>).status == ehvalve::Status::not_finite);
}

TEMPLATE_TEST_CASE("a reference inside the acceleration limit passes it unchanged",
                   "[reference_filter]", float, double) {
  using S = TestType;
  // The Table-3 shapes (a 5 % sine up to 100 Hz: 25 m/s²; a 70 % triangle's ramps) stay below
  // the limit, so the linear filter alone shapes them; a triangle's corner is bounded instead.
  ReferenceFilterParams<S> linear;
  ReferenceFilterParams<S> limited = linear;
  limited.max_acceleration_m_per_s2 = S(200);
  ReferenceFilter<S> a(linear, tick_s<S>), b(limited, tick_s<S>);
  a.reset(S(0));
  b.reset(S(0));
  S worst = S(0);
  for (int k = 0; k < 2000; ++k) {
    // From rest (1 - cos): a sine's start at full rate would be a step of the rate, which the
    // limit does shape.
    const S r = S(62.5e-6 * (1 - std::cos(2 * std::numbers::pi * 100 * k * 1e-4)));
    worst = std::max(worst, std::abs(a.step(r).position_m - b.step(r).position_m));
  }
  REQUIRE(worst <= S(sizeof(S) == 4 ? 1e-10 : 1e-18));
}

TEMPLATE_TEST_CASE("the jerk lead adds t_j times the jerk's difference, within its bound",
                   "[reference_filter]", float, double) {
  using S = TestType;
  ReferenceFilterParams<S> plain;
  plain.max_rate_m_per_s = S(0);  // linear
  auto led = plain;
  led.jerk_lead_s = S(2e-3);  // 20 ticks
  auto bounded = led;
  bounded.max_jerk_lead_m_per_s3 = S(20);
  REQUIRE(led.validate(tick_s<S>).ok());
  REQUIRE(bounded.validate(tick_s<S>).ok());
  ReferenceFilter<S> a(plain, tick_s<S>), b(led, tick_s<S>), c(bounded, tick_s<S>);
  S last = S(0), widest = S(0), widest_bounded = S(0);
  for (int k = 0; k < 2000; ++k) {
    const S r = S(62.5e-6) * static_cast<S>(std::sin(2 * std::numbers::pi * 100.0 * k * 1e-4));
    const auto x = a.step(r), y = b.step(r), z = c.step(r);
    // The other outputs are the plain filter's; the jerk is led by t_j·(j - j⁻)/T.
    REQUIRE(double(y.position_m) == Approx(double(x.position_m)).margin(0));
    REQUIRE(double(y.acceleration_m_per_s2) == Approx(double(x.acceleration_m_per_s2)).margin(0));
    const S lead = S(20) * (x.jerk_m_per_s3 - last);
    REQUIRE(double(y.jerk_m_per_s3) ==
            Approx(double(x.jerk_m_per_s3 + lead)).margin(1e-4 * double(std::abs(lead)) + 1e-3));
    widest = std::max(widest, std::abs(y.jerk_m_per_s3 - x.jerk_m_per_s3));
    widest_bounded = std::max(widest_bounded, std::abs(z.jerk_m_per_s3 - x.jerk_m_per_s3));
    last = x.jerk_m_per_s3;
  }
  // A 62.5 µm sine at 100 Hz asks about t_j·A·ω⁴ = 19.5 m/s³ of the lead; the bound cuts it at 20
  // no more than it asks, and a tenth of that bound caps it.
  REQUIRE(double(widest) > 15.0);
  REQUIRE(double(widest_bounded) <= 20.0 * (1 + 1e-5));
  bounded.max_jerk_lead_m_per_s3 = S(2);
  ReferenceFilter<S> d(bounded, tick_s<S>), e(plain, tick_s<S>);
  for (int k = 0; k < 2000; ++k) {
    const S r = S(62.5e-6) * static_cast<S>(std::sin(2 * std::numbers::pi * 100.0 * k * 1e-4));
    REQUIRE(std::abs(d.step(r).jerk_m_per_s3 - e.step(r).jerk_m_per_s3) <= S(2) * S(1.0001));
  }
  // Either sign of lead; the bound is not negative, both finite.
  led.jerk_lead_s = S(-1e-3);
  REQUIRE(led.validate(tick_s<S>).ok());
  led.jerk_lead_s = std::numeric_limits<S>::quiet_NaN();
  REQUIRE(std::string(led.validate(tick_s<S>).field) == "jerk_lead_s");
  bounded.max_jerk_lead_m_per_s3 = S(-1);
  REQUIRE(bounded.validate(tick_s<S>).status == ehvalve::Status::out_of_range);
  REQUIRE(std::string(bounded.validate(tick_s<S>).field) == "max_jerk_lead_m_per_s3");
}
