#include <algorithm>
#include <cmath>
#include <limits>

#include <catch2/catch.hpp>

#include <ehvalve/numeric.hpp>

TEMPLATE_TEST_CASE("is_finite rejects NaN and infinities and nothing else", "[numeric]", float,
                   double) {
  using S = TestType;
  using L = std::numeric_limits<S>;
  STATIC_REQUIRE(ehvalve::is_finite(S(0)));
  STATIC_REQUIRE(ehvalve::is_finite(L::max()));
  STATIC_REQUIRE(ehvalve::is_finite(L::lowest()));
  STATIC_REQUIRE(ehvalve::is_finite(L::denorm_min()));
  STATIC_REQUIRE_FALSE(ehvalve::is_finite(L::infinity()));
  STATIC_REQUIRE_FALSE(ehvalve::is_finite(-L::infinity()));
  REQUIRE_FALSE(ehvalve::is_finite(L::quiet_NaN()));
  REQUIRE_FALSE(ehvalve::is_finite(-L::quiet_NaN()));
  // The run-time form (v - v >= 0) agrees with the constant-expression form.
  volatile S values[] = {S(0), L::max(), L::lowest(), L::denorm_min(), S(-3.5)};
  for (const S v : values) REQUIRE(ehvalve::is_finite(v));
  volatile S bad[] = {L::infinity(), -L::infinity(), L::quiet_NaN()};
  for (const S v : bad) REQUIRE_FALSE(ehvalve::is_finite(v));
}

TEMPLATE_TEST_CASE("clamp_or_low keeps a value within its limits and maps NaN to the low one",
                   "[numeric]", float, double) {
  using S = TestType;
  using L = std::numeric_limits<S>;
  REQUIRE(ehvalve::clamp_or_low(S(1.5), S(0), S(3)) == Approx(1.5));
  REQUIRE(ehvalve::clamp_or_low(S(-1), S(0), S(3)) == Approx(0));
  REQUIRE(ehvalve::clamp_or_low(S(7), S(0), S(3)) == Approx(3));
  REQUIRE(ehvalve::clamp_or_low(L::infinity(), S(0), S(3)) == Approx(3));
  REQUIRE(ehvalve::clamp_or_low(-L::infinity(), S(0), S(3)) == Approx(0));
  REQUIRE(ehvalve::clamp_or_low(L::quiet_NaN(), S(0), S(3)) == Approx(0));
}

TEMPLATE_TEST_CASE("abs_of is |v|, keeps NaN and is constexpr", "[numeric]", float, double) {
  using S = TestType;
  using L = std::numeric_limits<S>;
  STATIC_REQUIRE(ehvalve::abs_of(S(-2.5)) == S(2.5));
  STATIC_REQUIRE(ehvalve::abs_of(S(2.5)) == S(2.5));
  STATIC_REQUIRE(ehvalve::abs_of(-L::infinity()) == L::infinity());
  REQUIRE(std::isnan(ehvalve::abs_of(L::quiet_NaN())));
  REQUIRE_FALSE(std::signbit(ehvalve::abs_of(S(-0.0)) + S(0)));
}

TEST_CASE("smooth_saturation stays within 0.025 of tanh and saturates exactly at 3", "[numeric]") {
  double worst = 0;
  for (int i = -6000; i <= 6000; ++i) {
    const double u = i * 1e-3;
    worst = std::max(worst, std::abs(ehvalve::smooth_saturation(u) - std::tanh(u)));
  }
  REQUIRE(worst <= 0.025);
  REQUIRE(worst > 0.015);  // the documented bound is tight, not loose
  REQUIRE(ehvalve::smooth_saturation(3.0) == Approx(1.0).margin(0));
  REQUIRE(ehvalve::smooth_saturation(-7.0) == Approx(-1.0).margin(0));
}

TEMPLATE_TEST_CASE("smooth_saturation_slope is the derivative, continuous at the saturation",
                   "[numeric]", float, double) {
  using S = TestType;
  const S h = sizeof(S) == 4 ? S(1e-3) : S(1e-6);
  for (S u = S(-3.5); u <= S(3.5); u += S(0.0625)) {
    const S numeric =
        (ehvalve::smooth_saturation(u + h) - ehvalve::smooth_saturation(u - h)) / (S(2) * h);
    REQUIRE(ehvalve::smooth_saturation_slope(u) ==
            Approx(numeric).margin(sizeof(S) == 4 ? 2e-3 : 1e-8));
  }
  // At |u| = 3 the slope reaches 0 from inside: no kink, so no jump in dI_ref/de.
  REQUIRE(ehvalve::smooth_saturation_slope(S(3) - S(1e-3)) < S(1e-5));
}
