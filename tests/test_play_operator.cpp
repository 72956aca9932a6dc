#include <cstring>
#include <support/tolerance.hpp>

#include <catch2/catch.hpp>

#include <ehvalve/plant/play_operator.hpp>

// Bit-identical: what "reproducible" and "exactly" mean here (and no -Wfloat-equal).
template <class S>
bool identical(S a, S b) {
  return std::memcmp(&a, &b, sizeof(S)) == 0;
}

using ehvalve::PlayOperator;

TEMPLATE_TEST_CASE("play operator: the loop has width w and unit-slope edges", "[play]", float,
                   double) {
  using S = TestType;
  const S w = S(0.3), tol = ehvalve::test::relative_tolerance<S>() * S(10);
  PlayOperator<S> play(w, S(0) - w / 2);  // after a rising current to 0
  REQUIRE(play.width_a() == Approx(w));
  // Rising from 0 to 2 A: on the lower edge, output = I - w/2, slope 1.
  for (int k = 0; k <= 200; ++k) {
    const S input = S(0.01) * static_cast<S>(k);
    REQUIRE(play.step(input) == Approx(input - w / 2).margin(tol));
  }
  // Falling: the output holds for exactly w of input, then follows I + w/2.
  for (int k = 200; k >= 0; --k) {
    const S input = S(0.01) * static_cast<S>(k);
    const S out = play.step(input);
    if (input >= S(2) - w + tol)
      REQUIRE(out == Approx(S(2) - w / 2).margin(tol));
    else if (input <= S(2) - w - tol)
      REQUIRE(out == Approx(input + w / 2).margin(tol));
  }
  // Rising again from 0: the horizontal distance between the edges is w at every output.
  for (int k = 0; k <= 100; ++k) {
    const S input = S(0.01) * static_cast<S>(k);
    const S out = play.step(input);
    if (input >= w + tol)
      REQUIRE(out == Approx(input - w / 2).margin(tol));
    else
      REQUIRE(out == Approx(w / 2).margin(tol));  // still the value held at the reversal
  }
}

TEMPLATE_TEST_CASE("play operator remembers the reversal point of a minor loop", "[play]", float,
                   double) {
  using S = TestType;
  const S w = S(0.3);
  PlayOperator<S> play(w, S(1) - w / 2);
  REQUIRE(identical(play.output_a(), S(1) - w / 2));  // the initial state is a parameter
  REQUIRE(play.step(S(1.5)) == Approx(S(1.35)));
  // A reversal smaller than w changes nothing, and neither does coming back to 1.5 A.
  for (const S input : {S(1.45), S(1.3), S(1.21), S(1.4), S(1.5)})
    REQUIRE(play.step(input) == Approx(S(1.35)));
  // Beyond the old maximum the output moves again, with unit slope.
  REQUIRE(play.step(S(1.6)) == Approx(S(1.45)));
  // A reversal of 0.35 A > w brings it onto the upper edge, I + w/2.
  REQUIRE(play.step(S(1.25)) == Approx(S(1.4)));
  play.reset(S(0.2));
  REQUIRE(play.step(S(0.2)) == Approx(S(0.2)));
}
