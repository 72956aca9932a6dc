#include <catch2/catch.hpp>
#include <ehvalve/plant/valve.hpp>
#include <support/allocation_counter.hpp>

#include <algorithm>
#include <cmath>
#include <string>
#include <cstring>

// Bit-identical: what "reproducible" and "exactly" mean here (and no -Wfloat-equal).
template <class S>
bool identical(S a, S b) {
  return std::memcmp(&a, &b, sizeof(S)) == 0;
}

using ehvalve::PlantOptions;
using ehvalve::ValveParams;
using ehvalve::ValvePlant;

TEMPLATE_TEST_CASE("the default plant models everything and starts powered off on the rest stop", "[valve]",
                   float, double) {
  using S = TestType;
  constexpr PlantOptions all{};
  STATIC_REQUIRE(all.friction && all.flow_force && all.current_jitter && all.sensor_noise && all.sensor_ripple);
  const ValveParams<S> p{};
  ValvePlant<S> plant(p);
  REQUIRE(plant.validation().ok());
  REQUIRE(identical(plant.position_m(), p.spool.min_position_m));
  REQUIRE(plant.coil_current_a() == Approx(S(0)));
  REQUIRE(plant.lagged_current_a() == Approx(S(0)));
  REQUIRE(static_cast<double>(plant.sensor_voltage_v()) == Approx(3300 * 1.005 * -2.5e-3 + 5e-3).epsilon(1e-6));
  REQUIRE(plant.params().substeps == 20);
  // Zero reference for 10 ms: the spring keeps it on the stop; the sensor shows noise only.
  for (int n = 0; n < 2000; ++n) plant.substep(S(0));
  REQUIRE(identical(plant.position_m(), p.spool.min_position_m));
  REQUIRE(plant.coil_current_a() <= p.current.jitter_a);
}

TEMPLATE_TEST_CASE("reset_at then the equilibrium current holds the position", "[valve]", float, double) {
  using S = TestType;
  for (const S bar : {S(20), S(100)}) {
    const ValveParams<S> p = ValveParams<S>{}.at_pressure_bar(bar);
    ValvePlant<S> plant(p, PlantOptions::noiseless());
    // At x = 0 the flow force vanishes: the coil carries I_0 + w/2, the rising edge of the band.
    plant.reset_at(S(0));
    REQUIRE(plant.equilibrium_current_a() == Approx(S(1.65)).epsilon(1e-6));
    REQUIRE(plant.lagged_current_a() == Approx(S(1.5)).epsilon(1e-6));
    for (const S x : {S(0), S(0.03e-3), S(0.5e-3), S(1e-3), S(-0.7e-3), S(-2e-3)}) {
      plant.reset_at(x);
      const S current = plant.equilibrium_current_a();
      const S expected_v = S(3300) * S(1.005) * x + S(5e-3);
      S worst_m = S(0), worst_v = S(0);
      for (int n = 0; n < 20 * 2000; ++n) {  // 0.2 s
        const S v = plant.substep(current);
        worst_m = std::max(worst_m, std::abs(plant.position_m() - x));
        worst_v = std::max(worst_v, std::abs(v - expected_v));
      }
      REQUIRE(worst_m < S(1e-9));
      REQUIRE(worst_v < S(1e-5));
      REQUIRE(plant.coil_current_a() == Approx(current).epsilon(1e-6));
      REQUIRE(std::abs(plant.velocity_m_per_s()) < S(1e-6));
    }
  }
}

TEMPLATE_TEST_CASE("the plant's jitter is drawn once per tick and bounded", "[valve]", float, double) {
  using S = TestType;
  const ValveParams<S> p{};
  PlantOptions options = PlantOptions::noiseless();
  options.current_jitter = true;
  ValvePlant<S> plant(p, options, 3);
  plant.reset_at(S(0));
  const S reference = plant.equilibrium_current_a();
  bool held = true, bounded = true, varies = false;
  S first_of_previous_tick = S(0);
  for (int tick = 0; tick < 1000; ++tick) {
    plant.substep(reference);
    const S first = plant.coil_current_a();
    for (int k = 1; k < 20; ++k) {
      plant.substep(reference);
      held = held && identical(plant.coil_current_a(), first);
    }
    bounded = bounded && std::abs(first - reference) <= p.current.jitter_a * (S(1) + S(1e-4));
    varies = varies || (tick > 0 && !identical(first, first_of_previous_tick));
    first_of_previous_tick = first;
  }
  REQUIRE(held);
  REQUIRE(bounded);
  REQUIRE(varies);
}

TEMPLATE_TEST_CASE("the plant is reproducible from its seed", "[valve]", float, double) {
  using S = TestType;
  const ValveParams<S> p{};
  ValvePlant<S> a(p, 5), b(p, 5), c(p, 6);
  a.reset_at(S(0));
  b.reset_at(S(0));
  c.reset_at(S(0));
  bool same = true, differs = false;
  for (int n = 0; n < 40000; ++n) {
    const S reference = (n / 2000) % 2 == 0 ? S(1.9) : S(1.3);
    const S va = a.substep(reference), vb = b.substep(reference), vc = c.substep(reference);
    same = same && identical(va, vb) && identical(a.position_m(), b.position_m());
    differs = differs || !identical(va, vc);
  }
  REQUIRE(same);
  REQUIRE(differs);
}

TEMPLATE_TEST_CASE("the plant never crosses its stops and allocates nothing", "[valve]", float, double) {
  using S = TestType;
  const ValveParams<S> p{};
  S lowest = S(1), highest = S(-1);
  const std::size_t allocations = ehvalve::test::allocations_during([&] {
    ValvePlant<S> plant(p, 11);
    plant.reset_at(S(0));
    for (int n = 0; n < 200000; ++n) {  // full current and none, alternately for 50 ms each
      plant.substep((n / 10000) % 2 == 0 ? p.current.max_current_a : S(0));
      lowest = std::min(lowest, plant.position_m());
      highest = std::max(highest, plant.position_m());
    }
  });
  REQUIRE(allocations == 0);
  REQUIRE(identical(highest, p.spool.max_position_m));  // it reaches both stops ...
  REQUIRE(identical(lowest, p.spool.min_position_m));   // ... and goes no further
}

TEMPLATE_TEST_CASE("the plant reports a current delay that does not fit its delay line", "[valve]", float,
                   double) {
  using S = TestType;
  ValveParams<S> p{};
  p.substeps = 1000;  // h = 0.1 us: 2000 samples of delay > the 1024-sample line
  const ValvePlant<S> plant(p);
  REQUIRE(plant.validation().status == ehvalve::Status::out_of_range);
  REQUIRE(std::string(plant.validation().field) == "current.delay_s");
  p.spool.mass_kg = S(-1);
  REQUIRE(std::string(ValvePlant<S>(p).validation().field) == "spool.mass_kg");
}

TEMPLATE_TEST_CASE("halving the plant step barely changes an open-loop response", "[valve]", double) {
  using S = TestType;
  // Friction, flow force and the current jitter on (the jitter is per tick: the same draws at
  // either step); the sensor noise and ripple off, since their realisation depends on the step.
  PlantOptions options = PlantOptions::noiseless();
  options.current_jitter = true;
  ValveParams<S> coarse_params{}, fine_params{};
  fine_params.substeps = 40;
  ValvePlant<S> coarse(coarse_params, options, 8), fine(fine_params, options, 8);
  coarse.reset_at(S(0));
  fine.reset_at(S(0));
  const S hold = coarse.equilibrium_current_a();
  S worst_m = S(0), worst_v = S(0), peak_m = S(0);
  for (int tick = 0; tick < 2000; ++tick) {  // 0.2 s: a 20 Hz square of ±0.4 A about the hold
    const S reference = (tick / 250) % 2 == 0 ? hold + S(0.4) : hold - S(0.4);
    S coarse_v{}, fine_v{};
    for (int k = 0; k < 20; ++k) coarse_v = coarse.substep(reference);
    for (int k = 0; k < 40; ++k) fine_v = fine.substep(reference);
    worst_m = std::max(worst_m, std::abs(coarse.position_m() - fine.position_m()));
    worst_v = std::max(worst_v, std::abs(coarse_v - fine_v));
    peak_m = std::max(peak_m, std::abs(coarse.position_m()));
  }
  REQUIRE(peak_m > S(0.5e-3));
  REQUIRE(worst_m < S(1e-3) * peak_m);
  REQUIRE(worst_v < S(1e-3) * S(3300) * peak_m);
}

TEMPLATE_TEST_CASE("a pressure step at run time moves the spool to the new force balance; friction changes keep the state",
                   "[valve]", float, double) {
  using S = TestType;
  PlantOptions o = PlantOptions::noiseless();
  o.friction = false;  // the exact balance, not a friction band around it
  const ValveParams<S> p{};
  ValvePlant<S> plant(p, o);
  const double x0 = 0.5e-3, lap = static_cast<double>(p.flow.lap_m);
  plant.reset_at(S(x0));
  const S hold = plant.equilibrium_current_a();
  const auto position_before = plant.position_m();
  REQUIRE(ehvalve::test::allocations_during([&] { plant.set_pressure_drop_pa(S(100e5)); }) == 0);
  REQUIRE(identical(plant.position_m(), position_before));  // the state carries over
  REQUIRE(static_cast<double>(plant.params().flow.pressure_drop_pa) == Approx(100e5));
  for (int n = 0; n < 20 * 5000; ++n) plant.substep(hold);  // 0.5 s at the same current
  // phi·c is unchanged: K(X_0 + x) + k_f(x - lap) balances it at both pressures.
  const double k = static_cast<double>(p.spool.spring_stiffness_n_per_m());
  const double k20 = static_cast<double>(p.flow.steady_stiffness_n_per_m());
  const double k100 = static_cast<double>(p.at_pressure_bar(S(100)).flow.steady_stiffness_n_per_m());
  const double x1 = (k * x0 + k20 * (x0 - lap) + k100 * lap) / (k + k100);
  REQUIRE(x1 < x0 - 20e-6);  // a visible closing, not a rounding effect
  REQUIRE(static_cast<double>(plant.position_m()) == Approx(x1).margin(0.05e-6));
  // Friction ×10 at run time: the bristles and the motion carry over, the parameters change.
  ValvePlant<S> rubbing(p, PlantOptions::noiseless());
  rubbing.reset_at(S(x0));
  for (int n = 0; n < 200; ++n) rubbing.substep(rubbing.equilibrium_current_a() + S(0.2));
  const auto x_before = rubbing.position_m(), v_before = rubbing.velocity_m_per_s();
  auto f = p.friction;
  f.coulomb_n *= S(10);
  rubbing.set_friction(f);
  REQUIRE(identical(rubbing.position_m(), x_before));
  REQUIRE(identical(rubbing.velocity_m_per_s(), v_before));
  REQUIRE(static_cast<double>(rubbing.params().friction.coulomb_n) == Approx(5.0));
}
