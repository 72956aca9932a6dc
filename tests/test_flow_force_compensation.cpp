#include <string>

#include <catch2/catch.hpp>

#include <ehvalve/control/controller_concepts.hpp>
#include <ehvalve/control/flow_force_compensation.hpp>

static_assert(ehvalve::CurrentCompensation<ehvalve::FlowForceCompensation<float>, float>);
static_assert(ehvalve::CurrentCompensation<ehvalve::FlowForceCompensation<double>, double>);

TEMPLATE_TEST_CASE("flow-force feedforward: zero in the lap, odd, capped at the full opening",
                   "[flow_force_compensation]", float, double) {
  using S = TestType;
  ehvalve::FlowForceCompensationParams<S> q{S(2150) / S(35), S(0.05e-3), S(1.25e-3)};
  REQUIRE(q.validate().ok());
  REQUIRE(q.current_for(S(0.04e-3)) == Approx(0).margin(0));
  REQUIRE(q.current_for(S(0.5e-3)) == Approx(2150.0 / 35 * 0.45e-3).epsilon(1e-5));
  REQUIRE(q.current_for(S(-2e-3)) == Approx(-2150.0 / 35 * 1.2e-3).epsilon(1e-5));  // capped
  const ehvalve::FlowForceCompensation<S> block(q);
  const ehvalve::Pidd2Inputs<S> in{S(0.5e-3), S(1), S(1), S(1), S(1), S(1), S(1)};
  REQUIRE(block.current_a(in) == Approx(q.current_for(S(0.5e-3))).margin(0));
  q.lap_m = S(2e-3);  // beyond X_max
  REQUIRE(std::string(q.validate().field) == "lap_m");
}
