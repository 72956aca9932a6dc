#include <algorithm>
#include <array>
#include <cmath>
#include <complex>
#include <numbers>
#include <string>
#include <type_traits>
#include <utility>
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

TEST_CASE("the design for a user's valve: the default where it keeps the margins, else the search",
          "[gain_design]") {
  using Verdict = ehvalve::DigitalDesignVerdict<double>;
  const auto margins_at = [](const ValveParams<double>& valve, double fn) {
    const auto v = ehvalve::drive_view(valve);
    DigitalGainTarget<double> t;
    t.natural_frequency_hz = fn;
    return ehvalve::digital_loop_margins(v, ehvalve::linearise(v, FlowRegion::inside_lap),
                                         ehvalve::linearise(v, FlowRegion::beyond_lap), t);
  };
  // The nominal valve at the report's pressures: the default target, bit for bit the default
  // design.
  for (const double bar : {20.0, 100.0}) {
    const ValveParams<double> valve = ValveParams<double>{}.at_pressure_bar(bar);
    Verdict d;
    const auto p = ehvalve::design_digital_controller_params(valve, &d);
    REQUIRE(d.validation.ok());
    CHECK(d.margins_kept);
    CHECK(d.target.natural_frequency_hz == Approx(43.4).epsilon(1e-15));
    // The same controller: the same current, tick by tick, on a reading that moves.
    ehvalve::DigitalController<double> a(p), b(ehvalve::make_digital_controller_params(valve));
    a.reset_bumpless(0, 0, 1.5);
    b.reset_bumpless(0, 0, 1.5);
    int differ = 0;
    for (int k = 0; k < 2000; ++k) {
      const double r = 0.3e-3 * std::sin(2 * std::numbers::pi * 10 * k * 1e-4);
      const double v = 3300 * 0.9 * 0.3e-3 * std::sin(2 * std::numbers::pi * 10 * (k - 20) * 1e-4);
      const double ia = a.step(r, v), ib = b.step(r, v);
      differ += ia < ib || ia > ib ? 1 : 0;
    }
    CHECK(differ == 0);
  }
  // A heavier, softer valve on which 43.4 Hz misses the margins: the fastest ω_n that keeps them.
  {
    ValveParams<double> valve{};
    valve.spool.mass_kg = 0.25;
    valve.spool.natural_frequency_hz = 35;
    valve.spool.force_per_current_n_per_a = 50;
    REQUIRE_FALSE(margins_at(valve, 43.4).keeps({}));
    Verdict d;
    (void)ehvalve::design_digital_controller_params(valve, &d);
    REQUIRE(d.validation.ok());
    CHECK(d.margins_kept);
    ehvalve::Validation found;
    CHECK(d.target.natural_frequency_hz ==
          Approx(ehvalve::design_for_margins(valve, DigitalGainTarget<double>{}, {}, &found)
                     .natural_frequency_hz)
              .epsilon(0));
    CHECK(found.ok());
    CHECK_FALSE(margins_at(valve, d.target.natural_frequency_hz * 1.01).keeps({}));
  }
  // A light valve with an 80 Hz spring: slower targets ask for a negative K_dp slope, faster ones
  // lose the margins; the design takes the nearest valid one and says it misses them.
  {
    ValveParams<double> valve{};
    valve.spool.mass_kg = 0.05;
    valve.spool.natural_frequency_hz = 80;
    REQUIRE_FALSE(margins_at(valve, 43.4).gains_valid);
    Verdict d;
    const auto p = ehvalve::design_digital_controller_params(valve, &d);
    REQUIRE(d.validation.ok());  // the parameters are valid (positive slope, rate ≥ 0)
    CHECK(p.validate().ok());
    CHECK_FALSE(d.margins_kept);
    CHECK(d.margins.gains_valid);
    const double share = d.margins.worst_margin_ratio({});
    CHECK(share > 0.5);  // 57.4 Hz: GM 3.6 dB, PM 22°
    CHECK(share < 1);
    for (const double k : {1.01, 1.0 / 1.01, 1.1}) {
      const auto m = margins_at(valve, d.target.natural_frequency_hz * k);
      CHECK((!m.gains_valid || m.worst_margin_ratio({}) <= share));
    }
  }
  // A heavy, soft spool (10 kg, 5 Hz): valid gains only where the sampled loop is unstable.
  {
    ValveParams<double> valve{};
    valve.spool.mass_kg = 10;
    valve.spool.natural_frequency_hz = 5;
    Verdict d;
    (void)ehvalve::design_digital_controller_params(valve, &d);
    CHECK(d.validation.status == ehvalve::Status::unstable);
    CHECK(std::string(d.validation.field) == "natural_frequency_hz");
    CHECK_FALSE(d.margins.stable);
  }
  // A coil the supply cannot drive to the bias current: named, whatever the gains.
  {
    ValveParams<double> valve{};
    valve.regulator.resistance_ohm = 10;
    valve.regulator.inductance_h = 0.05;
    valve.regulator.supply_v = 12;
    Verdict d;
    (void)ehvalve::design_digital_controller_params(valve, &d);
    CHECK(d.validation.status == ehvalve::Status::out_of_range);
    CHECK(std::string(d.validation.field) == "regulator.supply_v");
    valve.regulator.supply_v = 15.01;  // R̂·I_0 = 15 V
    CHECK(ehvalve::design_valve_validation(valve).ok());
  }
}

TEST_CASE("a noisy LVDT slows the predictor as far as the margins stay kept, and no further",
          "[gain_design]") {
  using Verdict = ehvalve::DigitalDesignVerdict<double>;
  const auto chatter_of = [](const ValveParams<double>& valve, const auto& p) {
    return ehvalve::noise_to_current(p, valve.sensor.noise_density_m_per_sqrt_hz,
                                     valve.sensor.bandwidth_hz)
        .chatter_rms_a;
  };
  // The nominal LVDT (4.3 mA) and a 2x noisier one (8.6 mA): the default speed, unchanged.
  for (const double scale : {1.0, 2.0}) {
    ValveParams<double> valve{};
    valve.sensor.noise_density_m_per_sqrt_hz *= scale;
    Verdict d;
    const auto p = ehvalve::design_digital_controller_params(valve, &d);
    CHECK_FALSE(d.target.predictor_speed < 1.0);
    CHECK(d.noise_chatter_a == Approx(chatter_of(valve, p)).epsilon(1e-9));
    CHECK(d.noise_chatter_a < ehvalve::max_noise_chatter_a<double>);
  }
  // 5x: the margins are lost before the chatter bound is met; the design stops at the last
  // speed that keeps them, with less chatter than the default speed's.
  ValveParams<double> valve{};
  valve.sensor.noise_density_m_per_sqrt_hz *= 5;
  Verdict d;
  const auto p = ehvalve::design_digital_controller_params(valve, &d);
  REQUIRE(d.validation.ok());
  CHECK(d.margins_kept);
  CHECK(d.target.predictor_speed < 0.9);
  CHECK(d.target.predictor_speed > 0.7);
  CHECK(d.noise_chatter_a == Approx(chatter_of(valve, p)).epsilon(1e-9));
  DigitalGainTarget<double> faster = d.target, slower = d.target;
  faster.predictor_speed = 1;
  slower.predictor_speed *= 0.98;
  const auto at_default = ehvalve::make_digital_controller_params(valve, faster);
  CHECK(d.noise_chatter_a < 0.7 * chatter_of(valve, at_default));
  CHECK(d.noise_chatter_a > ehvalve::max_noise_chatter_a<double>);
  const auto v = ehvalve::drive_view(valve);
  CHECK_FALSE(ehvalve::digital_loop_margins(v, ehvalve::linearise(v, FlowRegion::inside_lap),
                                            ehvalve::linearise(v, FlowRegion::beyond_lap), slower)
                  .keeps({}));
  // The predictor in the parameters is the slowed one.
  CHECK(std::abs(p.predictor.l_a - at_default.predictor.l_a) >
        1e-6 * std::abs(at_default.predictor.l_a));
}

TEST_CASE("a coarse ADC slows the predictor as a noisy LVDT does; a fine one costs nothing",
          "[gain_design]") {
  using Verdict = ehvalve::DigitalDesignVerdict<double>;
  const auto design = [](int bits) {
    ValveParams<double> valve{};
    valve.sensor.resolution_v = 20.0 / std::pow(2.0, bits);  // over +-10 V
    Verdict d;
    (void)ehvalve::design_digital_controller_params(valve, &d);
    REQUIRE(d.validation.ok());
    REQUIRE(d.margins_kept);
    return d;
  };
  Verdict exact;
  (void)ehvalve::design_digital_controller_params(ValveParams<double>{}, &exact);
  // 12 bits (1.5 µm a step): 4.3 -> 5.1 mA, the default speed kept.
  const Verdict twelve = design(12);
  CHECK_FALSE(twelve.target.predictor_speed < 1.0);
  CHECK(twelve.noise_chatter_a == Approx(5.09e-3).epsilon(0.01));
  CHECK(twelve.noise_chatter_a > 1.15 * exact.noise_chatter_a);
  // 10 bits (5.9 µm): 11.8 mA at the default speed; slowed until it is within the bound.
  const Verdict ten = design(10);
  CHECK(ten.target.predictor_speed < 0.95);
  CHECK(ten.target.predictor_speed > 0.9);
  CHECK(ten.noise_chatter_a <= ehvalve::max_noise_chatter_a<double>);
  CHECK(ten.noise_chatter_a > 0.95 * ehvalve::max_noise_chatter_a<double>);
  ValveParams<double> valve{};
  valve.sensor.resolution_v = 20.0 / 1024;
  DigitalGainTarget<double> fast = ten.target;
  fast.predictor_speed = 1;
  const double at_default =
      ehvalve::noise_to_current(ehvalve::make_digital_controller_params(valve, fast), valve.sensor)
          .chatter_rms_a;
  INFO("10 bits at the default speed: " << at_default << " A");
  CHECK(at_default > 1.1 * ehvalve::max_noise_chatter_a<double>);
}

// What a drive runs at start-up: the tools' design, in float, on valves where it scans for the
// margins or slows its predictor, takes the choices the double design takes.
TEST_CASE("the design for a user's valve makes the same choices in float", "[gain_design]") {
  const auto both = [](auto&& edit) {
    ValveParams<double> vd{};
    ValveParams<float> vf{};
    edit(vd);
    edit(vf);
    ehvalve::DigitalDesignVerdict<double> d;
    ehvalve::DigitalDesignVerdict<float> f;
    (void)ehvalve::design_digital_controller_params(vd, &d);
    (void)ehvalve::design_digital_controller_params(vf, &f);
    CHECK(f.validation.ok() == d.validation.ok());
    CHECK(f.margins_kept == d.margins_kept);
    // The same scan step and predictor step (2 % apart); the figures to float's rounding
    // (measured within 1e-5).
    CHECK(double(f.target.natural_frequency_hz) ==
          Approx(d.target.natural_frequency_hz).epsilon(1e-4));
    CHECK(std::abs(double(f.target.predictor_speed) - d.target.predictor_speed) <= 1e-5);
    CHECK(double(f.margins.gain_margin_db) == Approx(d.margins.gain_margin_db).epsilon(1e-4));
    CHECK(double(f.margins.phase_margin_deg) == Approx(d.margins.phase_margin_deg).epsilon(1e-4));
    CHECK(double(f.noise_chatter_a) == Approx(d.noise_chatter_a).epsilon(1e-4));
    return d;
  };
  // A heavier, softer valve: the fastest ω_n that keeps the margins.
  const auto scanned = both([](auto& v) {
    using S = std::remove_cvref_t<decltype(v.tick_s)>;
    v.spool.mass_kg = S(0.25);
    v.spool.natural_frequency_hz = S(35);
    v.spool.force_per_current_n_per_a = S(50);
  });
  CHECK(scanned.target.natural_frequency_hz < 43);
  // A 5x noisier LVDT and a 10-bit ADC: the predictor slowed.
  const auto noisy = both([](auto& v) { v.sensor.noise_density_m_per_sqrt_hz *= 5; });
  CHECK(noisy.target.predictor_speed < 0.9);
  const auto coarse = both([](auto& v) {
    using S = std::remove_cvref_t<decltype(v.tick_s)>;
    v.sensor.resolution_v = S(20.0 / 1024);
  });
  CHECK(coarse.target.predictor_speed < 0.95);
}

TEMPLATE_TEST_CASE("the slowed low-noise predictor: speed 1 is the constant design exactly",
                   "[gain_design]", float, double) {
  using S = TestType;
  const auto same = [](S a, S b) { return !(a < b || a > b); };
  const auto fixed = ehvalve::low_noise_predictor_gains<S>();
  const auto one = ehvalve::low_noise_predictor_gains<S>(S(1));
  CHECK(same(one.beta, fixed.beta));
  CHECK(same(one.l_a, fixed.l_a));
  CHECK(same(one.m_a, fixed.m_a));
  CHECK(same(one.m_d[0], fixed.m_d[0]));
  // Slower: the design of the scaled complementary eigenvalues.
  const auto half = ehvalve::low_noise_predictor_gains<S>(S(0.5));
  std::array<S, 4> gamma = ehvalve::low_noise_complementary_eigenvalues<S>();
  for (S& g : gamma) g *= S(0.5);
  const auto direct = ehvalve::design_predictor(gamma, std::array<S, 1>{});
  REQUIRE(direct.ok());
  CHECK(same(half.beta, direct.gains.beta));
  CHECK(same(half.l_a, direct.gains.l_a));
  CHECK(same(half.m_a, direct.gains.m_a));
  CHECK_FALSE(same(half.l_a, fixed.l_a));
  DigitalGainTarget<S> too_slow;
  too_slow.predictor_speed = S(0.1);
  CHECK(too_slow.validate().status == ehvalve::Status::out_of_range);
  CHECK(std::string(too_slow.validate().field) == "predictor_speed");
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

namespace {
// The worst |dB| and phase excess (against the 10 Hz phase's delay) of r → x over 1-100 Hz on
// the linear loop with the back-EMF load.
template <class S, class P>
std::pair<double, double> loaded_worst(const ehvalve::LinearValve<S>& v, const P& p,
                                       const ehvalve::BackEmfLoad<S>& e) {
  const auto h = [&](double f) {
    return ehvalve::reference_to_position_response(v, p, S(f), ehvalve::ProportionalSlope::outer,
                                                   e);
  };
  const double delay = -static_cast<double>(std::arg(h(10.0))) / (2 * std::numbers::pi * 10);
  double db = 0, phase = 0;
  for (int k = 0; k < 40; ++k) {
    const double f = std::pow(100.0, k / 39.0);
    const auto x = h(f);
    double deg = static_cast<double>(std::arg(x)) * 180 / std::numbers::pi;
    if (deg > 10) deg -= 360;
    db = std::max(db, std::abs(20 * std::log10(static_cast<double>(std::abs(x)))));
    phase = std::max(phase, std::abs(deg + 360 * f * delay));
  }
  return {db, phase};
}
}  // namespace

namespace {
// The default design's first stage: its three fitted gains without the second stage's jerk lead.
template <class S>
auto three_gain_default(const ValveParams<S>& valve) {
  auto p = ehvalve::make_digital_controller_params(valve);
  p.reference.jerk_lead_s = S(0);
  p.reference.max_jerk_lead_m_per_s3 = S(0);
  return p;
}
}  // namespace

TEMPLATE_TEST_CASE(
    "the coil's back-EMF through the regulator loads the spool: the fit can take it in",
    "[gain_design]", float, double) {
  using S = TestType;
  const ValveParams<S> valve{};
  const auto v = ehvalve::linearise(ehvalve::drive_view(valve), FlowRegion::inside_lap);
  const auto e = ehvalve::back_emf_load(ehvalve::drive_view(valve));
  REQUIRE(!e.none());
  auto ideal = valve;
  ideal.inner_loop = ehvalve::InnerLoop::ideal;
  REQUIRE(ehvalve::back_emf_load(ideal).none());
  // loaded_valve folds Z(f) into the spring and damping: the spool's response at f is the loaded
  // one, φ/(m s² + β s + K + Z).
  const S f = S(70);
  const auto l = ehvalve::loaded_valve(v, e, f);
  const std::complex<S> s(S(0), S(2) * std::numbers::pi_v<S> * f);
  const auto direct =
      S(1) / (v.mass_kg * s * s + v.damping_n_s_per_m * s + v.stiffness_n_per_m + e.stiffness(f));
  const auto folded = S(1) / (l.mass_kg * s * s + l.damping_n_s_per_m * s + l.stiffness_n_per_m);
  REQUIRE(std::abs(direct - folded) <= S(1e-4) * std::abs(direct));
  // The default design's r → x (its three gains): the load takes 1.2 dB off at 100 Hz (3.65 →
  // 2.49 dB; the simulated regulated coil gives 2.45, 3.74 with its back-EMF removed:
  // docs/MODEL.md §9) and nearly nothing at 10 Hz.
  const auto p = three_gain_default(valve);
  const auto db = [&](double hz, const ehvalve::BackEmfLoad<S>& load) {
    return 20 * std::log10(static_cast<double>(std::abs(ehvalve::reference_to_position_response(
                    v, p, S(hz), ehvalve::ProportionalSlope::outer, load))));
  };
  CAPTURE(db(100, {}), db(100, e), db(10, {}), db(10, e));
  REQUIRE(db(100, {}) - db(100, e) > 1.0);
  REQUIRE(db(100, {}) - db(100, e) < 1.35);
  REQUIRE(std::abs(db(10, {}) - db(10, e)) < 0.05);
  // Fitted on the loaded loop, 1-55 Hz: the fit sees the load (its grid's error is the loaded
  // response's, 0.54 dB) and asks 8 % more acceleration feedforward (the load's added mass).
  auto q = p;
  ehvalve::FeedforwardFitBand<S> band;
  band.max_frequency_hz = S(55);
  const auto fit = ehvalve::fit_reference_feedforward(v, q, band, e);
  REQUIRE(fit.validation.ok());
  double worst_q = 0;
  for (int k = 0; k < 40; ++k) {
    const double hz = std::pow(55.0, k / 39.0);
    const auto h =
        ehvalve::reference_to_position_response(v, q, S(hz), ehvalve::ProportionalSlope::outer, e) /
        ehvalve::reference_filter_response(q.reference, S(hz), q.tick_s);
    worst_q = std::max(worst_q, std::abs(20 * std::log10(static_cast<double>(std::abs(h)))));
  }
  const double ratio =
      static_cast<double>(q.law.reference_acceleration / p.law.reference_acceleration);
  CAPTURE(worst_q, fit.max_error_db, ratio);
  REQUIRE(static_cast<double>(fit.max_error_db) == Approx(worst_q).margin(0.02));
  REQUIRE(ratio > 1.05);
  REQUIRE(ratio < 1.11);
}

TEMPLATE_TEST_CASE("a fourth feedforward term, the filter's jerk lead, flattens r → x to 100 Hz",
                   "[gain_design]", float, double) {
  using S = TestType;
  const ValveParams<S> valve{};
  const auto v = ehvalve::linearise(ehvalve::drive_view(valve), FlowRegion::inside_lap);
  const auto e = ehvalve::back_emf_load(ehvalve::drive_view(valve));
  const auto p = three_gain_default(valve);
  // The default's first stage (1-55 Hz, three terms): 2.5 dB off at 100 Hz on the loaded loop.
  const auto base = loaded_worst(v, p, e);
  CAPTURE(base.first, base.second);
  REQUIRE(base.first > 2.3);
  // Three terms over 1-100 Hz, the filter in the target, leave 1.8 dB; four leave 0.51 dB, 7.5°.
  ehvalve::FeedforwardFitBand<S> band;
  band.through_filter = true;
  auto three = p, four = p;
  REQUIRE(ehvalve::fit_reference_feedforward(v, three, band, e).validation.ok());
  band.jerk_lead = true;
  REQUIRE(ehvalve::fit_reference_feedforward(v, four, band, e).validation.ok());
  const auto w3 = loaded_worst(v, three, e), w4 = loaded_worst(v, four, e);
  CAPTURE(w3.first, w3.second, w4.first, w4.second, four.reference.jerk_lead_s);
  REQUIRE(w3.first > 1.5);
  REQUIRE(w4.first < 0.6);
  REQUIRE(w4.second < 8.0);
  REQUIRE(four.reference.jerk_lead_s > S(1e-3));
  REQUIRE(four.reference.validate(four.tick_s).ok());
  // A weight of one anywhere is no weight.
  auto weighted = p, unweighted = p;
  ehvalve::FeedforwardFitBand<S> w1;
  w1.full_weight_max_hz = S(55);
  REQUIRE(ehvalve::fit_reference_feedforward(v, weighted, w1, e).validation.ok());
  REQUIRE(ehvalve::fit_reference_feedforward(v, unweighted, ehvalve::FeedforwardFitBand<S>{}, e)
              .validation.ok());
  REQUIRE(static_cast<double>(weighted.law.reference_jerk) ==
          Approx(static_cast<double>(unweighted.law.reference_jerk)).margin(0));
  w1.upper_weight = S(0);
  REQUIRE(ehvalve::fit_reference_feedforward(v, weighted, w1, e).validation.status ==
          ehvalve::Status::out_of_range);
  // The second stage keeps the default's three gains (a triangle's corner sees them, the lead
  // bounded) and fits the lead alone: 1.06 dB and 5° on the loaded loop (on the simulated valve,
  // friction and dead band in it, 1.5 dB: docs/MODEL.md §9).
  auto s = p;
  REQUIRE(ehvalve::fit_small_signal_lead(valve, s).validation.ok());
  REQUIRE(static_cast<double>(s.law.reference_rate) ==
          Approx(static_cast<double>(p.law.reference_rate)).margin(0));
  REQUIRE(static_cast<double>(s.law.reference_acceleration) ==
          Approx(static_cast<double>(p.law.reference_acceleration)).margin(0));
  REQUIRE(static_cast<double>(s.law.reference_jerk) ==
          Approx(static_cast<double>(p.law.reference_jerk)).margin(0));
  const auto w2 = loaded_worst(v, s, e);
  CAPTURE(w2.first, w2.second, s.reference.jerk_lead_s, s.reference.max_jerk_lead_m_per_s3);
  REQUIRE(w2.first < 1.15);
  REQUIRE(w2.second < 6.0);
  REQUIRE(s.reference.jerk_lead_s > S(1e-3));
  REQUIRE(s.reference.max_jerk_lead_m_per_s3 > S(0));
  REQUIRE(s.reference.validate(s.tick_s).ok());
  // The default design is that second stage on its three gains.
  const auto d = ehvalve::make_digital_controller_params(valve);
  REQUIRE(static_cast<double>(d.reference.jerk_lead_s) ==
          Approx(static_cast<double>(s.reference.jerk_lead_s)).epsilon(1e-6));
  REQUIRE(static_cast<double>(d.reference.max_jerk_lead_m_per_s3) ==
          Approx(static_cast<double>(s.reference.max_jerk_lead_m_per_s3)).epsilon(1e-6));
}
