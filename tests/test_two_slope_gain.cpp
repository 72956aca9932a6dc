#include <cmath>
#include <string>
#include <support/tolerance.hpp>

#include <catch2/catch.hpp>

#include <ehvalve/control/two_slope_gain.hpp>
#include <ehvalve/plant/valve_params.hpp>

#include "support/allocation_counter.hpp"

using namespace ehvalve;

// The piecewise-linear K_p of the analogue law (eq. 12).
TEMPLATE_TEST_CASE("K_p is odd and monotone with the set slopes", "[two_slope_gain]", float,
                   double) {
  using S = TestType;
  const PiecewiseGain<S> kp{};
  const auto& p = kp.params();
  REQUIRE(p.validate().ok());
  const S tol = test::relative_tolerance<S>();
  S previous = kp(S(-1));
  for (int n = -1000; n <= 1000; ++n) {
    const S e = static_cast<S>(n) * S(1e-3);
    CHECK(kp(-e) == Approx(-kp(e)).margin(1e-12));
    CHECK(kp(e) >= previous);
    previous = kp(e);
  }
  // Slopes by finite differences well inside each segment.
  const S d = S(1e-3);
  CHECK((kp(S(0.5) * d) - kp(-S(0.5) * d)) / d == Approx(p.inner_slope).epsilon(S(100) * tol));
  CHECK((kp(S(0.5) + d) - kp(S(0.5))) / d == Approx(p.outer_slope).epsilon(S(1e3) * tol));
  CHECK(kp.slope(S(0)) == Approx(p.inner_slope));
  CHECK(kp.slope(S(-0.1)) == Approx(p.outer_slope));
  // Beyond the knee the steep part's contribution is the constant step (inner - outer)·knee.
  CHECK(kp(S(1)) == Approx(p.outer_slope + p.step_v()).epsilon(tol));
}

TEMPLATE_TEST_CASE("the knee supplies the dead band's half width", "[two_slope_gain]", float,
                   double) {
  using S = TestType;
  const ValveParams<S> valve{};
  const S resistance = S(4);
  const S knee = dead_band_knee_v(S(40), S(4), resistance, valve.hysteresis.dead_band_width_a);
  CHECK(knee == Approx(S(1.2) / S(72)).epsilon(test::relative_tolerance<S>()));  // 16.7 mV
  CHECK(knee == Approx(TwoSlopeGainParams<S>{}.knee_v).epsilon(2e-3));  // the rounded default
  const TwoSlopeGainParams<S> p{S(40), S(4), knee};
  CHECK(p.step_v() / resistance == Approx(valve.hysteresis.dead_band_width_a / S(2)).epsilon(1e-5));
}

TEMPLATE_TEST_CASE("validate names the first bad field", "[two_slope_gain]", float, double) {
  using S = TestType;
  TwoSlopeGainParams<S> p{};
  p.outer_slope = S(0);
  CHECK(p.validate().status == Status::out_of_range);
  CHECK(std::string(p.validate().field) == "outer_slope");
  p = {};
  p.knee_v = -S(1);
  CHECK(std::string(p.validate().field) == "knee_v");
}

// The smooth K_dp of the digital law (eq. 31).
TEMPLATE_TEST_CASE("K_dp is odd, monotone, with the set inner and outer slopes", "[two_slope_gain]",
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
                   "[two_slope_gain]", float, double) {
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
