#include <cmath>

#include <catch2/catch.hpp>

#include <ehvalve/plant/flow_force.hpp>

using ehvalve::FlowForce;
using ehvalve::FlowForceParams;

TEMPLATE_TEST_CASE("flow force vanishes at x = 0, inside the lap and at dp = 0", "[flow]", float,
                   double) {
  using S = TestType;
  const FlowForceParams<S> p{};
  const FlowForce<S> flow(p, S(1.25e-3));
  for (const S v : {S(0), S(0.1), S(-0.3)}) {
    REQUIRE(flow.force_n(S(0), v) == Approx(S(0)));
    REQUIRE(flow.force_n(S(0.05e-3), v) == Approx(S(0)));
    REQUIRE(flow.force_n(S(-0.04e-3), v) == Approx(S(0)));
  }
  FlowForceParams<S> none = p;
  none.pressure_drop_pa = S(0);
  const FlowForce<S> idle(none, S(1.25e-3));
  for (const S x : {S(-2.5e-3), S(-0.5e-3), S(0.2e-3), S(1.25e-3)})
    for (const S v : {S(0), S(0.2), S(-0.2)}) REQUIRE(idle.force_n(x, v) == Approx(S(0)));
}

TEMPLATE_TEST_CASE("flow force closes the valve beyond the lap, capped at full opening", "[flow]",
                   float, double) {
  using S = TestType;
  const FlowForceParams<S> p{};
  const FlowForce<S> flow(p, S(1.25e-3));
  const double k_f = 0.43 * 2.5e-3 * 20e5;  // 2150 N/m (Merritt)
  REQUIRE(static_cast<double>(flow.steady_stiffness_n_per_m()) == Approx(k_f).epsilon(1e-6));
  REQUIRE(static_cast<double>(flow.force_n(S(0.55e-3), S(0))) ==
          Approx(k_f * 0.5e-3).epsilon(1e-5));
  REQUIRE(static_cast<double>(flow.force_n(S(-0.55e-3), S(0))) ==
          Approx(-k_f * 0.5e-3).epsilon(1e-5));
  // Full port opening: k_f*(X_max - lap) = 2.58 N at 20 bar, the same beyond it (towards X_min).
  REQUIRE(static_cast<double>(flow.force_n(S(1.25e-3), S(0))) ==
          Approx(k_f * 1.2e-3).epsilon(1e-5));
  REQUIRE(static_cast<double>(flow.force_n(S(-2.5e-3), S(0))) ==
          Approx(-k_f * 1.2e-3).epsilon(1e-5));
  // The damping term adds b_f*v beyond the lap.
  const double b_f = 2 * 5e-3 * 0.61 * 2.5e-3 * std::sqrt(870 * 20e5);
  REQUIRE(static_cast<double>(flow.force_n(S(0.55e-3), S(0.1)) - flow.force_n(S(0.55e-3), S(0))) ==
          Approx(b_f * 0.1).epsilon(1e-4));
  // At 100 bar the cap is 12.9 N (docs/MODEL.md §8).
  FlowForceParams<S> high_pressure = p;
  high_pressure.pressure_drop_pa = S(100e5);
  const FlowForce<S> high(high_pressure, S(1.25e-3));
  REQUIRE(static_cast<double>(high.force_n(S(1.25e-3), S(0))) == Approx(12.9).epsilon(1e-3));
}
