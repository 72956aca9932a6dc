#include <cmath>
#include <numbers>
#include <string>

#include <catch2/catch.hpp>

#include <ehvalve/control/controller_concepts.hpp>
#include <ehvalve/control/dead_band_compensation.hpp>
#include <ehvalve/plant/play_operator.hpp>

#include "support/allocation_counter.hpp"

using ehvalve::DitherCompensation;
using ehvalve::NoDeadBandCompensation;
using ehvalve::PlayInverse;
using ehvalve::SteepProportionalGain;

static_assert(ehvalve::DeadBandCompensator<NoDeadBandCompensation<float>, float>);
static_assert(ehvalve::DeadBandCompensator<SteepProportionalGain<double>, double>);
static_assert(ehvalve::DeadBandCompensator<PlayInverse<float>, float>);
static_assert(ehvalve::DeadBandCompensator<DitherCompensation<double>, double>);
static_assert(!ehvalve::DeadBandCompensator<PlayInverse<float>, double>);  // one scalar

TEMPLATE_TEST_CASE(
    "the play inverse makes the dead band transparent after each turn of the current",
    "[dead_band_compensation]", float, double) {
  using S = TestType;
  typename PlayInverse<S>::Params p;  // w = 0.3 A, transition 0.01 A
  PlayInverse<S> comp(p, S(1e-4));
  ehvalve::PlayOperator<S> dead_band(S(0.3), S(1.5) - S(0.15));
  comp.reset(S(1.5));
  const S amplitude = S(0.05);  // a small signal: 0.1 A peak to peak, a third of the band
  S worst = S(0);
  REQUIRE(ehvalve::test::allocations_during([&] {
            for (int k = 0; k < 4000; ++k) {
              const S u = S(1.5) + amplitude * static_cast<S>(
                                                   std::sin(2 * std::numbers::pi * 10 * k * 1e-4));
              const S out = dead_band.step(comp.demand_a(u));
              // Once the current has moved by more than the 10 mA transition after a turn, the
              // output is u.
              const double phase = std::fmod(10 * k * 1e-4, 1.0);
              const bool near_turn = std::abs(phase - 0.25) < 0.12 || std::abs(phase - 0.75) < 0.12;
              if (!near_turn) worst = std::max(worst, std::abs(out - u));
            }
          }) == 0);
  REQUIRE(worst < S(1e-5));
  // Without compensation the same signal never leaves the band: the output would not move.
}

TEMPLATE_TEST_CASE("the compensation is odd in the direction, bounded by w/2, and continuous",
                   "[dead_band_compensation]", float, double) {
  using S = TestType;
  typename PlayInverse<S>::Params p;
  PlayInverse<S> comp(p, S(1e-4));
  comp.reset(S(1));
  REQUIRE(comp.step(S(1)) == Approx(0.15));  // at rest after a rise: +w/2
  S previous = comp.step(S(1));
  const S du = S(1e-4);
  for (int k = 1; k <= 300; ++k) {  // fall by 30 mA: through the 10 mA transition to -w/2
    const S c = comp.step(S(1) - du * S(k));
    REQUIRE(std::abs(c) <= S(0.15) * S(1.0001));
    // Slope bounded by 1.5·(w/2)·2/ε = 45: each 0.1 mA step moves it by at most 4.5 mA.
    REQUIRE(std::abs(c - previous) <= S(45) * du * S(1.01));
    previous = c;
  }
  REQUIRE(previous == Approx(-0.15));
  // Without a policy the demand is u itself, and so under the steep K_dp (it acts on K_dp alone).
  NoDeadBandCompensation<S> off({}, S(1e-4));
  REQUIRE(off.demand_a(S(2)) == Approx(2).margin(0));
  SteepProportionalGain<S> steep({}, S(1e-4));
  REQUIRE(steep.demand_a(S(2)) == Approx(2).margin(0));
  REQUIRE(off.reset_for_output(S(1.2)) == Approx(1.2).margin(0));
  // At rest after a rise, the play inverse adds +w/2: the u for a demand i is i - w/2.
  REQUIRE(comp.reset_for_output(S(1.2)) == Approx(1.05));
  REQUIRE(comp.demand_a(S(1.05)) == Approx(1.2));
  p.transition_width_a = S(0);
  REQUIRE(std::string(p.validate().field) == "transition_width_a");
}

TEMPLATE_TEST_CASE("under dither the dead band's output follows the law's current within a - w/2",
                   "[dead_band_compensation]", float, double) {
  using S = TestType;
  typename DitherCompensation<S>::Params p;
  REQUIRE(p.validate().ok());  // the default: 1.75·w/2
  p.dither = {20, S(0.2)};
  REQUIRE(p.validate().ok());
  DitherCompensation<S> comp(p, S(1e-4));
  // At rest u sits w/2 below the demand (the dither's centre; its first sample is its zero).
  REQUIRE(comp.reset_for_output(S(1.5)) == Approx(1.5 - 0.15));
  REQUIRE(comp.dither_a() == Approx(0).margin(0));
  ehvalve::PlayOperator<S> dead_band(S(0.3), S(1.5) - S(0.15));
  S worst = S(0), worst_without = S(0);
  ehvalve::PlayOperator<S> undithered(S(0.3), S(1.5) - S(0.15));
  REQUIRE(ehvalve::test::allocations_during([&] {
            for (int k = 0; k < 4000; ++k) {
              // The same small signal as above, centred where the play's output sits.
              const S u = S(1.5) - S(0.15) +
                          S(0.05) * static_cast<S>(std::sin(2 * std::numbers::pi * 10 * k * 1e-4));
              const S out = dead_band.step(comp.demand_a(u));
              REQUIRE(comp.dither_a() >= S(-0.2) * S(1.0001));
              if (k >= 20) worst = std::max(worst, std::abs(out - u));
              worst_without = std::max(worst_without, std::abs(undithered.step(u) - u));
            }
          }) == 0);
  REQUIRE(worst <= S(0.05) + S(4 * 0.2 / 20));  // a - w/2, plus one tick's step of the triangle
  REQUIRE(worst_without > S(0.04));             // undithered, the play never moves for this signal
  p.dither.amplitude_a = S(0.14);               // below w/2: the play would stick
  REQUIRE(std::string(p.validate().field) == "dither.amplitude_a");
}

TEMPLATE_TEST_CASE("the steep proportional gain reshapes K_dp so that its step supplies w/2",
                   "[dead_band_compensation]", float, double) {
  using S = TestType;
  typename SteepProportionalGain<S>::Params p;
  const ehvalve::TwoSlopeGainParams<S> base{S(4), S(4), S(0.01)};
  const S b = S(282), ks = S(3300);
  const auto kp = SteepProportionalGain<S>::proportional_gain(p, base, b, ks);
  // In current: b·step/K_s = w/2.
  REQUIRE(b * kp.step_v() / ks == Approx(0.15).epsilon(1e-5));
  REQUIRE(kp.outer_slope == Approx(4).margin(0));
  REQUIRE(PlayInverse<S>::proportional_gain({}, base, b, ks).inner_slope == Approx(4).margin(0));
  REQUIRE(DitherCompensation<S>::proportional_gain({}, base, b, ks).inner_slope ==
          Approx(4).margin(0));
  p.knee_v = S(0);
  REQUIRE(std::string(p.validate().field) == "knee_v");
}
