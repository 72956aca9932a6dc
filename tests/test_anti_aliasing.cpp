#include <cmath>
#include <cstring>
#include <numbers>
#include <support/tolerance.hpp>

#include <catch2/catch.hpp>

#include <ehvalve/plant/anti_aliasing.hpp>

// Bit-identical: what "reproducible" and "exactly" mean here (and no -Wfloat-equal).
template <class S>
bool identical(S a, S b) {
  return std::memcmp(&a, &b, sizeof(S)) == 0;
}

using ehvalve::IntegrateAndDump;

TEMPLATE_TEST_CASE("integrate-and-dump gives the tick mean of V_m", "[anti_aliasing]", float,
                   double) {
  using S = TestType;
  const S tol = ehvalve::test::relative_tolerance<S>() * S(10);
  IntegrateAndDump<S> mean(S(1.5));
  REQUIRE(identical(mean.dump(), S(1.5)));  // nothing accumulated yet: the initial value
  for (int k = 0; k < 20; ++k) mean.accumulate(S(1.5));
  REQUIRE(mean.count() == 20);
  REQUIRE(mean.dump() == Approx(S(1.5)).epsilon(tol));
  REQUIRE(mean.count() == 0);
  // A ramp V = t over the tick [0, 1) that started at 1.5: the samples at the step ends are
  // 1.5 + (k+1)/20; the exact mean of a piecewise-linear signal is 1.5 + 0.5.
  for (int k = 0; k < 20; ++k) mean.accumulate(S(1.5) + static_cast<S>(k + 1) / S(20));
  REQUIRE(mean.dump() == Approx(S(2)).epsilon(tol));
  // The next tick starts where the last one ended: a sine over one whole period averages to its
  // offset (the trapezoid's error vanishes for a whole period).
  mean.reset(S(0));
  for (int k = 0; k < 20; ++k)
    mean.accumulate(std::sin(S(2) * std::numbers::pi_v<S> * static_cast<S>(k + 1) / S(20)));
  REQUIRE(mean.dump() == Approx(S(0)).margin(tol));
  REQUIRE(mean.dump() == Approx(S(0)).margin(tol));  // no samples: the last mean again
}
