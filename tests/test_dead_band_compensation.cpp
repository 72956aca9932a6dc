#include <cmath>
#include <numbers>
#include <string>

#include <catch2/catch.hpp>

#include <ehvalve/control/dead_band_compensation.hpp>
#include <ehvalve/plant/play_operator.hpp>

#include "support/allocation_counter.hpp"

using ehvalve::DeadBandCompensation;
using ehvalve::DeadBandCompensationParams;
using ehvalve::DeadBandPolicy;

TEMPLATE_TEST_CASE(
    "the play inverse makes the dead band transparent after each turn of the current",
    "[dead_band_compensation]", float, double) {
  using S = TestType;
  DeadBandCompensationParams<S> p;  // w = 0.3 A, transition 0.01 A
  DeadBandCompensation<S> comp(p, S(1e-4));
  ehvalve::PlayOperator<S> dead_band(S(0.3), S(1.5) - S(0.15));
  comp.reset(S(1.5));
  const S amplitude = S(0.05);  // a small signal: 0.1 A peak to peak, a third of the band
  S worst = S(0);
  REQUIRE(ehvalve::test::allocations_during([&] {
            for (int k = 0; k < 4000; ++k) {
              const S u = S(1.5) + amplitude * static_cast<S>(
                                                   std::sin(2 * std::numbers::pi * 10 * k * 1e-4));
              const S out = dead_band.step(u + comp.step(u));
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
  DeadBandCompensationParams<S> p;
  DeadBandCompensation<S> comp(p, S(1e-4));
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
  p.policy = DeadBandPolicy::none;
  DeadBandCompensation<S> off(p, S(1e-4));
  REQUIRE(off.step(S(2)) == Approx(0).margin(0));
}

TEMPLATE_TEST_CASE("under dither the dead band's output follows the law's current within a - w/2",
                   "[dead_band_compensation]", float, double) {
  using S = TestType;
  DeadBandCompensationParams<S> p;
  p.policy = DeadBandPolicy::dither;
  p.dither = {20, S(0.2)};
  REQUIRE(p.validate().ok());
  DeadBandCompensation<S> comp(p, S(1e-4));
  REQUIRE(comp.centre_offset_a() == Approx(0.15));
  comp.reset(S(1.5));
  ehvalve::PlayOperator<S> dead_band(S(0.3), S(1.5) - S(0.15));
  S worst = S(0), worst_without = S(0);
  ehvalve::PlayOperator<S> undithered(S(0.3), S(1.5) - S(0.15));
  REQUIRE(ehvalve::test::allocations_during([&] {
            for (int k = 0; k < 4000; ++k) {
              // The same small signal as above, centred where the play's output sits.
              const S u = S(1.5) - S(0.15) +
                          S(0.05) * static_cast<S>(std::sin(2 * std::numbers::pi * 10 * k * 1e-4));
              const S out = dead_band.step(u + comp.step(u));
              REQUIRE(comp.dither_a() >= S(-0.2) * S(1.0001));
              if (k >= 20) worst = std::max(worst, std::abs(out - u));
              worst_without = std::max(worst_without, std::abs(undithered.step(u) - u));
            }
          }) == 0);
  REQUIRE(worst <= S(0.05) + S(4 * 0.2 / 20));  // a - w/2, plus one tick's step of the triangle
  REQUIRE(worst_without > S(0.04));             // undithered, the play never moves for this signal
}

TEMPLATE_TEST_CASE("paper_literal reshapes K_dp so that its step supplies w/2",
                   "[dead_band_compensation]", float, double) {
  using S = TestType;
  DeadBandCompensationParams<S> p;
  p.policy = DeadBandPolicy::paper_literal;
  const ehvalve::TwoSlopeGainParams<S> base{S(4), S(4), S(0.01)};
  const S b = S(282), ks = S(3300);
  const auto kp = ehvalve::proportional_gain_under(p, base, b, ks);
  // In current: b·step/K_s = w/2.
  REQUIRE(b * kp.step_v() / ks == Approx(0.15).epsilon(1e-5));
  REQUIRE(kp.outer_slope == Approx(4).margin(0));
  p.policy = DeadBandPolicy::play_inverse;
  REQUIRE(ehvalve::proportional_gain_under(p, base, b, ks).inner_slope == Approx(4).margin(0));
}

TEMPLATE_TEST_CASE("friction and flow-force feedforward: odd, bounded, continuous; validation",
                   "[dead_band_compensation]", float, double) {
  using S = TestType;
  ehvalve::FrictionCompensationParams<S> f;
  f.current_a = S(0.5) / S(35);
  REQUIRE(f.validate().ok());
  REQUIRE(f.current_for(S(1), S(0)) == Approx(0.5 / 35));
  REQUIRE(f.current_for(S(-2e-5), S(0)) == Approx(-f.current_for(S(2e-5), S(0))));
  f.lead_s = S(1e-3);  // a deceleration turns it early
  REQUIRE(f.current_for(S(1e-4), S(-0.2)) < S(0));
  f.lead_s = S(0);
  // On the Stribeck curve: breakaway level just off rest, Coulomb level far up the curve, and
  // within 0.036 of the hump of LuGre's Gaussian e^{-u²} everywhere ((1 - u²/8)⁸'s worst).
  f.breakaway_current_a = S(0.8) / S(35);
  REQUIRE(f.validate().ok());
  const double ic = 0.5 / 35, hump = 0.3 / 35, v_st = 5e-3;
  REQUIRE(f.current_for(S(0.1) * S(v_st), S(0)) ==
          Approx(ic + hump * std::exp(-0.01)).epsilon(1e-4));
  REQUIRE(f.current_for(S(-40) * S(v_st), S(0)) == Approx(-ic).epsilon(1e-4));
  for (const double u : {0.5, 1.0, 1.3, 1.62, 2.0, 2.8, 3.0}) {
    const double gaussian = ic + hump * std::exp(-u * u);
    REQUIRE(static_cast<double>(f.current_for(S(u * v_st), S(0))) ==
            Approx(gaussian).margin(0.036 * hump));
  }
  f.breakaway_current_a = S(0.4) / S(35);  // below Coulomb: no hump, not an error
  REQUIRE(f.validate().ok());
  REQUIRE(f.current_for(S(1e-3), S(0)) == Approx(ic).epsilon(1e-4));
  f.stribeck_velocity_m_per_s = S(0);
  REQUIRE(std::string(f.validate().field) == "stribeck_velocity_m_per_s");
  ehvalve::FlowForceCompensationParams<S> q{S(2150) / S(35), S(0.05e-3), S(1.25e-3)};
  REQUIRE(q.validate().ok());
  REQUIRE(q.current_for(S(0.04e-3)) == Approx(0).margin(0));
  REQUIRE(q.current_for(S(0.5e-3)) == Approx(2150.0 / 35 * 0.45e-3).epsilon(1e-5));
  REQUIRE(q.current_for(S(-2e-3)) == Approx(-2150.0 / 35 * 1.2e-3).epsilon(1e-5));  // capped
  DeadBandCompensationParams<S> bad;
  bad.transition_width_a = S(0);
  REQUIRE(std::string(bad.validate().field) == "transition_width_a");
}
