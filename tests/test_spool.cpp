#include <algorithm>
#include <cmath>
#include <cstring>
#include <support/allocation_counter.hpp>

#include <catch2/catch.hpp>

#include <ehvalve/plant/spool.hpp>

// Bit-identical: what "reproducible" and "exactly" mean here (and no -Wfloat-equal).
template <class S>
bool identical(S a, S b) {
  return std::memcmp(&a, &b, sizeof(S)) == 0;
}

using ehvalve::Spool;
using ehvalve::ValveParams;

namespace {
template <class S>
Spool<S> make_spool(const ValveParams<S>& p, bool friction) {
  return Spool<S>(p.spool, p.friction, p.flow, p.step_s(), friction);
}
template <class S>
ValveParams<S> without_flow() {
  ValveParams<S> p{};
  p.flow.pressure_drop_pa = S(0);
  return p;
}
}  // namespace

TEMPLATE_TEST_CASE("spool oscillates at 50 Hz without friction and flow force", "[spool]", float,
                   double) {
  using S = TestType;
  const auto p = without_flow<S>();
  auto spool = make_spool(p, false);
  spool.reset(S(0.5e-3));
  const S bias = p.spool.bias_current_a;  // holds x = 0
  // Upward zero crossings, interpolated within the step.
  double first = -1, last = -1;
  int crossings = 0;
  double previous = 0.5e-3;
  for (int n = 1; n <= 200000; ++n) {  // 1 s
    spool.step(bias);
    const double x = static_cast<double>(spool.position_m());
    if (previous < 0 && x >= 0) {
      const double t = (n - 1 + previous / (previous - x)) * 5e-6;
      if (first < 0) first = t;
      last = t;
      ++crossings;
    }
    previous = x;
  }
  REQUIRE(crossings >= 40);
  const double frequency = (crossings - 1) / (last - first);
  REQUIRE(frequency == Approx(50).epsilon(0.01));
  REQUIRE(frequency == Approx(50).epsilon(1e-4));  // the integrator's own error is ~1e-7
}

TEMPLATE_TEST_CASE("spool static gain is x/c = phi/K", "[spool]", float, double) {
  using S = TestType;
  const auto p = without_flow<S>();
  const double gain = 35.0 / static_cast<double>(p.spool.spring_stiffness_n_per_m());
  auto spool = make_spool(p, false);
  for (const double dc : {0.1, -0.2, 0.15}) {  // peaks of 2*A within the stops
    spool.reset(S(0));
    // Undamped: x = A*(1 - cos wt) about A = phi*dc/K; its mean over 50 whole periods is A.
    double sum = 0;
    constexpr int n = 200000;
    for (int k = 0; k < n; ++k) {
      spool.step(p.spool.bias_current_a + S(dc));
      sum += static_cast<double>(spool.position_m());
    }
    REQUIRE(sum / n == Approx(gain * dc).epsilon(2e-3));
    REQUIRE(static_cast<double>(spool.holding_current_a(S(gain * dc))) ==
            Approx(1.5 + dc).epsilon(sizeof(S) >= 8 ? 1e-12 : 1e-6));
  }
}

TEMPLATE_TEST_CASE("spool stops are never crossed and the force balance releases them", "[spool]",
                   float, double) {
  using S = TestType;
  for (const S bar : {S(20), S(100)}) {
    const ValveParams<S> p = ValveParams<S>{}.at_pressure_bar(bar);
    auto spool = make_spool(p, true);
    S lowest = S(1), highest = S(-1);
    int steps_at_max = 0, steps_to_leave = -1;
    const std::size_t allocations = ehvalve::test::allocations_during([&] {
      for (int n = 0; n < 20000; ++n) {  // full current for 0.1 s
        spool.step(p.current.max_current_a);
        highest = std::max(highest, spool.position_m());
        if (spool.position_m() >= p.spool.max_position_m) {
          ++steps_at_max;
          if (spool.velocity_m_per_s() > S(0)) steps_at_max = -100000;  // moving into the stop
        }
      }
      for (int n = 0; n < 20000; ++n) {  // then none
        spool.step(S(0));
        lowest = std::min(lowest, spool.position_m());
        if (steps_to_leave < 0 && spool.position_m() < p.spool.max_position_m) steps_to_leave = n;
      }
    });
    REQUIRE(allocations == 0);
    REQUIRE(highest <= p.spool.max_position_m);
    REQUIRE(lowest >= p.spool.min_position_m);
    REQUIRE(steps_at_max > 10000);  // it reached the stop and stayed there, at rest
    // 105 N pushes it in; at zero current the spring (65 N) pulls it out at the first step.
    REQUIRE(steps_to_leave == 0);
    REQUIRE(identical(spool.position_m(), p.spool.min_position_m));
    REQUIRE(spool.velocity_m_per_s() == Approx(S(0)));
  }
}

TEMPLATE_TEST_CASE("spool at rest stays put when the holding current is applied", "[spool]", float,
                   double) {
  using S = TestType;
  const ValveParams<S> p{};
  auto spool = make_spool(p, true);
  for (const S x : {S(0), S(0.6e-3), S(-1e-3)}) {
    spool.reset(x);
    const S c = spool.holding_current_a(x);
    for (int n = 0; n < 20000; ++n) spool.step(c);
    REQUIRE(std::abs(spool.position_m() - x) < S(1e-9));
  }
  // Friction holds it against a force below F_c: 0.4 N off balance moves it by presliding only.
  spool.reset(S(0));
  for (int n = 0; n < 20000; ++n) spool.step(spool.holding_current_a(S(0)) + S(0.4) / S(35));
  REQUIRE(spool.position_m() > S(0));
  REQUIRE(spool.position_m() < S(2e-6));  // ~F/(K + sigma0), not the 40 um of the spring alone
}
