#include <algorithm>
#include <cmath>
#include <support/allocation_counter.hpp>

#include <catch2/catch.hpp>

#include <ehvalve/plant/lugre_friction.hpp>
#include <ehvalve/plant/noise.hpp>

using ehvalve::FrictionParams;
using ehvalve::LugreFriction;

namespace {
constexpr double step_s = 5e-6;

// The Stribeck curve written out independently of the block: g(v)*sgn(v) + sigma2*v.
double stribeck_n(double v) {
  const double g = 0.5 + 0.3 * std::exp(-(v / 5e-3) * (v / 5e-3));
  return (v > 0 ? g : -g) + 5 * v;
}
}  // namespace

TEMPLATE_TEST_CASE("LuGre presliding stiffness is sigma0", "[lugre]", float, double) {
  using S = TestType;
  const FrictionParams<S> p{};
  LugreFriction<S> friction(p, S(step_s));
  // A slow creep, 1 um/s: the force rises by sigma0 per metre while sigma0*z << F_c.
  const S v = S(1e-6);
  S force_at_1nm{}, force_at_2nm{};
  for (int n = 1; n <= 400; ++n) {  // 400 steps of 5 pm
    const S f = friction.step(v);
    if (n == 200) force_at_1nm = f;
    if (n == 400) force_at_2nm = f;
  }
  const double slope = static_cast<double>(force_at_2nm - force_at_1nm) / 1e-9;
  // Relative deviation sigma0*z/g ~ 1e-3 from the bristle's saturation.
  REQUIRE(slope == Approx(5e5).epsilon(2e-3));
}

TEMPLATE_TEST_CASE("LuGre steady-state friction lies on the Stribeck curve", "[lugre]", float,
                   double) {
  using S = TestType;
  const FrictionParams<S> p{};
  for (const double v : {1e-4, -1e-4, 1e-3, 4e-3, -4e-3, 1e-2, 5e-2, -0.2, 1.0}) {
    LugreFriction<S> friction(p, S(step_s));
    S force{};
    for (int n = 0; n < 200000; ++n) force = friction.step(S(v));  // 1 s: >60 time constants
    // In float the relaxation stalls once its increment is below half an ulp of z: a relative
    // (2^-24)/(sigma0*|v|*h/g) = 2e-4 at 0.1 mm/s.
    REQUIRE(static_cast<double>(force) ==
            Approx(stribeck_n(v)).epsilon(sizeof(S) >= 8 ? 1e-9 : 3e-4));
    REQUIRE(static_cast<double>(friction.steady_state_force_n(S(v))) ==
            Approx(stribeck_n(v)).epsilon(sizeof(S) >= 8 ? 1e-12 : 1e-6));
  }
}

TEMPLATE_TEST_CASE("LuGre bristle update is stable and monotone at 5 us however fast", "[lugre]",
                   float, double) {
  using S = TestType;
  const FrictionParams<S> p{};
  LugreFriction<S> friction(p, S(step_s));
  // At 1 m/s, sigma0*|v|*h/g = 5: explicit Euler would diverge (factor -4 per step).
  const S z_steady = p.coulomb_n / p.bristle_stiffness_n_per_m;  // g(1 m/s) = F_c
  friction.reset(-z_steady);
  S previous = friction.bristle_deflection_m();
  for (int n = 0; n < 20; ++n) {
    friction.step(S(1));
    const S z = friction.bristle_deflection_m();
    REQUIRE(z >= previous);  // no overshoot, no oscillation
    REQUIRE(z <= z_steady * (S(1) + S(1e-6)));
    previous = z;
  }
  REQUIRE(previous == Approx(z_steady).epsilon(1e-6));
  // A random velocity history up to ±1 m/s keeps |z| within F_st/sigma0 and the force finite.
  ehvalve::Noise<S> noise(5);
  const S bound = p.stiction_n / p.bristle_stiffness_n_per_m * (S(1) + S(1e-6));
  bool bounded = true;
  const std::size_t allocations = ehvalve::test::allocations_during([&] {
    for (int n = 0; n < 100000; ++n) {
      const S f = friction.step(noise.uniform(S(-1), S(1)) * (n % 7 == 0 ? S(1) : S(0.01)));
      bounded =
          bounded && std::abs(friction.bristle_deflection_m()) <= bound && std::abs(f) < S(10);
    }
  });
  REQUIRE(bounded);
  REQUIRE(allocations == 0);
}

TEMPLATE_TEST_CASE("LuGre sticks below the breakaway force and slides above it", "[lugre]", float,
                   double) {
  using S = TestType;
  const FrictionParams<S> p{};
  // A 0.1 kg body under a constant force, integrated like the spool (semi-implicit Euler).
  const auto run = [&](S applied_n) {
    LugreFriction<S> friction(p, S(step_s));
    S x = S(0), v = S(0), largest = S(0);
    for (int n = 0; n < 100000; ++n) {  // 0.5 s
      v += S(step_s) / S(0.1) * (applied_n - friction.step(v));
      x += S(step_s) * v;
      largest = std::max(largest, std::abs(x));
    }
    return largest;
  };
  // Below F_c the bristles hold it: presliding of F/sigma0 = 0.9 um, with some overshoot.
  REQUIRE(run(S(0.45)) < S(2e-6));
  REQUIRE(run(S(-0.3)) < S(1.2e-6));
  // Above F_st it breaks away: (0.9 - 0.5) N / 0.1 kg for 0.5 s is tens of centimetres.
  REQUIRE(run(S(0.9)) > S(0.01));
}

TEMPLATE_TEST_CASE("LuGre without dry friction is purely viscous", "[lugre]", float, double) {
  using S = TestType;
  // F_c = F_st = 0 is a valid valve (validate() accepts it): no bristles, only sigma2*v, no NaN.
  FrictionParams<S> p{};
  p.coulomb_n = S(0);
  p.stiction_n = S(0);
  LugreFriction<S> friction(p, S(step_s));
  for (const S v : {S(1e-6), S(-3e-3), S(0.2), S(0)})
    REQUIRE(static_cast<double>(friction.step(v)) ==
            Approx(5.0 * static_cast<double>(v)).margin(1e-12));
  REQUIRE(static_cast<double>(friction.bristle_deflection_m()) == Approx(0).margin(0));
  // Stiction without Coulomb friction: far up the curve g(v) underflows to 0 and stays finite.
  p.stiction_n = S(0.8);
  LugreFriction<S> stiction_only(p, S(step_s));
  REQUIRE(std::isfinite(static_cast<double>(stiction_only.step(S(1)))));
}
