#include <cmath>
#include <string>

#include <catch2/catch.hpp>

#include <ehvalve/control/controller_concepts.hpp>
#include <ehvalve/control/friction_compensation.hpp>

static_assert(ehvalve::CurrentCompensation<ehvalve::FrictionCompensation<float>, float>);
static_assert(ehvalve::CurrentCompensation<ehvalve::FrictionCompensation<double>, double>);

TEMPLATE_TEST_CASE(
    "friction feedforward: odd, bounded, continuous, on the Stribeck curve; validation",
    "[friction_compensation]", float, double) {
  using S = TestType;
  ehvalve::FrictionCompensationParams<S> f;
  f.current_a = S(0.5) / S(35);
  REQUIRE(f.validate().ok());
  REQUIRE(f.current_for(S(1), S(0)) == Approx(0.5 / 35));
  REQUIRE(f.current_for(S(-2e-5), S(0)) == Approx(-f.current_for(S(2e-5), S(0))));
  f.lead_s = S(1e-3);  // a deceleration turns it early
  REQUIRE(f.current_for(S(1e-4), S(-0.2)) < S(0));
  f.lead_s = S(0);
  // On the Stribeck curve: breakaway level just off rest, Coulomb level far up the curve, and
  // within 0.036 of the hump of LuGre's Gaussian e^{-u²} everywhere ((1 - u²/8)⁸'s worst).
  f.breakaway_current_a = S(0.8) / S(35);
  REQUIRE(f.validate().ok());
  const double ic = 0.5 / 35, hump = 0.3 / 35, v_st = 5e-3;
  REQUIRE(f.current_for(S(0.1) * S(v_st), S(0)) ==
          Approx(ic + hump * std::exp(-0.01)).epsilon(1e-4));
  REQUIRE(f.current_for(S(-40) * S(v_st), S(0)) == Approx(-ic).epsilon(1e-4));
  for (const double u : {0.5, 1.0, 1.3, 1.62, 2.0, 2.8, 3.0}) {
    const double gaussian = ic + hump * std::exp(-u * u);
    REQUIRE(static_cast<double>(f.current_for(S(u * v_st), S(0))) ==
            Approx(gaussian).margin(0.036 * hump));
  }
  f.breakaway_current_a = S(0.4) / S(35);  // below Coulomb: no hump, not an error
  REQUIRE(f.validate().ok());
  REQUIRE(f.current_for(S(1e-3), S(0)) == Approx(ic).epsilon(1e-4));
  f.stribeck_velocity_m_per_s = S(0);
  REQUIRE(std::string(f.validate().field) == "stribeck_velocity_m_per_s");
}

TEMPLATE_TEST_CASE("the friction block reads the law's per-tick inputs as SI rates",
                   "[friction_compensation]", float, double) {
  using S = TestType;
  ehvalve::FrictionCompensationParams<S> f;
  f.current_a = S(0.5) / S(35);
  f.breakaway_current_a = S(0.8) / S(35);
  f.lead_s = S(1e-3);
  const S tick_s = S(1e-4), rate_m_per_s = S(2e-3), acceleration_m_per_s2 = S(-0.5);
  const ehvalve::FrictionCompensation<S> block(f, tick_s);
  const ehvalve::Pidd2Inputs<S> in{
      S(0), rate_m_per_s * tick_s, acceleration_m_per_s2 * tick_s * tick_s, S(0), S(0), S(0), S(0)};
  REQUIRE(block.current_a(in) ==
          Approx(f.current_for(rate_m_per_s, acceleration_m_per_s2)).epsilon(1e-5));
}
