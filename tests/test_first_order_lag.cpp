#include <cmath>
#include <support/tolerance.hpp>

#include <catch2/catch.hpp>

#include <ehvalve/plant/first_order_lag.hpp>

using ehvalve::FirstOrderLag;

TEMPLATE_TEST_CASE("lag step response is 1 - exp(-t/tau) at every sample", "[lag]", float, double) {
  using S = TestType;
  const S tau = S(1.5e-3), h = S(5e-6);
  FirstOrderLag<S> lag(tau, h);
  // The exact discretisation has no truncation error: only rounding, which accumulates slowly.
  const double tol = sizeof(S) >= 8 ? 1e-12 : 2e-6;
  for (int n = 1; n <= 3000; ++n) {
    const double y = static_cast<double>(lag.step(S(1)));
    const double t = n * 5e-6;
    REQUIRE(y == Approx(1 - std::exp(-t / 1.5e-3)).margin(tol));
  }
}

TEMPLATE_TEST_CASE("lag: halving the step gives the same response; reset is steady", "[lag]", float,
                   double) {
  using S = TestType;
  FirstOrderLag<S> coarse(S(1.5e-3), S(5e-6)), fine(S(1.5e-3), S(2.5e-6));
  for (int n = 0; n < 1000; ++n) {
    coarse.step(S(2));
    fine.step(S(2));
    fine.step(S(2));
  }
  REQUIRE(fine.output() ==
          Approx(coarse.output()).epsilon(ehvalve::test::relative_tolerance<S>() * S(100)));
  coarse.reset(S(0.7));
  for (int n = 0; n < 100; ++n)
    REQUIRE(coarse.step(S(0.7)) == Approx(S(0.7)).epsilon(ehvalve::test::relative_tolerance<S>()));
  REQUIRE(1 - static_cast<double>(coarse.gain()) == Approx(std::exp(-5e-6 / 1.5e-3)).epsilon(1e-7));
}
