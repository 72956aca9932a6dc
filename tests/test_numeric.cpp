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
