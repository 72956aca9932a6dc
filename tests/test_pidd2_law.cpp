#include <cmath>
#include <limits>
#include <string>
#include <type_traits>

#include <catch2/catch.hpp>

#include <ehvalve/control/flow_force_compensation.hpp>
#include <ehvalve/control/friction_compensation.hpp>
#include <ehvalve/control/pidd2_law.hpp>

#include "support/allocation_counter.hpp"

using ehvalve::Pidd2Inputs;
using ehvalve::Pidd2Law;

namespace {
// The loop's tick and sensor gain, which the law's owner (PositionControllerParams) holds.
template <class S>
constexpr S tick_s = S(100e-6);
template <class S>
constexpr S sensor_gain_v_per_m = S(3300);

// A linear law: no compensation, K_dp a straight line, no delay on the error (or the given
// blocks with their default parameters).
template <class S, class DeadBand = ehvalve::NoDeadBandCompensation<S>, class... Compensations>
typename Pidd2Law<S, DeadBand, Compensations...>::Params linear_params() {
  typename Pidd2Law<S, DeadBand, Compensations...>::Params p;
  p.feedforward = S(0.8);
  p.reference_rate = S(20);
  p.reference_acceleration = S(300);
  p.reference_jerk = S(1000);
  p.integral = S(0.02);
  p.rate = S(40);
  p.acceleration = S(500);
  p.proportional = {S(3), S(3), S(0.01)};
  return p;
}
}  // namespace

// A block left out of the type has no state and no term in the tick.
static_assert(sizeof(Pidd2Law<float>) <
              sizeof(Pidd2Law<float, ehvalve::NoDeadBandCompensation<float>,
                              ehvalve::FrictionCompensation<float>>));
static_assert(sizeof(Pidd2Law<float>) < sizeof(Pidd2Law<float, ehvalve::PlayInverse<float>>));

TEMPLATE_TEST_CASE("eq. 31 with the signs of docs/MODEL.md §4.3, tick by tick", "[pidd2_law]",
                   float, double) {
  using S = TestType;
  const auto p = linear_params<S>();
  REQUIRE(p.validate(tick_s<S>, sensor_gain_v_per_m<S>).ok());
  Pidd2Law<S> law(p, tick_s<S>, sensor_gain_v_per_m<S>);
  const Pidd2Inputs<S> in{S(1e-4), S(2e-6), S(1e-8), S(3e-10), S(0.9e-4), S(1e-6), S(2e-9)};
  const S e = in.reference_m - in.position_m;
  for (int k = 0; k < 5; ++k) {
    // x_i holds the errors of the previous ticks (it is updated after the output).
    const S xi = S(k) * e;
    const S expected =
        S(1.5) + S(282) * (S(0.8) * in.reference_m + S(20) * in.reference_rate_m_per_tick +
                           S(300) * in.reference_acceleration_m_per_tick2 +
                           S(1000) * in.reference_jerk_m_per_tick3 + S(0.02) * xi + S(3) * e -
                           S(40) * in.rate_m_per_tick - S(500) * in.acceleration_m_per_tick2);
    REQUIRE(law.step(in) == Approx(expected).epsilon(sizeof(S) == 4 ? 1e-5 : 1e-12));
    REQUIRE(law.integral_m() == Approx(S(k + 1) * e).epsilon(sizeof(S) == 4 ? 1e-5 : 1e-12));
  }
}

TEMPLATE_TEST_CASE("the integral does not wind up while the current is clamped", "[pidd2_law]",
                   float, double) {
  using S = TestType;
  const auto p = linear_params<S>();
  Pidd2Law<S> law(p, tick_s<S>, sensor_gain_v_per_m<S>);
  law.reset_bumpless({S(0), S(0), S(0), S(0), S(0), S(0), S(0)}, S(1.5));
  // A long demand far beyond I_max: 5 mm of error (5.4 A asked) for 1 s.
  for (int k = 0; k < 10000; ++k)
    REQUIRE(law.step({S(5e-3), S(0), S(0), S(0), S(0), S(0), S(0)}) == Approx(3));
  // Frozen from the first tick on: the integral is still zero.
  REQUIRE(std::abs(law.integral_m()) <= S(0));
  // Back on target, the current returns at once to its unclamped value (no overshoot from a
  // wound-up integral: a naive one would hold 50 m·tick and stay clamped for seconds).
  REQUIRE(law.step({S(0), S(0), S(0), S(0), S(0), S(0), S(0)}) == Approx(1.5));
  // The same on the low side.
  for (int k = 0; k < 10000; ++k)
    REQUIRE(law.step({S(-5e-3), S(0), S(0), S(0), S(0), S(0), S(0)}) == Approx(0).margin(0));
  REQUIRE(std::abs(law.integral_m()) <= S(0));
  REQUIRE(law.step({S(0), S(0), S(0), S(0), S(0), S(0), S(0)}) == Approx(1.5));
}

TEMPLATE_TEST_CASE("the clamp is never exceeded, also with NaN and infinite inputs", "[pidd2_law]",
                   float, double) {
  using S = TestType;
  auto p = linear_params<S, ehvalve::PlayInverse<S>, ehvalve::FrictionCompensation<S>>();
  p.friction.current_a = S(0.0143);
  Pidd2Law<S, ehvalve::PlayInverse<S>, ehvalve::FrictionCompensation<S>> law(
      p, tick_s<S>, sensor_gain_v_per_m<S>);
  const S nan = std::numeric_limits<S>::quiet_NaN();
  const S inf = std::numeric_limits<S>::infinity();
  const S values[] = {S(0), S(1e-3), S(-1e-3), S(1), nan, inf, -inf, S(1e30)};
  std::size_t allocations = ehvalve::test::allocations_during([&] {
    for (const S r : values)
      for (const S x : values)
        for (const S v : values) {
          const S i = law.step({r, v, S(0), S(0), x, v, S(0)});
          REQUIRE(i >= S(0));
          REQUIRE(i <= S(3));
        }
  });
  REQUIRE(allocations == 0);
  REQUIRE(ehvalve::is_finite(law.integral_m()));
}

TEMPLATE_TEST_CASE("bumpless preset: the first output equals the current at enable", "[pidd2_law]",
                   float, double) {
  using S = TestType;
  const auto starts_at = [](auto dead_band) {
    using DeadBand = typename decltype(dead_band)::type;
    Pidd2Law<S, DeadBand> law(linear_params<S, DeadBand>(), tick_s<S>, sensor_gain_v_per_m<S>);
    const Pidd2Inputs<S> in{S(2e-4), S(0), S(0), S(0), S(1.5e-4), S(0), S(0)};
    law.reset_bumpless(in, S(1.83));
    return law.step(in);
  };
  REQUIRE(starts_at(std::type_identity<ehvalve::NoDeadBandCompensation<S>>{}) ==
          Approx(1.83).epsilon(1e-5));
  REQUIRE(starts_at(std::type_identity<ehvalve::SteepProportionalGain<S>>{}) ==
          Approx(1.83).epsilon(1e-5));
  REQUIRE(starts_at(std::type_identity<ehvalve::PlayInverse<S>>{}) == Approx(1.83).epsilon(1e-5));
  // Under dither the first output is the dither's centre w/2 below (the play's output, 1.83 - w/2
  // after a rise, then stays where it was), and the dither starts at its rising zero.
  auto p = linear_params<S, ehvalve::DitherCompensation<S>>();
  p.dead_band.dither = {20, S(0.2625)};
  REQUIRE(p.validate(tick_s<S>, sensor_gain_v_per_m<S>).ok());
  Pidd2Law<S, ehvalve::DitherCompensation<S>> law(p, tick_s<S>, sensor_gain_v_per_m<S>);
  const Pidd2Inputs<S> in{S(2e-4), S(0), S(0), S(0), S(1.5e-4), S(0), S(0)};
  law.reset_bumpless(in, S(1.83));
  REQUIRE(law.step(in) == Approx(1.83 - 0.15).epsilon(1e-5));
  REQUIRE(law.dither_a() == Approx(0).margin(0));
  REQUIRE(law.step(in) - law.dither_a() ==
          Approx(1.83 - 0.15).epsilon(5e-4));  // + one tick of integral
  REQUIRE(law.dither_a() == Approx(4 * 0.2625 / 20));
  p.dead_band.dither.amplitude_a = S(0.14);  // below w/2: the play would stick
  REQUIRE(std::string(p.validate(tick_s<S>, sensor_gain_v_per_m<S>).field) == "dither.amplitude_a");
  auto bad = linear_params<S>();
  bad.integral = S(0);
  REQUIRE(std::string(bad.validate(tick_s<S>, sensor_gain_v_per_m<S>).field) == "integral");
  bad = linear_params<S>();
  bad.bias_current_a = S(4);
  REQUIRE(std::string(bad.validate(tick_s<S>, sensor_gain_v_per_m<S>).field) == "bias_current_a");
}
