#include <cmath>
#include <complex>
#include <limits>
#include <numbers>
#include <random>
#include <string>
#include <type_traits>

#include <catch2/catch.hpp>

#include <ehvalve/control/position_controller.hpp>
#include <ehvalve/design/digital_response.hpp>
#include <ehvalve/design/gain_design.hpp>
#include <ehvalve/design/predictor_design.hpp>

#include "support/allocation_counter.hpp"

using ehvalve::DigitalController;
using ehvalve::PositionController;
using ehvalve::PositionControllerParams;

namespace {
// A frozen design, checked at compile time (docs/MODEL.md §4.4): the paper's predictor and fixed
// gains, the linear law alone unless a dead-band policy is given.
template <class S, class DeadBand = ehvalve::NoDeadBandCompensation<S>>
constexpr PositionControllerParams<S, 4, DeadBand> frozen_design() {
  PositionControllerParams<S, 4, DeadBand> p;
  p.predictor = ehvalve::paper_predictor_gains<S>();
  p.law.integral = S(0.016);
  p.law.rate = S(70);
  p.law.acceleration = S(1100);
  p.law.proportional = {S(1.2), S(1.2), S(0.01)};
  return p;
}
static_assert(frozen_design<float>().validate().ok());
static_assert(frozen_design<double>().predictor.is_stable());
static_assert(frozen_design<double, ehvalve::DitherCompensation<double>>().validate().ok());
// The default parameters validate: their predictor's gains are the paper's Table 2.
static_assert(ehvalve::DigitalControllerParams<float>{}.validate().ok());
static_assert(
    PositionControllerParams<double, 4, ehvalve::NoDeadBandCompensation<double>>{}.validate().ok());
}  // namespace

TEMPLATE_TEST_CASE("the default predictor gains are Table 2's, as the design derives them",
                   "[position_controller]", float, double) {
  using S = TestType;
  const auto table2 = ehvalve::table2_predictor_gains<S, 4>();
  const auto derived = ehvalve::paper_predictor_gains<S>();
  const double tol = sizeof(S) == 4 ? 1e-6 : 1e-12;
  REQUIRE(table2.beta == Approx(derived.beta).epsilon(tol));
  REQUIRE(table2.l_a == Approx(derived.l_a).epsilon(tol));
  REQUIRE(table2.m_a == Approx(derived.m_a).epsilon(tol));
  REQUIRE(table2.l_d[0] == Approx(derived.l_d[0]).margin(tol));
  REQUIRE(table2.m_d[0] == Approx(derived.m_d[0]).margin(tol));
  REQUIRE(table2.is_stable());
}

TEMPLATE_TEST_CASE("the one tick T and the one K_s are validated where they are stored",
                   "[position_controller]", float, double) {
  using S = TestType;
  auto field = [](auto edit) {
    auto p = frozen_design<S>();
    edit(p);
    const auto v = p.validate();
    return v.ok() ? std::string() : std::string(v.field);
  };
  REQUIRE(field([](auto& p) { p.tick_s = std::numeric_limits<S>::quiet_NaN(); }) == "tick_s");
  REQUIRE(field([](auto& p) { p.tick_s = S(0); }) == "tick_s");
  REQUIRE(field([](auto& p) { p.tick_s = S(-1e-4); }) == "tick_s");
  REQUIRE(field([](auto& p) { p.input.sensor_gain_v_per_m = S(0); }) == "sensor_gain_v_per_m");
  REQUIRE(field([](auto& p) { p.input.sensor_bias_v = S(-2e3); }) == "sensor_bias_v");
  // The blocks judge their own parameters against the owner's T: a 250 Hz reference filter needs
  // T < 2 ms (Nyquist), the law's error delay at most 100 ticks.
  REQUIRE(field([](auto& p) { p.tick_s = S(2e-3); }) == "natural_frequency_hz");
  REQUIRE(field([](auto& p) { p.law.error_delay_s = S(101) * p.tick_s; }) == "error_delay_s");
  REQUIRE(field([](auto&) {}).empty());
}

TEMPLATE_TEST_CASE(
    "validate() rejects an unstable predictor (Jury test agrees with the eigenvalues)",
    "[position_controller]", float, double) {
  using S = TestType;
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(0.2, 2.5);  // factors on the paper's gains
  int stable = 0, unstable = 0;
  for (int n = 0; n < 400; ++n) {
    auto p = frozen_design<S>();
    p.predictor.beta *= S(u(rng));
    p.predictor.l_a *= S(u(rng));
    p.predictor.m_a *= S(u(rng));
    p.predictor.l_d[0] = S(0.01 * (u(rng) - 1.35));
    p.predictor.m_d[0] *= S(u(rng));
    double radius = 0;
    for (const auto& l : ehvalve::predictor_eigenvalues(
             ehvalve::PredictorGains<double, 4>{double(p.predictor.beta),
                                                double(p.predictor.l_a),
                                                {double(p.predictor.l_d[0])},
                                                double(p.predictor.m_a),
                                                {double(p.predictor.m_d[0])}}))
      radius = std::max(radius, std::abs(l));
    if (std::abs(radius - 1) < 1e-3) continue;  // too close to call in float
    REQUIRE(p.predictor.is_stable() == (radius < 1));
    (radius < 1 ? stable : unstable) += 1;
  }
  REQUIRE(stable > 10);  // both verdicts are exercised
  REQUIRE(unstable > 20);
}

TEMPLATE_TEST_CASE("the controller's response to a measured sine matches its K(z)",
                   "[position_controller]", float, double) {
  using S = TestType;
  PositionController<S, 4, ehvalve::NoDeadBandCompensation<S>> c(frozen_design<S>());
  const double T = 1e-4, a_v = 3300 * 2e-6;  // 2 µm of measured position
  for (const double f : {20.0, 200.0, 1000.0}) {
    c.reset_bumpless(S(0), S(5e-3), S(1.5));
    const int settle = 6000, n = static_cast<int>(std::lround(20.0 / (f * T)));
    std::complex<double> acc = 0;
    for (int k = 0; k < settle + n; ++k) {
      const double t = k * T, phase = 2 * std::numbers::pi * f * t;
      const S i = c.step(S(0), static_cast<S>(5e-3 + a_v * std::sin(phase)));
      if (k >= settle) acc += (double(i) - 1.5) * std::polar(1.0, -phase);
    }
    const std::complex<double> measured = acc * 2.0 / double(n) * std::complex<double>(0, 1) / a_v;
    const std::complex<double> expected =
        -ehvalve::digital_feedback_response(frozen_design<double>(), f);
    // The integral's slow transient leaks into the fit: a relative tolerance, tight above 20 Hz.
    REQUIRE(std::abs(measured - expected) <= (sizeof(S) == 4 ? 2e-3 : 1e-3) * std::abs(expected));
  }
}

TEMPLATE_TEST_CASE(
    "NaN and infinite measurements: I_ref stays in [0, I_max], the states stay finite",
    "[position_controller]", float, double) {
  using S = TestType;
  PositionController<S, 4, ehvalve::PlayInverse<S>> c(frozen_design<S, ehvalve::PlayInverse<S>>());
  c.reset_bumpless(S(0), S(5e-3), S(1.5));
  const S bad[] = {std::numeric_limits<S>::quiet_NaN(), std::numeric_limits<S>::infinity(),
                   -std::numeric_limits<S>::infinity(), S(1e30), S(-1e30)};
  const std::size_t allocations = ehvalve::test::allocations_during([&] {
    for (int k = 0; k < 2000; ++k) {
      const S v = k % 3 == 0 ? bad[k % 5] : S(5e-3);
      const S r = k % 7 == 0 ? bad[(k / 7) % 5] : S(1e-4);
      const S i = c.step(r, v);
      REQUIRE(i >= S(0));
      REQUIRE(i <= S(3));
    }
  });
  REQUIRE(allocations == 0);
  REQUIRE(ehvalve::is_finite(c.law().integral_m()));
}

TEMPLATE_TEST_CASE("bumpless enable and zero heap around construction and ticks",
                   "[position_controller]", float, double) {
  using S = TestType;
  const auto params = ehvalve::make_digital_controller_params(ehvalve::ValveParams<S>{});
  REQUIRE(params.validate().ok());
  S first = S(0);
  const std::size_t allocations = ehvalve::test::allocations_during([&] {
    DigitalController<S> c(params);
    c.reset_bumpless(S(2e-4), S(0.67), S(1.71));
    first = c.step(S(2e-4), S(0.67));
    for (int k = 0; k < 1000; ++k) (void)c.step(S(2e-4), S(0.67));
  });
  REQUIRE(allocations == 0);
  // The default design dithers the dead band: the first output is the dither's centre, w/2 below
  // the current at enable (the play's output after a rise), so the force does not move.
  static_assert(std::is_same_v<std::remove_cvref_t<decltype(params.law.dead_band)>,
                               typename ehvalve::DitherCompensation<S>::Params>);
  REQUIRE(first == Approx(1.71 - 0.15).epsilon(sizeof(S) == 4 ? 5e-5 : 1e-9));
}
