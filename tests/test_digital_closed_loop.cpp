#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <span>
#include <thread>
#include <vector>

#include <catch2/catch.hpp>

#include <ehvalve/design/gain_design.hpp>
#include <ehvalve/plant/valve.hpp>
#include <ehvalve/sim/closed_loop.hpp>
#include <ehvalve/sim/controllers.hpp>
#include <ehvalve/sim/current_metrics.hpp>
#include <ehvalve/sim/metrics.hpp>
#include <ehvalve/sim/reference.hpp>

using ehvalve::DeadBandPolicy;
using ehvalve::ValveParams;
using ehvalve::Waveform;

namespace {
template <class S>
ehvalve::Trace<S> run(DeadBandPolicy policy, Waveform w, S stroke, S f, S seconds, S bar = S(20),
                      S start_s = S(0)) {
  const auto valve = ValveParams<S>{}.at_pressure_bar(bar);
  // The policy picks the controller's type: DigitalController<S, DeadBand>.
  return ehvalve::with_dead_band_policy<S>(policy, [&](auto dead_band) {
    using DeadBand = typename decltype(dead_band)::type;
    auto controller =
        ehvalve::make_digital_controller<ehvalve::DigitalController<S, DeadBand>>(valve);
    ehvalve::ValvePlant<S> plant(valve, 7);
    plant.reset_at(S(0));
    auto r = ehvalve::Reference<S>::from_stroke(w, stroke, f, valve.spool.max_position_m);
    r.start_s = start_s;
    return ehvalve::simulate<S>(plant, controller, r,
                                static_cast<std::size_t>(seconds / valve.tick_s));
  });
}
template <class S>
std::span<const S> view(const std::vector<S>& v) {
  return std::span<const S>(v);
}
}  // namespace

TEMPLATE_TEST_CASE(
    "a step with the real plant settles (noise, friction, flow force, dead band, coil)",
    "[closed_loop]", float, double) {
  using S = TestType;
  // Enabled at rest, the step 10 ms later (a step at enable is absorbed by the bumpless preset).
  const auto t =
      run<S>(DeadBandPolicy::dither, Waveform::step, S(0.4), S(1), S(0.11), S(20), S(0.01));
  S worst = S(0), mean = S(0), mean_measured = S(0), low = S(1), high = S(-1);
  S overshoot = S(0);
  for (std::size_t k = 100; k < t.size(); ++k) overshoot = std::max(overshoot, t.x_m[k] - t.r_m[k]);
  for (std::size_t k = 500; k < t.size(); ++k)
    worst = std::max(worst, std::abs(t.x_m[k] - t.r_m[k]));  // 40 ms on
  for (std::size_t k = 600; k < t.size(); ++k) {             // the last 50 ms
    mean += (t.x_m[k] - t.r_m[k]) / S(t.size() - 600);
    mean_measured += (t.y_m[k] - t.r_m[k]) / S(t.size() - 600);
  }
  INFO("worst " << worst << " m, overshoot " << overshoot << " m, mean error " << mean
                << " m, measured " << mean_measured << " m");
  for (const S i : t.i_ref_a) {
    low = std::min(low, i);
    high = std::max(high, i);
  }
  // A 0.5 mm step: the feedforward asks more than the 3 A clamp and the coil's voltage give in the
  // first milliseconds, so the spool overshoots (a known limit: no reference governor yet).
  REQUIRE(worst < S(50e-6));
  REQUIRE(overshoot < S(130e-6));
  REQUIRE(std::abs(mean_measured) < S(12e-6));
  REQUIRE(std::abs(mean) <
          S(14e-6));  // also off by the LVDT's +0.5 % gain, unknown to the controller
  REQUIRE(low >= S(0));
  REQUIRE(high <= S(3));
}

namespace {
// The chatter figure (sim/current_metrics.hpp) after the first period, and the share of plant
// steps whose coil voltage was at the supply's limit.
double chatter_a(const ehvalve::Trace<double>& t) {
  return ehvalve::current_chatter_rms_a<double>(t.i_ref_a, t.dither_a, 1000);
}
double saturated_share(const ehvalve::Trace<double>& t) {
  double sum = 0;
  for (std::size_t k = 1000; k < t.size(); ++k) sum += t.voltage_saturated[k];
  return sum / static_cast<double>(t.size() - 1000);
}
}  // namespace

TEST_CASE("at rest the dither holds still and calm; the play inverse holds but chatters",
          "[closed_loop]") {
  struct Rest {
    double swing_m, chatter_a, worst_m;
  };
  auto rest = [](DeadBandPolicy policy) {
    const auto t = run<double>(policy, Waveform::sine, 1e-6, 10, 0.3);
    const auto [lo, hi] = std::minmax_element(t.x_m.begin() + 1000, t.x_m.end());
    double worst = 0;
    for (std::size_t k = 1000; k < t.size(); ++k)
      worst = std::max(worst, std::abs(t.x_m[k] - t.r_m[k]));
    return Rest{*hi - *lo, chatter_a(t), worst};
  };
  const Rest dither = rest(DeadBandPolicy::dither), inverse = rest(DeadBandPolicy::play_inverse),
             literal = rest(DeadBandPolicy::paper_literal);
  INFO("at rest, peak to peak and chatter: dither "
       << dither.swing_m << " m, " << dither.chatter_a << " A; play inverse " << inverse.swing_m
       << " m, " << inverse.chatter_a << " A; paper " << literal.swing_m << " m, off by up to "
       << literal.worst_m << " m");
  REQUIRE(dither.swing_m < 7e-6);
  REQUIRE(dither.chatter_a < 5.5e-3);
  REQUIRE(inverse.chatter_a > 0.08);  // its noise-driven toggling: no current a coil follows
  // (Paper-literal K_dp, which cycled with Table 2's predictor, holds at rest with this design:
  // printed above, not asserted.)
}

TEST_CASE("70 % triangle at 10 Hz, 20 bar, regulated coil: the figures the README reports",
          "[closed_loop]") {
  const double T = 1e-4;
  const auto t = run<double>(DeadBandPolicy::dither, Waveform::triangle, 0.7, 10, 0.6);
  const auto tr = ehvalve::tracking(view(t.r_m), view(t.x_m), T, 0.1);
  INFO("delay " << tr.delay.delay_s << " s, max " << tr.residual.max_abs << " m, RMS "
                << tr.residual.rms << " m, chatter " << chatter_a(t) << " A, saturated "
                << saturated_share(t));
  // The coil-shaped reference (docs/MODEL.md §4.3) adds 0.8 ms of delay to the 1.6 ms of the
  // slew-limited one; with the 1-55 Hz feedforward fit the loop no longer rings after a corner,
  // and the small-signal jerk lead took max |η| from 33 to 27.5 µm here.
  REQUIRE(tr.delay.delay_s <= 2.55e-3);
  REQUIRE(tr.residual.max_abs <= 30e-6);
  REQUIRE(tr.residual.rms <= 9.5e-6);
  REQUIRE(chatter_a(t) <= 6e-3);  // the coil can follow it: below the 10 mA bound
  REQUIRE(saturated_share(t) <= 0.005);
  // 100 % stroke: Table 3's delay (on the triangle) within 5 ms; a full-stroke square's fitted
  // delay, which the reference's acceleration limit and the coil's voltage set, is 6.45 ms (not a
  // Table 3 figure).
  const auto triangle = run<double>(DeadBandPolicy::dither, Waveform::triangle, 1.0, 10, 0.5);
  REQUIRE(ehvalve::tracking(view(triangle.r_m), view(triangle.x_m), T, 0.1).delay.delay_s <=
          2.55e-3);
  const auto full = run<double>(DeadBandPolicy::dither, Waveform::square, 1.0, 10, 0.5);
  REQUIRE(ehvalve::tracking(view(full.r_m), view(full.x_m), T, 0.1).delay.delay_s <= 6.7e-3);
}

TEST_CASE("50 % square: slew rate at least the 0.25 m/s requirement, from a current a coil follows",
          "[closed_loop]") {
  const auto t = run<double>(DeadBandPolicy::dither, Waveform::square, 0.5, 10, 0.5);
  const auto s = ehvalve::slew_rate(view(t.r_m), view(t.x_m), view(t.v_m_per_s), 1e-4);
  INFO("slew " << s.slew_rate_m_per_s << " m/s, chatter " << chatter_a(t) << " A");
  REQUIRE(s.status == ehvalve::Status::ok);
  REQUIRE(s.slew_rate_m_per_s >= 0.29);
  // The coil-shaped reference: each step a move the coil can follow (60 mA with the slew limit
  // alone, docs/MODEL.md §9).
  REQUIRE(chatter_a(t) <= 9.5e-3);
}

TEST_CASE("5 % sine, 1-100 Hz, closed loop on the regulated coil: the magnitude the README reports",
          "[closed_loop]") {
  double worst_low_db = 0, worst_db = 0;
  for (const double f : {1.0, 3.0, 5.0, 10.0, 20.0, 40.0, 70.0, 100.0}) {
    const auto valve = ValveParams<double>{};
    auto controller = ehvalve::make_digital_controller(valve);
    ehvalve::ValvePlant<double> plant(valve, 3);
    plant.reset_at(0);
    const auto r = ehvalve::Reference<double>::from_stroke(Waveform::sine, 0.05, f,
                                                           valve.spool.max_position_m);
    const double settle = std::max(0.1, 3 / f), seconds = settle + std::max(0.1, 2 / f);
    const auto t =
        ehvalve::simulate<double>(plant, controller, r, static_cast<std::size_t>(seconds / 1e-4));
    const auto fp = ehvalve::frequency_point(view(t.r_m), view(t.x_m), 1e-4, f);
    REQUIRE(fp.status == ehvalve::Status::ok);
    const double db = std::abs(20 * std::log10(fp.magnitude));
    INFO(f << " Hz: " << db << " dB");
    worst_db = std::max(worst_db, db);
    if (f <= 10) worst_low_db = std::max(worst_low_db, db);
  }
  INFO("worst " << worst_db << " dB, up to 10 Hz " << worst_low_db << " dB");
  // Up to 10 Hz the spool never leaves the Stribeck region: the friction feedforward smoothed
  // over the dither's ripple keeps it flat (3.7 dB at 4 Hz with the block's 0.1 mm/s).
  CHECK(worst_low_db <= 0.2);
  // NOT the ±1 dB requirement (1.5 dB, 3.1 before the jerk lead): docs/MODEL.md §9 says what
  // limits it.
  CHECK(worst_db <= 1.7);
}

namespace {
// The controller as flashed: designed and run in float, seen by the double plant.
struct FloatController {
  ehvalve::DigitalController<float> c;
  double step(double r_m, double y_v) { return double(c.step(float(r_m), float(y_v))); }
  [[nodiscard]] double dither_a() const { return double(c.dither_a()); }
  void reset_bumpless(double r_m, double y_v, double i_a) {
    c.reset_bumpless(float(r_m), float(y_v), float(i_a));
  }
};
}  // namespace

TEST_CASE("in float, as flashed, the controller gives the double's figures on the same plant",
          "[closed_loop]") {
  // The report runs the double controller; the drive runs the float one, designed on it. Over
  // 0.6 s of the 70 % triangle the two agree to about 2e-4 of each figure (rounding only: the
  // integral, the predictor's state and the design keep their digits in float).
  for (const double bar : {20.0, 100.0}) {
    const auto valve = ValveParams<double>{}.at_pressure_bar(bar);
    const auto r = ehvalve::Reference<double>::from_stroke(Waveform::triangle, 0.7, 10,
                                                           valve.spool.max_position_m);
    const auto figures = [&](auto& controller) {
      ehvalve::ValvePlant<double> plant(valve, 1);
      plant.reset_at(0);
      const auto t = ehvalve::simulate<double>(plant, controller, r, 6000);
      const auto tr = ehvalve::tracking(view(t.r_m), view(t.x_m), 1e-4, 0.1);
      return std::array<double, 4>{tr.delay.delay_s, tr.residual.max_abs, tr.residual.rms,
                                   chatter_a(t)};
    };
    ehvalve::DigitalController<double> in_double(ehvalve::designed_digital_params(valve));
    FloatController in_float{ehvalve::DigitalController<float>(
        ehvalve::designed_digital_params(ValveParams<float>{}.at_pressure_bar(float(bar))))};
    const auto d = figures(in_double), f = figures(in_float);
    for (std::size_t k = 0; k < d.size(); ++k) {
      INFO(bar << " bar, figure " << k << " (delay, max, RMS, chatter): double " << d[k]
               << ", float " << f[k]);
      CHECK(std::abs(f[k] - d[k]) <= 1e-3 * d[k]);
    }
  }
}

TEST_CASE("the tools' design cache gives the design it would make, past its size, from two threads",
          "[closed_loop]") {
  // Nine design valves for a cache of eight: each asked twice per thread, in opposite orders, so
  // that entries are evicted and made again while the other thread reads.
  std::vector<ValveParams<double>> valves;
  for (int bar = 0; bar <= 80; bar += 10)
    valves.push_back(ValveParams<double>{}.at_pressure_bar(bar));
  std::vector<ehvalve::DigitalDesignVerdict<double>> direct(valves.size());
  std::vector<ehvalve::DigitalController<double>::Params> params;
  for (std::size_t i = 0; i < valves.size(); ++i)
    params.push_back(ehvalve::design_digital_controller_params(valves[i], &direct[i]));
  // The same controller: the same current, tick by tick, on a reading that moves.
  const auto same = [](const auto& p, const auto& q) {
    ehvalve::DigitalController<double> a(p), b(q);
    a.reset_bumpless(0, 0, 1.5);
    b.reset_bumpless(0, 0, 1.5);
    for (int k = 0; k < 500; ++k) {
      const double r = 0.3e-3 * std::sin(2 * std::numbers::pi * 10 * k * 1e-4);
      const double v = 3300 * 0.9 * 0.3e-3 * std::sin(2 * std::numbers::pi * 10 * (k - 20) * 1e-4);
      const double ia = a.step(r, v), ib = b.step(r, v);
      if (ia < ib || ia > ib) return false;
    }
    return true;
  };
  std::array<int, 2> wrong{};
  const auto ask = [&](int thread) {
    for (int pass = 0; pass < 2; ++pass) {
      for (std::size_t n = 0; n < valves.size(); ++n) {
        const std::size_t i = thread == 0 ? n : valves.size() - 1 - n;
        ehvalve::DigitalDesignVerdict<double> verdict;
        const auto p = ehvalve::designed_digital_params(valves[i], &verdict);
        const auto equal = [](double a, double b) { return !(a < b || a > b); };
        const bool agrees =
            verdict.margins_kept == direct[i].margins_kept &&
            equal(verdict.target.natural_frequency_hz, direct[i].target.natural_frequency_hz) &&
            equal(verdict.margins.gain_margin_db, direct[i].margins.gain_margin_db) &&
            equal(verdict.margins.phase_margin_deg, direct[i].margins.phase_margin_deg) &&
            same(p, params[i]);
        wrong[static_cast<std::size_t>(thread)] += agrees ? 0 : 1;
      }
    }
  };
  std::thread other(ask, 1);
  ask(0);
  other.join();
  CHECK(wrong[0] == 0);
  CHECK(wrong[1] == 0);
  // Distinct valves give distinct designs (the cache does not answer one for another).
  CHECK_FALSE(same(params[2], params[8]));
}
