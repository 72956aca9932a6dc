#include <algorithm>
#include <cmath>
#include <complex>
#include <numbers>
#include <support/tolerance.hpp>

#include <catch2/catch.hpp>

#include <ehvalve/baseline/analog_design.hpp>

using namespace ehvalve;

TEMPLATE_TEST_CASE("the analogue loop meets docs/MODEL.md §3's margins at the outer slope",
                   "[analog_design]", float, double) {
  using S = TestType;
  const AnalogPidd2Params<S> p{};
  for (const auto region : {FlowRegion::beyond_lap, FlowRegion::inside_lap}) {
    const auto m =
        analog_loop_margins(p, linearise(ValveParams<S>{}, region), p.proportional.outer_slope);
    CHECK(m.phase_margin_deg >= S(35));
    CHECK(m.gain_margin_db >= S(6));
    CHECK(m.crossover_hz > S(100));
    CHECK(m.crossover_hz < S(200));
  }
  // The steep inner slope alone (40) would destabilise the linear loop: why the knee matters.
  const auto inner =
      analog_loop_margins(p, linearise(ValveParams<S>{}), p.proportional.inner_slope);
  CHECK(inner.phase_margin_deg < S(0));
}

// In double only: a 19-state eigenproblem with poles within 1e-3 of z = 1 is beyond float.
TEST_CASE("the Tustin loop with the sampled valve is stable", "[analog_design]") {
  const TustinPidd2Params<double> p{};
  const auto valve = linearise(ValveParams<double>{});
  double radius = 0;
  for (const auto& z : tustin_closed_loop_poles(p, valve, p.analog.proportional.outer_slope)) {
    radius = std::max(radius, std::abs(z));
  }
  CHECK(radius < 1.0);
}

TEMPLATE_TEST_CASE("the Tustin loop's margins with the sampled valve", "[analog_design]", float,
                   double) {
  using S = TestType;
  const TustinPidd2Params<S> p{};
  const auto m =
      tustin_loop_margins(p, linearise(ValveParams<S>{}), p.analog.proportional.outer_slope);
  CHECK(m.phase_margin_deg >= S(30));
  CHECK(m.gain_margin_db >= S(5));
}

TEMPLATE_TEST_CASE("K(z) equals K(s) at the prewarp frequency and converges to it below",
                   "[analog_design]", float, double) {
  using S = TestType;
  const TustinPidd2Params<S> p{};
  const S tol = sizeof(S) == 8 ? S(1e-9) : S(1e-4);
  const auto at = [&](S f) {
    return std::abs(tustin_feedback_response(p, f) - analog_feedback_response(p.analog, f)) /
           std::abs(analog_feedback_response(p.analog, f));
  };
  CHECK(at(p.prewarp_hz) <= tol);
  CHECK(at(S(10)) <= S(1e-3));
  // Plain Tustin differs from K(s) at f_p by the warp, (tan(πfT)/(πfT) - 1) to first order.
  TustinPidd2Params<S> plain = p;
  plain.prewarp_hz = S(0);
  CHECK(std::abs(tustin_feedback_response(plain, p.prewarp_hz) -
                 tustin_feedback_response(p, p.prewarp_hz)) >
        S(1e-5) * std::abs(tustin_feedback_response(p, p.prewarp_hz)));
}

TEMPLATE_TEST_CASE("the current noise integral matches a flat K analytically", "[analog_design]",
                   float, double) {
  using S = TestType;
  // K_i, K_d negligible: |K| = k_p/R, so ∫_{f0}^∞ (k·d/R)²/(1 + (f/f_s)²) df = (k·d/R)²·f_s·(π/2 -
  // atan(f0/f_s)).
  AnalogPidd2Params<S> p{};
  p.integral_gain = S(1e-12);
  p.derivative_gain = S(0);
  const auto valve = linearise(ValveParams<S>{});
  const S density = ValveParams<S>{}.sensor.noise_density_m_per_sqrt_hz;
  const double fs =
      1.0 / (2 * std::numbers::pi * static_cast<double>(valve.sensor_time_constant_s));
  const double d = static_cast<double>(density * valve.sensor_gain_v_per_m *
                                       p.proportional.outer_slope / p.resistance_ohm);
  const double expected = d * std::sqrt(fs * (std::numbers::pi / 2 - std::atan(1.0 / fs)));
  const S got = analog_current_noise_rms(p, valve, density, p.proportional.outer_slope,
                                         NoisePath::controller);
  CHECK(static_cast<double>(got) == Approx(expected).epsilon(1e-3));
  // The nominal design: finite, and (almost all of it above the crossover) barely changed by the
  // loop.
  const AnalogPidd2Params<S> nominal{};
  const S open = analog_current_noise_rms(nominal, valve, density, nominal.proportional.outer_slope,
                                          NoisePath::controller);
  const S closed = analog_current_noise_rms(
      nominal, valve, density, nominal.proportional.outer_slope, NoisePath::closed_loop);
  CHECK(std::isfinite(static_cast<double>(closed)));
  CHECK(closed == Approx(open).epsilon(0.05));
}
