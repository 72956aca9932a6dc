#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <support/allocation_counter.hpp>

#include <catch2/catch.hpp>

#include <ehvalve/plant/coil.hpp>

using ehvalve::Coil;
using ehvalve::CoilParams;

namespace {
template <class S>
bool identical(S a, S b) {
  return std::memcmp(&a, &b, sizeof(S)) == 0;
}
// Relative accuracy of the exact step over thousands of steps. In float an increment
// (1 - e^{-h/tau})·(i_inf - i) below half an ulp of i is lost, so i can stall up to
// ulp(i)/(2·8.75e-4) short of i_inf: 5e-5 relative (0.1 mA at 1.5 A, a tenth of the sense noise).
template <class S>
constexpr double accumulated_tolerance() {
  return sizeof(S) >= sizeof(double) ? 1e-11 : 1e-4;
}
constexpr double phi = 35.0, h = 5e-6;
}  // namespace

TEMPLATE_TEST_CASE("the coil's voltage step is the exponential with tau = L/R and ends at u/R",
                   "[coil]", float, double) {
  using S = TestType;
  CoilParams<S> p{};
  p.sense_noise_a = S(0);
  Coil<S> coil(p, S(phi), S(h), 1);
  REQUIRE(static_cast<double>(coil.time_constant_s()) == Approx(20e-3 / 3.5).epsilon(1e-6));
  const double u = 10.0, r = 3.5, tau = 20e-3 / 3.5;
  double worst = 0;
  for (int n = 1; n <= 20000; ++n) {  // 0.1 s = 17.5 tau
    const double i = static_cast<double>(coil.step(S(u), S(0)));
    const double exact = u / r * -std::expm1(-n * h / tau);
    worst = std::max(worst, std::abs(i - exact));
  }
  REQUIRE(worst < accumulated_tolerance<S>() * u / r);
  REQUIRE(static_cast<double>(coil.current_a()) ==
          Approx(u / r).epsilon(1e-7 + accumulated_tolerance<S>()));  // e^{-17.5} left
  // At one tau: 1 - 1/e of the final value.
  coil.reset(S(0));
  const int steps_per_tau = static_cast<int>(std::lround(tau / h));
  for (int n = 0; n < steps_per_tau; ++n) coil.step(S(u), S(0));
  REQUIRE(static_cast<double>(coil.current_a()) ==
          Approx(u / r * -std::expm1(-steps_per_tau * h / tau)).epsilon(1e-5));
}

TEMPLATE_TEST_CASE(
    "the coil's resistance follows its temperature and the back-EMF opposes the voltage", "[coil]",
    float, double) {
  using S = TestType;
  CoilParams<S> p{};
  p.temperature_c = S(80);
  REQUIRE(p.validate().ok());
  REQUIRE(static_cast<double>(p.resistance_at_temperature_ohm()) ==
          Approx(3.5 * (1 + 0.0039 * 60)).epsilon(1e-6));
  Coil<S> hot(p, S(phi), S(h), 1);
  REQUIRE(static_cast<double>(hot.resistance_ohm()) == Approx(4.319).epsilon(1e-4));
  // Moving at 0.1 m/s: 3.5 V of back-EMF; 24 V holds (24 - 3.5)/R.
  hot.reset(S(1));
  for (int n = 0; n < 40000; ++n) hot.step(S(24), S(0.1));
  REQUIRE(static_cast<double>(hot.current_a()) ==
          Approx((24 - 3.5) / 4.319).epsilon(accumulated_tolerance<S>()));
  REQUIRE(static_cast<double>(hot.holding_voltage_v(hot.current_a(), S(0.1))) ==
          Approx(24).epsilon(accumulated_tolerance<S>()));
  // From rest, the same exponential towards (u - φ·v)/R with tau = L/R(ϑ).
  Coil<S> moving(p, S(phi), S(h), 1);
  const double r = 4.319, tau = 20e-3 / r, v = -0.05;
  double worst = 0;
  for (int n = 1; n <= 4000; ++n) {
    const double i = static_cast<double>(moving.step(S(5), S(v)));
    worst = std::max(worst, std::abs(i - (5 - phi * v) / r * -std::expm1(-n * h / tau)));
  }
  REQUIRE(worst < 1e-4 * (5 - phi * v) / r);  // R(ϑ) rounded to 4.319 in the expectation
}

TEMPLATE_TEST_CASE("the coil's current cannot reverse: fast decay stops at zero", "[coil]", float,
                   double) {
  using S = TestType;
  CoilParams<S> p{};
  Coil<S> coil(p, S(phi), S(h), 1);
  coil.reset(S(2));
  // -24 V from 2 A: i(t) = (i0 + U/R)·e^{-t/tau} - U/R reaches 0 at t0 = tau·ln(1 + i0·R/U).
  const double r = 3.5, tau = 20e-3 / r, u = 24, t0 = tau * std::log1p(2 * r / u);
  bool never_negative = true;
  double worst = 0;
  int zero_at = -1;
  for (int n = 1; n <= 1000; ++n) {
    const double i = static_cast<double>(coil.step(S(-u), S(0)));
    never_negative = never_negative && i >= 0;
    if (n * h < t0 - h)
      worst = std::max(worst, std::abs(i - ((2 + u / r) * std::exp(-n * h / tau) - u / r)));
    if (zero_at < 0 && !(i > 0)) zero_at = n;
  }
  REQUIRE(never_negative);
  REQUIRE(worst < accumulated_tolerance<S>() * 10);
  REQUIRE(zero_at == static_cast<int>(std::ceil(t0 / h)));
  // The fastest fall and rise the bridge allows near 1.5 A: (±U - R·I)/L.
  coil.reset(S(1.5));
  const S before = coil.current_a();
  coil.step(S(24), S(0));
  REQUIRE(static_cast<double>((coil.current_a() - before) / S(h)) ==
          Approx((24 - 3.5 * 1.5) / 0.02).epsilon(1e-3));
  // Beyond the supply the bridge saturates; NaN is the fast decay, and a NaN velocity stops at 0.
  Coil<S> a(p, S(phi), S(h), 1), b(p, S(phi), S(h), 1);
  a.reset(S(1));
  b.reset(S(1));
  REQUIRE(identical(a.step(S(100), S(0)), b.step(S(24), S(0))));
  REQUIRE(identical(a.step(std::numeric_limits<S>::quiet_NaN(), S(0)), b.step(S(-24), S(0))));
  REQUIRE(identical(a.step(S(24), std::numeric_limits<S>::quiet_NaN()), S(0)));
}

TEMPLATE_TEST_CASE("the current sense adds its offset and seeded white noise of the stated RMS",
                   "[coil]", float, double) {
  using S = TestType;
  CoilParams<S> p{};
  p.sense_offset_a = S(4e-3);
  Coil<S> coil(p, S(phi), S(h), 9), same(p, S(phi), S(h), 9), other(p, S(phi), S(h), 10);
  coil.reset(S(1.5));
  same.reset(S(1.5));
  other.reset(S(1.5));
  constexpr int n = 40000;
  double sum = 0, sum2 = 0;
  bool reproducible = true, differs = false;
  const std::size_t allocations = ehvalve::test::allocations_during([&] {
    for (int k = 0; k < n; ++k) {
      const S m = coil.sense();
      reproducible = reproducible && identical(m, same.sense());
      differs = differs || !identical(m, other.sense());
      const double e = static_cast<double>(m) - 1.5;
      sum += e;
      sum2 += e * e;
    }
  });
  REQUIRE(allocations == 0);
  REQUIRE(reproducible);
  REQUIRE(differs);
  const double mean = sum / n, rms = std::sqrt(sum2 / n - mean * mean);
  REQUIRE(mean == Approx(4e-3).margin(4 * 1e-3 / std::sqrt(n)));
  REQUIRE(rms == Approx(1e-3).epsilon(0.02));
  p.sense_noise_a = S(-1);
  REQUIRE(std::string(p.validate().field) == "coil.sense_noise_a");
  p = CoilParams<S>{};
  p.inductance_h = std::numeric_limits<S>::infinity();
  REQUIRE(p.validate().status == ehvalve::Status::not_finite);
}

TEMPLATE_TEST_CASE("the coil's exact step does not depend on the step size", "[coil]", double) {
  using S = TestType;
  CoilParams<S> p{};
  Coil<S> coarse(p, S(phi), S(h), 1), fine(p, S(phi), S(h / 4), 1);
  for (int n = 0; n < 2000; ++n) {
    const S u = (n / 100) % 2 == 0 ? S(24) : S(-6);
    const S v = S(0.02) * static_cast<S>(n % 7);
    coarse.step(u, v);
    for (int k = 0; k < 4; ++k) fine.step(u, v);
    REQUIRE(coarse.current_a() == Approx(fine.current_a()).epsilon(1e-12).margin(1e-14));
  }
}
