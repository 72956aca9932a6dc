#include <algorithm>
#include <cmath>
#include <string>

#include <catch2/catch.hpp>

#include <ehvalve/control/triangle_dither.hpp>
#include <ehvalve/plant/play_operator.hpp>

#include "support/allocation_counter.hpp"

using ehvalve::TriangleDither;
using ehvalve::TriangleDitherParams;

TEMPLATE_TEST_CASE(
    "the dither is an exact triangle: 0, +a, 0, -a at the quarters, zero mean, periodic",
    "[triangle_dither]", float, double) {
  using S = TestType;
  const TriangleDitherParams<S> p{20, S(0.26)};
  REQUIRE(p.validate().ok());
  REQUIRE(p.frequency_hz(S(1e-4)) == Approx(500));
  TriangleDither<S> d(p);
  S first[20] = {};
  S sum = S(0), steepest = S(0), previous = S(0);
  REQUIRE(ehvalve::test::allocations_during([&] {
            for (int k = 0; k < 20; ++k) {
              first[k] = d.step();
              sum += first[k];
              if (k > 0) steepest = std::max(steepest, std::abs(first[k] - previous));
              previous = first[k];
            }
          }) == 0);
  REQUIRE(first[0] == Approx(0).margin(0));
  REQUIRE(first[5] == Approx(0.26));
  REQUIRE(first[10] == Approx(0).margin(1e-7));
  REQUIRE(first[15] == Approx(-0.26));
  REQUIRE(sum == Approx(0).margin(1e-6));
  REQUIRE(steepest == Approx(4 * 0.26 / 20));  // |dI/dt| = 4·a·f_d, never more
  for (int period = 1; period < 50; ++period)
    for (int k = 0; k < 20; ++k)
      REQUIRE(d.step() == Approx(first[k]).epsilon(0).margin(0));  // bit for bit
  d.step();
  d.reset();
  REQUIRE(d.phase() == 0U);
  REQUIRE(d.step() == Approx(0).margin(0));
}

TEMPLATE_TEST_CASE("bad dither settings are named", "[triangle_dither]", float, double) {
  using S = TestType;
  REQUIRE(std::string(TriangleDitherParams<S>{18, S(0.2)}.validate().field) ==
          "dither.period_ticks");
  REQUIRE(std::string(TriangleDitherParams<S>{0, S(0.2)}.validate().field) ==
          "dither.period_ticks");
  REQUIRE(std::string(TriangleDitherParams<S>{20, S(-0.1)}.validate().field) ==
          "dither.amplitude_a");
  REQUIRE(std::string(TriangleDitherParams<S>{20, S(NAN)}.validate().field) ==
          "dither.amplitude_a");
  REQUIRE(TriangleDitherParams<S>{4000, S(0)}.validate().ok());
}

TEMPLATE_TEST_CASE(
    "a dither above w/2 keeps the play's output at the centre, below it the play sticks",
    "[triangle_dither]", float, double) {
  using S = TestType;
  const S w = S(0.3);
  for (const S a : {S(0.2625), S(0.1)}) {
    TriangleDither<S> d({20, a});
    ehvalve::PlayOperator<S> play(w, S(1.5) - S(0.5) * w);  // at rest after a rise
    S centre = S(1.5) - S(0.5) * w;
    S worst = S(0);
    for (int k = 0; k < 4000; ++k) {
      if (k % 400 == 0) centre += (k / 400) % 2 ? S(-0.02) : S(0.05);  // small steps both ways
      const S out = play.step(centre + d.step());
      if (k % 400 >= 40) worst = std::max(worst, std::abs(out - centre));  // 2 periods after a step
    }
    if (a > S(0.5) * w) {
      REQUIRE(worst <= a - S(0.5) * w + S(1e-6));  // a ripple of a - w/2 about the centre
    } else {
      REQUIRE(worst > S(0.02));  // steps smaller than w/2 - a never reach the output
    }
  }
}
