// Reference signals (docs/MODEL.md §1, §6): shapes, amplitude from the stroke, parsing, validation.
#include <cmath>
#include <limits>
#include <numbers>
#include <string_view>

#include <catch2/catch.hpp>

#include <ehvalve/plant/valve_params.hpp>
#include <ehvalve/sim/reference.hpp>

#include "support/tolerance.hpp"

using ehvalve::Reference;
using ehvalve::Status;
using ehvalve::Waveform;

TEMPLATE_TEST_CASE("p % stroke is an amplitude of p X_max around the hydraulic zero", "[reference]",
                   float, double) {
  using S = TestType;
  const ehvalve::SpoolParams<S> spool{};
  const auto r = Reference<S>::from_stroke(Waveform::square, S(0.5), S(10), spool.max_position_m);
  CHECK(r.amplitude_m == Approx(0.625e-3).epsilon(ehvalve::test::relative_tolerance<S>()));
  // 100 % stroke spans 2 X_max peak to peak.
  const auto full = Reference<S>::from_stroke(Waveform::square, S(1), S(10), spool.max_position_m);
  CHECK(full(S(0.01)) - full(S(0.06)) ==
        Approx(2 * 1.25e-3).epsilon(ehvalve::test::relative_tolerance<S>()));
  CHECK(r.validate().ok());
}

TEMPLATE_TEST_CASE("each shape at known instants, periodic, zero before the start", "[reference]",
                   float, double) {
  using S = TestType;
  const S a = S(1e-3), f = S(20), period = S(1) / f;
  const S eps = S(100) * ehvalve::test::relative_tolerance<S>() * a;
  const Reference<S> sq{Waveform::square, a, f, S(0)};
  const Reference<S> tri{Waveform::triangle, a, f, S(0)};
  const Reference<S> sine{Waveform::sine, a, f, S(0)};
  const Reference<S> step{Waveform::step, a, S(0), S(0.01)};
  for (int n = 0; n < 3; ++n) {
    const S t0 = static_cast<S>(n) * period;
    CHECK(std::abs(sq(t0 + S(0.1) * period) - a) <= eps);
    CHECK(std::abs(sq(t0 + S(0.4) * period) - a) <= eps);
    CHECK(std::abs(sq(t0 + S(0.6) * period) + a) <= eps);
    CHECK(std::abs(sq(t0 + S(0.9) * period) + a) <= eps);
    // triangle: 0 rising at t0, +A at a quarter, 0 at a half, -A at three quarters; slope 4 A f
    CHECK(std::abs(tri(t0)) <= eps);
    CHECK(std::abs(tri(t0 + S(0.25) * period) - a) <= eps);
    CHECK(std::abs(tri(t0 + S(0.5) * period)) <= eps);
    CHECK(std::abs(tri(t0 + S(0.75) * period) + a) <= eps);
    CHECK(std::abs(tri(t0 + S(0.1) * period) - S(0.4) * a) <= eps);
    CHECK(std::abs(tri(t0 + S(0.6) * period) + S(0.4) * a) <= eps);
    // sine against the closed form
    for (const S u : {S(0.05), S(0.3), S(0.55), S(0.8)}) {
      const S t = t0 + u * period;
      CHECK(std::abs(sine(t) - a * std::sin(S(2) * std::numbers::pi_v<S> * f * t)) <= eps);
    }
  }
  CHECK(std::abs(step(S(0.0099))) <= S(0));
  CHECK(std::abs(step(S(0.0101)) - a) <= eps);
  CHECK(std::abs(step(S(5)) - a) <= eps);
  const Reference<S> late{Waveform::sine, a, f, S(0.02)};
  CHECK(std::abs(late(S(0.019))) <= S(0));
  CHECK(std::abs(late(S(0.02) + S(0.25) * period) - a) <= eps);
}

TEST_CASE("waveform names parse and round-trip; unknown names are rejected", "[reference]") {
  for (const Waveform w : {Waveform::square, Waveform::triangle, Waveform::sine, Waveform::step}) {
    Waveform parsed = w == Waveform::sine ? Waveform::step : Waveform::sine;
    CHECK(ehvalve::parse_waveform(ehvalve::to_string(w), parsed) == Status::ok);
    CHECK(parsed == w);
  }
  Waveform untouched = Waveform::triangle;
  CHECK(ehvalve::parse_waveform("sawtooth", untouched) == Status::not_supported);
  CHECK(ehvalve::parse_waveform("Sine", untouched) == Status::not_supported);
  CHECK(ehvalve::parse_waveform("", untouched) == Status::not_supported);
  CHECK(untouched == Waveform::triangle);
  static_assert([] {
    Waveform w = Waveform::sine;
    return ehvalve::parse_waveform("square", w) == Status::ok && w == Waveform::square;
  }());
}

TEMPLATE_TEST_CASE("validate names the first bad field", "[reference]", float, double) {
  using S = TestType;
  const S inf = std::numeric_limits<S>::infinity();
  CHECK(std::string_view(Reference<S>{Waveform::sine, S(-1e-3), S(10), S(0)}.validate().field) ==
        "amplitude_m");
  CHECK(Reference<S>{Waveform::sine, inf, S(10), S(0)}.validate().status == Status::not_finite);
  CHECK(std::string_view(Reference<S>{Waveform::sine, S(1e-3), S(0), S(0)}.validate().field) ==
        "frequency_hz");
  CHECK(std::string_view(Reference<S>{Waveform::square, S(1e-3), S(-5), S(0)}.validate().field) ==
        "frequency_hz");
  CHECK(Reference<S>{Waveform::step, S(1e-3), S(0), S(0)}.validate().ok());
  CHECK(std::string_view(Reference<S>{Waveform::step, S(1e-3), S(0), S(-1)}.validate().field) ==
        "start_s");
  CHECK(Reference<S>{Waveform::triangle, S(1e-3), S(10), S(0.5)}.validate().ok());
}
