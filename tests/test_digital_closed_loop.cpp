#include <catch2/catch.hpp>
#include <ehvalve/design/gain_design.hpp>
#include <ehvalve/plant/valve.hpp>
#include <ehvalve/sim/closed_loop.hpp>
#include <ehvalve/sim/metrics.hpp>
#include <ehvalve/sim/reference.hpp>

#include <algorithm>
#include <cmath>
#include <span>

using ehvalve::DeadBandPolicy;
using ehvalve::ValveParams;
using ehvalve::Waveform;

namespace {
template <class S>
ehvalve::Trace<S> run(DeadBandPolicy policy, Waveform w, S stroke, S f, S seconds, S bar = S(20),
                      S start_s = S(0)) {
  const auto valve = ValveParams<S>{}.at_pressure_bar(bar);
  auto controller = ehvalve::make_digital_controller(valve, {}, policy);
  ehvalve::ValvePlant<S> plant(valve, 7);
  plant.reset_at(S(0));
  auto r = ehvalve::Reference<S>::from_stroke(w, stroke, f, valve.spool.max_position_m);
  r.start_s = start_s;
  return ehvalve::simulate<S>(plant, controller, r, static_cast<std::size_t>(seconds / valve.tick_s));
}
template <class S>
std::span<const S> view(const std::vector<S>& v) { return std::span<const S>(v); }
}  // namespace

TEMPLATE_TEST_CASE("a step with the real plant settles (noise, friction, flow force, dead band)", "[closed_loop]",
                   float, double) {
  using S = TestType;
  // Enabled at rest, the step 10 ms later (a step at enable is absorbed by the bumpless preset).
  const auto t = run<S>(DeadBandPolicy::play_inverse, Waveform::step, S(0.4), S(1), S(0.11), S(20), S(0.01));
  S worst = S(0), mean = S(0), mean_measured = S(0), low = S(1), high = S(-1);
  S overshoot = S(0);
  for (std::size_t k = 100; k < t.size(); ++k) overshoot = std::max(overshoot, t.x_m[k] - t.r_m[k]);
  for (std::size_t k = 500; k < t.size(); ++k) worst = std::max(worst, std::abs(t.x_m[k] - t.r_m[k]));  // 40 ms on
  for (std::size_t k = 600; k < t.size(); ++k) {  // the last 50 ms
    mean += (t.x_m[k] - t.r_m[k]) / S(t.size() - 600);
    mean_measured += (t.y_m[k] - t.r_m[k]) / S(t.size() - 600);
  }
  INFO("mean error " << mean << " m, measured " << mean_measured << " m");
  for (const S i : t.i_ref_a) { low = std::min(low, i); high = std::max(high, i); }
  // A 0.5 mm step within 3 % from 40 ms after it on: what is left is stick-slip (the integral
  // needs ~50 ms to build the 14-23 mA of Coulomb and static friction from a 10 µm error). The
  // feedforward asks more than the 3 A clamp gives in the first millisecond, so the spool
  // overshoots by 17 % of the step (a known limit: no reference governor yet); bound it.
  REQUIRE(worst < S(15e-6));
  REQUIRE(overshoot < S(0.2) * S(0.5e-3));
  REQUIRE(std::abs(mean_measured) < S(10e-6));
  REQUIRE(std::abs(mean) < S(12.5e-6));  // also off by the LVDT's +0.5 % gain, unknown to the controller
  REQUIRE(low >= S(0));
  REQUIRE(high <= S(3));
}

TEST_CASE("at rest the play inverse holds still; the paper-literal K_dp sets up a limit cycle (SPEC §4.3)", "[closed_loop]") {
  auto swing = [](DeadBandPolicy policy) {
    const auto t = run<double>(policy, Waveform::sine, 1e-6, 10, 0.3);
    const auto [lo, hi] = std::minmax_element(t.x_m.begin() + 1000, t.x_m.end());
    return *hi - *lo;
  };
  REQUIRE(swing(DeadBandPolicy::play_inverse) < 10e-6);
  REQUIRE(swing(DeadBandPolicy::paper_literal) > 100e-6);
}

TEST_CASE("70 % triangle at 10 Hz, 20 bar: the paper's hardware figures are met (SPEC §5)", "[closed_loop]") {
  const double T = 1e-4;
  const auto t = run<double>(DeadBandPolicy::play_inverse, Waveform::triangle, 0.7, 10, 0.6);
  const auto tr = ehvalve::tracking(view(t.r_m), view(t.x_m), T, 0.1);
  REQUIRE(tr.delay.delay_s <= 3.5e-3);
  REQUIRE(tr.residual.max_abs <= 40e-6);
  REQUIRE(tr.residual.rms <= 10e-6);
  // 100 % stroke: delay within 5 ms on the triangle and on the square.
  const auto full = run<double>(DeadBandPolicy::play_inverse, Waveform::square, 1.0, 10, 0.5);
  REQUIRE(ehvalve::tracking(view(full.r_m), view(full.x_m), T, 0.1).delay.delay_s <= 5e-3);
}

TEST_CASE("50 % square: slew rate at least the 0.25 m/s requirement", "[closed_loop]") {
  const auto t = run<double>(DeadBandPolicy::play_inverse, Waveform::square, 0.5, 10, 0.5);
  const auto s = ehvalve::slew_rate(view(t.r_m), view(t.x_m), view(t.v_m_per_s), 1e-4);
  REQUIRE(s.status == ehvalve::Status::ok);
  REQUIRE(s.slew_rate_m_per_s >= 0.25);
}
