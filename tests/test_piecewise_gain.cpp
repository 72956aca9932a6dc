#include <string>
#include <support/tolerance.hpp>

#include <catch2/catch.hpp>

#include <ehvalve/control/piecewise_gain.hpp>
#include <ehvalve/plant/valve_params.hpp>

using namespace ehvalve;

TEMPLATE_TEST_CASE("K_p is odd and monotone with the set slopes", "[piecewise_gain]", float,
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

TEMPLATE_TEST_CASE("the knee supplies the dead band's half width", "[piecewise_gain]", float,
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

TEMPLATE_TEST_CASE("validate names the first bad field", "[piecewise_gain]", float, double) {
  using S = TestType;
  TwoSlopeGainParams<S> p{};
  p.outer_slope = S(0);
  CHECK(p.validate().status == Status::out_of_range);
  CHECK(std::string(p.validate().field) == "outer_slope");
  p = {};
  p.knee_v = -S(1);
  CHECK(std::string(p.validate().field) == "knee_v");
}
