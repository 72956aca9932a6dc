#include <limits>
#include <string>

#include <catch2/catch.hpp>

#include <ehvalve/plant/valve_params.hpp>

TEMPLATE_TEST_CASE("the nominal valve is valid and has the derived values of docs/MODEL.md §8",
                   "[params]", float, double) {
  using S = TestType;
  constexpr ehvalve::ValveParams<S> p{};
  STATIC_REQUIRE(p.validate().ok());
  REQUIRE(p.step_s() == Approx(5e-6));
  REQUIRE(p.spool.spring_stiffness_n_per_m() == Approx(9869.6).epsilon(1e-4));
  REQUIRE(p.spool.preload_deflection_m() == Approx(5.32e-3).epsilon(1e-3));
  REQUIRE(p.spool.current_per_position_a_per_m() == Approx(282.0).epsilon(1e-3));
  REQUIRE(p.flow.steady_stiffness_n_per_m() == Approx(2150.0).epsilon(1e-6));
  REQUIRE(p.flow.damping_n_s_per_m() == Approx(0.636).epsilon(1e-2));
  const auto high = p.at_pressure_bar(S(100));
  REQUIRE(high.flow.steady_stiffness_n_per_m() == Approx(10750.0).epsilon(1e-6));
  REQUIRE(high.flow.damping_n_s_per_m() == Approx(1.42).epsilon(1e-2));
}

TEMPLATE_TEST_CASE("validate names the bad field", "[params]", float, double) {
  using S = TestType;
  ehvalve::ValveParams<S> p{};
  p.spool.mass_kg = S(-1);
  auto v = p.validate();
  REQUIRE(v.status == ehvalve::Status::out_of_range);
  REQUIRE(std::string(v.field) == "spool.mass_kg");

  p = {};
  p.sensor.bandwidth_hz = std::numeric_limits<S>::quiet_NaN();
  v = p.validate();
  REQUIRE(v.status == ehvalve::Status::not_finite);
  REQUIRE(std::string(v.field) == "sensor.bandwidth_hz");

  p = {};
  p.friction.stiction_n = S(0.1);  // below Coulomb: no Stribeck drop possible
  REQUIRE(std::string(p.validate().field) == "friction.stiction_n");

  p = {};
  p.substeps = 0;
  REQUIRE(std::string(p.validate().field) == "substeps");
}
