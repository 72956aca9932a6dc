#include <algorithm>
#include <cmath>
#include <complex>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>
#include <catch2/catch.hpp>

#include <ehvalve/design/gain_design.hpp>

using ehvalve::DigitalGainTarget;
using ehvalve::FlowRegion;
using ehvalve::ValveParams;

TEST_CASE("pole placement puts the reduced continuous loop's poles on the target",
          "[gain_design]") {
  const ValveParams<double> valve{};
  const auto v = ehvalve::linearise(valve, FlowRegion::inside_lap);
  for (const double fn : {50.0, 55.0, 80.0}) {
    DigitalGainTarget<double> target;
    target.natural_frequency_hz = fn;
    const auto g = ehvalve::design_digital_gains(v, target);
    REQUIRE(g.validation.ok());
    // The reduced model closed by the continuous equivalents of the sampled gains, states
    // [c, x, ẋ, ∫e]: τ_L ċ = -c + b(k_i ∫e - k_p x - k_v ẋ - k_a ẍ), m ẍ = φc - βẋ - K_e x.
    const double T = v.tick_s, tl = ehvalve::design_lag_s(v, true), b = g.length_to_current_a_per_m;
    const double ki = g.integral / T, kp = g.proportional_slope, kv = g.rate * T,
                 ka = g.acceleration * T * T;
    const double m = v.mass_kg, beta = v.damping_n_s_per_m, ke = v.stiffness_n_per_m,
                 phi = v.force_per_current_n_per_a;
    // ẍ depends on c: substitute ẍ = (φc - βẋ - K_e x)/m in the current equation.
    Eigen::Matrix4d a = Eigen::Matrix4d::Zero();
    a(0, 0) = (-1 - b * ka * phi / m) / tl;
    a(0, 1) = b * (-kp + ka * ke / m) / tl;
    a(0, 2) = b * (-kv + ka * beta / m) / tl;
    a(0, 3) = b * ki / tl;
    a(1, 2) = 1;
    a(2, 0) = phi / m;
    a(2, 1) = -ke / m;
    a(2, 2) = -beta / m;
    a(3, 1) = -1;
    const Eigen::EigenSolver<Eigen::Matrix4d> solver(a);
    const auto poles = ehvalve::target_poles(target);
    for (const auto& p : poles) {
      double nearest = 1e30;
      for (int k = 0; k < 4; ++k)
        nearest = std::min(nearest, std::abs(solver.eigenvalues()(k) - p));
      REQUIRE(nearest < 1e-6 * std::abs(p));
    }
  }
}

TEST_CASE(
    "the default design keeps GM ≥ 6 dB and PM ≥ 35° on the full sampled loop, 20 and 100 bar",
    "[gain_design]") {
  for (const double bar : {20.0, 100.0}) {
    const auto valve = ValveParams<double>{}.at_pressure_bar(bar);
    const auto p = ehvalve::make_digital_controller_params(valve);
    REQUIRE(p.validate().ok());
    for (const auto region : {FlowRegion::inside_lap, FlowRegion::beyond_lap}) {
      const auto c = ehvalve::check_digital_loop(ehvalve::linearise(valve, region), p);
      REQUIRE(c.stable());
      REQUIRE(c.gain_margin_db >= 6);
      REQUIRE(c.phase_margin_deg >= 35);
    }
  }
}

TEST_CASE("the eigenvalue verdict and the Nyquist margins agree; design_for_margins finds the edge",
          "[gain_design]") {
  const ValveParams<double> valve{};
  const auto v = ehvalve::linearise(valve, FlowRegion::inside_lap);
  for (const double fn : {45.0, 70.0, 100.0, 140.0}) {
    DigitalGainTarget<double> t;
    t.natural_frequency_hz = fn;
    const auto c =
        ehvalve::check_digital_loop(v, ehvalve::make_digital_controller_params(valve, t));
    // A stable loop has positive margins; an unstable one (L(z) open-loop stable) negative ones.
    REQUIRE(c.stable() == (c.gain_margin_db > 0 && c.phase_margin_deg > 0));
  }
  ehvalve::Validation verdict;
  const auto best = ehvalve::design_for_margins(valve, DigitalGainTarget<double>{}, {}, &verdict);
  REQUIRE(verdict.ok());
  auto faster = best;
  faster.natural_frequency_hz *= 1.02;
  const auto fail =
      ehvalve::check_digital_loop(v, ehvalve::make_digital_controller_params(valve, faster));
  const auto pass =
      ehvalve::check_digital_loop(v, ehvalve::make_digital_controller_params(valve, best));
  REQUIRE(pass.gain_margin_db >= 6);
  REQUIRE(pass.phase_margin_deg >= 35);
  REQUIRE((fail.gain_margin_db < 6 || fail.phase_margin_deg < 35 ||
           ehvalve::check_digital_loop(ehvalve::linearise(valve, FlowRegion::beyond_lap),
                                       ehvalve::make_digital_controller_params(valve, faster))
                   .phase_margin_deg < 35 ||
           ehvalve::check_digital_loop(ehvalve::linearise(valve, FlowRegion::beyond_lap),
                                       ehvalve::make_digital_controller_params(valve, faster))
                   .gain_margin_db < 6));
}

TEST_CASE(
    "the linear reference response is delay-like and near unity with the model-inverse feedforward",
    "[gain_design]") {
  const ValveParams<double> valve{};
  const auto v = ehvalve::linearise(valve, FlowRegion::inside_lap);
  DigitalGainTarget<double> inverse;
  inverse.feedforward = ehvalve::ReferenceFeedforward::model_inverse;
  const auto p = ehvalve::make_digital_controller_params(valve, inverse);
  // At low frequency the integral holds the measured position: the true one is off by the
  // sensor's gain error (+0.5 %), which the controller cannot know.
  REQUIRE(std::abs(ehvalve::reference_to_position_response(v, p, 0.5)) ==
          Approx(1 / 1.005).epsilon(5e-4));
  // With the default low-noise predictor the inverse misses more of the predictor's own lag
  // (up to 4.3 dB at 100 Hz; 0.8 dB with Table 2's): why the fitted feedforward is the default.
  for (const double f : {10.0, 30.0, 70.0, 100.0})
    REQUIRE(std::abs(20 * std::log10(std::abs(ehvalve::reference_to_position_response(v, p, f)))) <
            4.6);
  // The eq. 31 form (K_dr cancelling the integral pole) is far slower at the same feedback.
  DigitalGainTarget<double> t;
  t.feedforward = ehvalve::ReferenceFeedforward::integral_zero;
  const auto q = ehvalve::make_digital_controller_params(valve, t);
  REQUIRE(std::abs(ehvalve::reference_to_position_response(v, q, 100.0)) < 0.5);
}

namespace {
// The largest |dB| of r_x → x (the reference filter divided out) over 1-f_max Hz, 60 log points.
template <class S>
double worst_db(const ehvalve::LinearValve<S>& v, const ehvalve::DigitalControllerParams<S>& p,
                double max_frequency_hz = 100) {
  double worst = 0;
  for (int k = 0; k < 60; ++k) {
    const S f = S(std::pow(max_frequency_hz, k / 59.0));
    const auto h = ehvalve::reference_to_position_response(v, p, f) /
                   ehvalve::reference_filter_response(p.reference, f, p.tick_s);
    worst = std::max(worst, std::abs(20 * std::log10(static_cast<double>(std::abs(h)))));
  }
  return worst;
}
}  // namespace

TEMPLATE_TEST_CASE(
    "the fitted feedforward flattens the linear reference response of the exact sampled loop",
    "[gain_design]", float, double) {
  using S = TestType;
  // The nominal valve and held-out ones (lag, mass, natural frequency): each designed for itself.
  std::vector<ValveParams<S>> valves(4);
  valves[1].hysteresis.lag_time_constant_s = S(1e-3);
  valves[2].hysteresis.lag_time_constant_s = S(2e-3);
  valves[2].spool.mass_kg = S(0.12);
  valves[3].spool.natural_frequency_hz = S(40);
  for (const auto& valve : valves) {
    // The valve as the design sees it (drive_view: no LVDT gain error).
    const auto v = ehvalve::linearise(ehvalve::drive_view(valve), FlowRegion::inside_lap);
    DigitalGainTarget<S> inverse;
    inverse.feedforward = ehvalve::ReferenceFeedforward::model_inverse;
    auto p = ehvalve::make_digital_controller_params(valve, inverse);
    const double before = worst_db(v, p);
    const auto fit = ehvalve::fit_reference_feedforward(v, p);
    REQUIRE(fit.validation.ok());
    const double after = worst_db(v, p);
    CAPTURE(before, after, fit.delay_s, fit.max_error_db);
    REQUIRE(after < before);
    // docs/MODEL.md §5 asks ±1 dB of the whole nonlinear loop. With the low-noise predictor (its
    // lag in the loop) three feedforward gains leave 2.2 dB on the nominal valve (1.5-2.5 dB on the
    // others): the linear part alone misses the requirement (docs/MODEL.md; Table 2's predictor
    // left 0.3-0.6 dB, at 7x the sensor noise in I_ref).
    REQUIRE(after < (&valve == &valves[0] ? 2.3 : 2.6));
    // The grid's own figure agrees with the denser check, and the delay is a real one.
    REQUIRE(static_cast<double>(fit.max_error_db) <= after + 0.05);
    REQUIRE(fit.delay_s > S(0));
    REQUIRE(fit.delay_s < S(2e-3));
    // The default design is the same fit over 1-55 Hz (docs/MODEL.md §9): flatter there, where
    // a 10 Hz triangle's first harmonics are, than the 1-100 Hz fit, and less flat up to 100 Hz.
    const auto q = ehvalve::make_digital_controller_params(valve);
    auto p55 = p;
    ehvalve::FeedforwardFitBand<S> band;
    band.max_frequency_hz = S(55);
    REQUIRE(ehvalve::fit_reference_feedforward(v, p55, band).validation.ok());
    REQUIRE(static_cast<double>(q.law.reference_jerk) ==
            Approx(static_cast<double>(p55.law.reference_jerk)).epsilon(1e-6));
    CAPTURE(worst_db(v, q, 55), worst_db(v, p, 55), worst_db(v, q));
    REQUIRE(worst_db(v, q, 55) < worst_db(v, p, 55));
    REQUIRE(worst_db(v, q) > after);
  }
  // A band beyond Nyquist or upside down is refused and leaves the gains as they were.
  auto p = ehvalve::make_digital_controller_params(valves[0]);
  const S jerk = p.law.reference_jerk;
  ehvalve::FeedforwardFitBand<S> bad;
  bad.max_frequency_hz = S(6000);
  REQUIRE(ehvalve::fit_reference_feedforward(ehvalve::linearise(valves[0], FlowRegion::inside_lap),
                                             p, bad)
              .validation.status == ehvalve::Status::out_of_range);
  REQUIRE(static_cast<double>(p.law.reference_jerk) == Approx(static_cast<double>(jerk)).margin(0));
  // A sampled valve at another tick than the loop's is refused, and its loop reported unstable.
  auto other_tick = p;
  other_tick.tick_s = S(50e-6);
  const auto v = ehvalve::linearise(valves[0], FlowRegion::inside_lap);
  REQUIRE(ehvalve::check_digital_loop(v, p).stable());
  REQUIRE(!ehvalve::check_digital_loop(v, other_tick).stable());
  REQUIRE(std::string(ehvalve::fit_reference_feedforward(v, other_tick).validation.field) ==
          "tick_s");
  REQUIRE(static_cast<double>(other_tick.law.reference_jerk) ==
          Approx(static_cast<double>(jerk)).margin(0));
}

TEST_CASE("the float fit agrees with the double one", "[gain_design]") {
  const auto pf = ehvalve::make_digital_controller_params(ValveParams<float>{});
  const auto pd = ehvalve::make_digital_controller_params(ValveParams<double>{});
  REQUIRE(static_cast<double>(pf.law.reference_rate) ==
          Approx(pd.law.reference_rate).epsilon(1e-3));
  REQUIRE(static_cast<double>(pf.law.reference_acceleration) ==
          Approx(pd.law.reference_acceleration).epsilon(1e-3));
  REQUIRE(static_cast<double>(pf.law.reference_jerk) ==
          Approx(pd.law.reference_jerk).epsilon(1e-2));
}

TEST_CASE("analogue emulation follows docs/MODEL.md §4.3's formulas; b is K/φ, not Table 2's 0.035",
          "[gain_design]") {
  const ValveParams<double> valve{};
  const double b = valve.spool.current_per_position_a_per_m();
  REQUIRE(ehvalve::design_digital_gains(ehvalve::linearise(valve, FlowRegion::inside_lap))
              .length_to_current_a_per_m == Approx(b).epsilon(1e-12));
  const ehvalve::AnalogEmulationInputs<double> a{0.3, 4, 0.5, 4, 4, 2e-3, 1e-3, 0.2e-3};
  const auto g = ehvalve::emulate_analog_gains(a, b, 3300.0, 1e-4);
  const double G = 3300.0 / (4 * b);
  REQUIRE(g.feedforward == Approx(0.3 * G));
  REQUIRE(g.proportional_slope == Approx(4 * G));
  REQUIRE(g.integral == Approx(0.5 * G * 1e-4 / 2e-3));
  REQUIRE(g.rate == Approx(4 * G * 1e-3 / 1e-4));
  REQUIRE(g.acceleration == Approx(4 * G * 1e-3 * 0.2e-3 / 1e-8));
}

TEST_CASE("K(z) has the integral's 1/δ at low frequency and matches V_px, V_pv, V_pa at high",
          "[gain_design]") {
  const auto p = ehvalve::make_digital_controller_params(ValveParams<double>{});
  const double k1 = std::abs(ehvalve::digital_feedback_response(p, 0.01));
  const double k2 = std::abs(ehvalve::digital_feedback_response(p, 0.02));
  REQUIRE(k1 / k2 == Approx(2).epsilon(1e-3));
  const auto v = ehvalve::predictor_response(p.predictor, 2000.0, 1e-4);
  const std::complex<double> expected =
      282.0 / 3300.0 *
      ((p.law.proportional.outer_slope + p.law.integral / ehvalve::delta_at(2000.0, 1e-4)) *
           v.position +
       p.law.rate * v.rate + p.law.acceleration * v.acceleration);
  REQUIRE(std::abs(ehvalve::digital_feedback_response(p, 2000.0) - expected) <
          2e-3 * std::abs(expected));
}
