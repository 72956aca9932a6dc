#include <cmath>
#include <string>

#include <catch2/catch.hpp>

#include <ehvalve/control/smooth_gain.hpp>

#include "support/allocation_counter.hpp"

using ehvalve::SmoothGain;
using ehvalve::TwoSlopeGainParams;

TEST_CASE("smooth_saturation stays within 0.025 of tanh and saturates exactly at 3",
          "[smooth_gain]") {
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
                   "[smooth_gain]", float, double) {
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

TEMPLATE_TEST_CASE("K_dp is odd, monotone, with the set inner and outer slopes", "[smooth_gain]",
                   float, double) {
  using S = TestType;
  const TwoSlopeGainParams<S> p{S(117), S(11.7), S(0.05)};
  REQUIRE(p.validate().ok());
  const SmoothGain<S> k(p);
  REQUIRE(k.slope(S(0)) == Approx(117));
  REQUIRE(k.slope(S(0.2)) == Approx(11.7));  // beyond 3·knee
  REQUIRE(k.slope(S(-1)) == Approx(11.7));
  // Beyond the transition K_dp is the outer line shifted by the step (inner - outer)·knee.
  REQUIRE(k(S(0.5)) == Approx(S(11.7) * S(0.5) + p.step_v()));
  S previous = k(S(-0.3));
  for (S e = S(-0.3); e <= S(0.3); e += S(0.001)) {
    REQUIRE(k(-e) == Approx(-k(e)).margin(1e-6));
    const S now = k(e);
    REQUIRE(now >= previous);
    previous = now;
    REQUIRE(k.slope(e) >= S(11.7) * S(0.9999));
    REQUIRE(k.slope(e) <= S(117) * S(1.0001));
  }
}

TEMPLATE_TEST_CASE("K_dp validation names the first bad field; evaluation allocates nothing",
                   "[smooth_gain]", float, double) {
  using S = TestType;
  TwoSlopeGainParams<S> p{S(1), S(-1), S(0.01)};
  REQUIRE(std::string(p.validate().field) == "outer_slope");
  p = {S(1), S(1), S(0)};
  REQUIRE(std::string(p.validate().field) == "knee_v");
  constexpr TwoSlopeGainParams<S> good{S(2), S(1), S(0.01)};
  STATIC_REQUIRE(good.validate().ok());
  constexpr SmoothGain<S> k(good);
  STATIC_REQUIRE(!(k(S(0)) < S(0)) && !(k(S(0)) > S(0)));
  S sum = S(0);
  REQUIRE(ehvalve::test::allocations_during([&] {
            for (int i = 0; i < 100; ++i) sum += k(S(i) * S(1e-3));
          }) == 0);
  REQUIRE(sum > S(0));
}
