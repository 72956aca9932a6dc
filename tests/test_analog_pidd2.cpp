#include <cmath>
#include <complex>
#include <numbers>
#include <support/allocation_counter.hpp>
#include <support/tolerance.hpp>

#include <Eigen/Dense>
#include <catch2/catch.hpp>

#include <ehvalve/baseline/analog_design.hpp>
#include <ehvalve/baseline/analog_pidd2.hpp>

using namespace ehvalve;

TEMPLATE_TEST_CASE("the analogue controller's sinusoidal response is its K(s)", "[analog_pidd2]",
                   float, double) {
  using S = TestType;
  const AnalogPidd2Params<S> p{};
  REQUIRE(p.validate().ok());
  const double h = static_cast<double>(ValveParams<S>{}.step_s());
  const double a = 1e-3;  // inside the knee: K_p at its inner slope
  for (double f : {10.0, 145.0, 1000.0}) {
    AnalogPidd2<S> c(p);
    const double w = 2 * std::numbers::pi * f * h;
    const int steps = static_cast<int>(std::round(4.0 / (f * h))), fit = steps / 2;
    Eigen::Matrix3d N = Eigen::Matrix3d::Zero();
    Eigen::Vector3d b = Eigen::Vector3d::Zero();
    for (int k = 0; k < steps; ++k) {
      const double i = static_cast<double>(
          c.substep(S(0), p.sensor_bias_v + static_cast<S>(a * std::sin(w * k))));
      if (k < steps - fit) continue;
      const Eigen::Vector3d row(std::sin(w * k), std::cos(w * k), 1.0);
      N += row * row.transpose();
      b += row * i;
    }
    const Eigen::Vector3d x = N.ldlt().solve(b);
    const std::complex<double> got = -std::complex<double>(x(0), x(1)) / a;
    const std::complex<double> expected(
        analog_feedback_response(p, static_cast<S>(f), p.proportional.inner_slope));
    // The input held over each 5 µs step delays the dynamic paths by about h/2: |Δ| ≲ ω·h/2·|K|.
    CHECK(std::abs(got - expected) <=
          2 * std::numbers::pi * f * h * std::abs(expected) + 1e-4 * std::abs(expected));
  }
}

TEMPLATE_TEST_CASE("the analogue controller's current never leaves [0, I_max]", "[analog_pidd2]",
                   float, double) {
  using S = TestType;
  AnalogPidd2<S> c{};
  const auto& p = c.params();
  unsigned state = 777u;
  for (int k = 0; k < 50000; ++k) {
    state = state * 1664525u + 1013904223u;
    const S v = (static_cast<S>(state >> 8) / S(16777216) - S(0.5)) * S(20);
    const S i = c.substep(S(-0.2e-3), v);
    REQUIRE(i >= S(0));
    REQUIRE(i <= p.max_current_a);
    REQUIRE(std::abs(c.control_voltage_v()) <= p.output_limit_v);
  }
}

TEMPLATE_TEST_CASE("the analogue integrator stops at the op-amp rail while clamped",
                   "[analog_pidd2]", float, double) {
  using S = TestType;
  AnalogPidd2<S> c{};
  const auto& p = c.params();
  c.reset_bumpless(S(0), p.sensor_bias_v, p.bias_current_a);
  for (int k = 0; k < 200000; ++k) (void)c.substep(S(1e-3), p.sensor_bias_v);
  CHECK(std::abs(p.integral_gain * c.state()(0)) <= p.output_limit_v * (S(1) + S(1e-6)));
}

TEMPLATE_TEST_CASE("analogue reset_bumpless and zero heap per substep", "[analog_pidd2]", float,
                   double) {
  using S = TestType;
  AnalogPidd2<S> c{};
  c.reset_bumpless(S(0.2e-3), S(0.9), S(1.1));
  S first = S(0);
  const std::size_t n = test::allocations_during([&] {
    first = c.substep(S(0.2e-3), S(0.9));
    for (int k = 0; k < 1000; ++k) (void)c.substep(S(0.2e-3), S(0.9));
  });
  CHECK(first == Approx(S(1.1)).epsilon(S(10) * test::relative_tolerance<S>()));
  CHECK(n == 0);
}
