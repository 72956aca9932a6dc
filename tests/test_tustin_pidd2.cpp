#include <cmath>
#include <complex>
#include <numbers>
#include <string>
#include <support/allocation_counter.hpp>
#include <support/tolerance.hpp>

#include <Eigen/Dense>
#include <catch2/catch.hpp>

#include <ehvalve/baseline/analog_design.hpp>
#include <ehvalve/baseline/tustin_pidd2.hpp>

using namespace ehvalve;

namespace {
// Steady sinusoidal response of the Tustin controller to V_m = b_0 + a·sin(ωkT), r = 0, fitted
// (sine, cosine, constant) over the last `fit` ticks: -(I_ref - mean)/(a·e^{jωkT}), A/V.
template <class S>
std::complex<double> measured_feedback(const TustinPidd2Params<S>& p, double f, double a) {
  TustinPidd2<S> c(p);
  const double w = 2 * std::numbers::pi * f * static_cast<double>(p.tick_s);
  const int ticks = 20000, fit = 10000;
  Eigen::Matrix3d N = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (int k = 0; k < ticks; ++k) {
    const double v = a * std::sin(w * k);
    const double i = static_cast<double>(c.step(S(0), p.analog.sensor_bias_v + static_cast<S>(v)));
    if (k < ticks - fit) continue;
    const Eigen::Vector3d row(std::sin(w * k), std::cos(w * k), 1.0);
    N += row * row.transpose();
    b += row * i;
  }
  const Eigen::Vector3d x = N.ldlt().solve(b);
  return -std::complex<double>(x(0), x(1)) / a;  // a·sin → Im; response = -(x0 + j·x1)/a
}
}  // namespace

TEMPLATE_TEST_CASE("the Tustin controller's sinusoidal response is its K(z)", "[tustin_pidd2]",
                   float, double) {
  using S = TestType;
  TustinPidd2Params<S> p{};
  REQUIRE(p.validate().ok());
  const double a = 1e-3;  // inside the knee: K_p at its inner slope
  const double tol = sizeof(S) == 8 ? 1e-8 : 2e-3;
  for (double f : {10.0, 145.0, 1000.0}) {
    const std::complex<double> expected(
        tustin_feedback_response(p, static_cast<S>(f), p.analog.proportional.inner_slope));
    const std::complex<double> got = measured_feedback(p, f, a);
    CHECK(std::abs(got - expected) <= tol * std::abs(expected));
  }
}

TEMPLATE_TEST_CASE("reset_bumpless makes the first output the given current", "[tustin_pidd2]",
                   float, double) {
  using S = TestType;
  TustinPidd2<S> c{};
  const S r = S(0.3e-3), v = S(1.2);
  c.reset_bumpless(r, v, S(1.7));
  CHECK(c.step(r, v) == Approx(S(1.7)).epsilon(test::relative_tolerance<S>() * S(10)));
}

TEMPLATE_TEST_CASE("the integral does not wind up while the current is clamped", "[tustin_pidd2]",
                   float, double) {
  using S = TestType;
  TustinPidd2<S> c{};
  const auto& p = c.params();
  const S r = S(1e-3);
  c.reset_bumpless(S(0), p.sensor_bias_v, p.bias_current_a);
  // The valve is stuck at zero for a second: the error pushes the current to I_max.
  S i = S(0);
  for (int k = 0; k < 10000; ++k) i = c.step(r, p.sensor_bias_v);
  CHECK(i == Approx(p.max_current_a));
  const S frozen = c.state()(0);
  for (int k = 0; k < 100; ++k) (void)c.step(r, p.sensor_bias_v);
  CHECK(c.state()(0) == Approx(frozen));
  // The valve reaches the reference: the clamp is left within a few ticks, not after the
  // second the integral would take to unwind, and the current settles near I_0.
  const S vr = p.sensor_gain_v_per_m * r + p.sensor_bias_v;
  int leave = -1;
  for (int k = 0; k < 200; ++k) {
    i = c.step(r, vr);
    if (leave < 0 && i < p.max_current_a) leave = k;
  }
  CHECK(leave >= 0);
  CHECK(leave < 5);
  CHECK(std::abs(i - p.bias_current_a) < S(1));
}

TEMPLATE_TEST_CASE("the Tustin controller's current never leaves [0, I_max]", "[tustin_pidd2]",
                   float, double) {
  using S = TestType;
  TustinPidd2<S> c{};
  const auto& p = c.params();
  unsigned state = 12345u;
  for (int k = 0; k < 20000; ++k) {
    state = state * 1664525u + 1013904223u;
    const S v = (static_cast<S>(state >> 8) / S(16777216) - S(0.5)) * S(20);
    const S i = c.step(S(0.5e-3), v);
    REQUIRE(i >= S(0));
    REQUIRE(i <= p.max_current_a);
  }
}

TEMPLATE_TEST_CASE("the Tustin controller allocates nothing", "[tustin_pidd2]", float, double) {
  using S = TestType;
  S sum = S(0);
  const std::size_t n = test::allocations_during([&] {
    TustinPidd2<S> c{};
    c.reset_bumpless(S(0), S(0.005), S(1.5));
    for (int k = 0; k < 1000; ++k) sum += c.step(S(1e-4), S(0.1));
  });
  CHECK(n == 0);
  CHECK(std::isfinite(static_cast<double>(sum)));
}

TEMPLATE_TEST_CASE("validate names the Tustin fields", "[tustin_pidd2]", float, double) {
  using S = TestType;
  TustinPidd2Params<S> p{};
  p.prewarp_hz = S(6000);
  CHECK(std::string(p.validate().field) == "prewarp_hz");
  p = {};
  p.analog.integral_time_s = S(0);
  CHECK(std::string(p.validate().field) == "integral_time_s");
}
