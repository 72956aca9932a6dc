#include <algorithm>
#include <cmath>
#include <complex>
#include <cstring>
#include <limits>
#include <numbers>
#include <string>
#include <support/allocation_counter.hpp>

#include <catch2/catch.hpp>

#include <ehvalve/plant/valve.hpp>

// Bit-identical: what "reproducible" and "exactly" mean here (and no -Wfloat-equal).
template <class S>
bool identical(S a, S b) {
  return std::memcmp(&a, &b, sizeof(S)) == 0;
}

using ehvalve::PlantOptions;
using ehvalve::ValveParams;
using ehvalve::ValvePlant;

TEMPLATE_TEST_CASE("the default plant models everything and starts powered off on the rest stop",
                   "[valve]", float, double) {
  using S = TestType;
  constexpr PlantOptions all{};
  STATIC_REQUIRE(all.friction && all.flow_force && all.current_jitter && all.sensor_noise &&
                 all.sensor_ripple);
  const ValveParams<S> p{};
  ValvePlant<S> plant(p);
  REQUIRE(plant.validation().ok());
  REQUIRE(identical(plant.position_m(), p.spool.min_position_m));
  REQUIRE(plant.coil_current_a() == Approx(S(0)));
  REQUIRE(plant.lagged_current_a() == Approx(S(0)));
  REQUIRE(static_cast<double>(plant.sensor_voltage_v()) ==
          Approx(3300 * 1.005 * -2.5e-3 + 5e-3).epsilon(1e-6));
  REQUIRE(plant.params().substeps == 20);
  // Zero reference for 10 ms: the spring keeps it on the stop; the sensor shows noise only.
  for (int n = 0; n < 2000; ++n) plant.substep(S(0));
  REQUIRE(identical(plant.position_m(), p.spool.min_position_m));
  REQUIRE(plant.coil_current_a() <= p.current.jitter_a);
}

TEMPLATE_TEST_CASE("reset_at then the equilibrium current holds the position", "[valve]", float,
                   double) {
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

TEMPLATE_TEST_CASE("the plant's jitter is drawn once per tick and bounded", "[valve]", float,
                   double) {
  using S = TestType;
  ValveParams<S> p{};
  p.inner_loop = ehvalve::InnerLoop::ideal;  // eq. 1's jitter belongs to the ideal loop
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

TEMPLATE_TEST_CASE("the plant never crosses its stops and allocates nothing", "[valve]", float,
                   double) {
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

TEMPLATE_TEST_CASE("the plant reports a current delay that does not fit its delay line", "[valve]",
                   float, double) {
  using S = TestType;
  ValveParams<S> p{};
  p.inner_loop = ehvalve::InnerLoop::ideal;  // the delay line is the ideal loop's
  p.substeps = 1000;  // h = 0.1 us: 2000 samples of delay > the 1024-sample line
  const ValvePlant<S> plant(p);
  REQUIRE(plant.validation().status == ehvalve::Status::out_of_range);
  REQUIRE(std::string(plant.validation().field) == "current.delay_s");
  p.spool.mass_kg = S(-1);
  REQUIRE(std::string(ValvePlant<S>(p).validation().field) == "spool.mass_kg");
}

TEMPLATE_TEST_CASE("halving the plant step barely changes an open-loop response", "[valve]",
                   double) {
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

TEMPLATE_TEST_CASE(
    "a pressure step at run time moves the spool to the new force balance; friction changes keep "
    "the state",
    "[valve]", float, double) {
  using S = TestType;
  PlantOptions o = PlantOptions::noiseless();
  o.friction = false;  // the exact balance, not a friction band around it
  ValveParams<S> p{};
  // The ideal inner loop holds c exactly: with the regulated coil the back-EMF of the closing
  // spool lifts I, and the play operator keeps a rise of c (physical, but not the spool's balance).
  p.inner_loop = ehvalve::InnerLoop::ideal;
  ValvePlant<S> plant(p, o);
  const double x0 = 0.5e-3, lap = static_cast<double>(p.flow.lap_m);
  plant.reset_at(S(x0));
  const S hold = plant.equilibrium_current_a();
  const auto position_before = plant.position_m();
  REQUIRE(ehvalve::test::allocations_during([&] { plant.set_pressure_drop_pa(S(100e5)); }) == 0);
  REQUIRE(identical(plant.position_m(), position_before));  // the state carries over
  REQUIRE(static_cast<double>(plant.params().flow.pressure_drop_pa) == Approx(100e5));
  // phi·c is unchanged: K(X_0 + x) + k_f(x - lap) balances it at both pressures.
  const double k = static_cast<double>(p.spool.spring_stiffness_n_per_m());
  const double k20 = static_cast<double>(p.flow.steady_stiffness_n_per_m());
  const auto p100 = p.at_pressure_bar(S(100));
  const double k100 = static_cast<double>(p100.flow.steady_stiffness_n_per_m());
  const double x1 = (k * x0 + k20 * (x0 - lap) + k100 * lap) / (k + k100);
  REQUIRE(x1 < x0 - 20e-6);  // a visible closing, not a rounding effect
  // With friction off only the transient flow force b_f·v damps the step: a free ring-down at
  // w = sqrt((K + k_f)/m) = 454 rad/s with zeta = b_f/(2·m·w) = 1.6 %, envelope
  // (x0 - x1)·exp(-t·b_f/(2m)), time constant 2m/b_f = 0.14 s (188 um -> 5.4 um at 0.5 s).
  const double m = static_cast<double>(p.spool.mass_kg);
  const double b100 = static_cast<double>(p100.flow.damping_n_s_per_m());
  const double w = std::sqrt((k + k100) / m);
  const auto ringing_m = [&] {
    const double e = static_cast<double>(plant.position_m()) - x1;
    const double v = static_cast<double>(plant.velocity_m_per_s()) / w;
    return std::sqrt(e * e + v * v);
  };
  for (int n = 0; n < 20 * 5000; ++n) plant.substep(hold);  // 0.5 s at the same current
  REQUIRE(ringing_m() == Approx((x0 - x1) * std::exp(-0.5 * b100 / (2 * m))).epsilon(0.02));
  // 1.5 s more (2 s, 14 time constants): the spool rests on x1 (ringing 0.1 nm in double; float
  // stops at 3 nm, where h·v is below half an ulp of x and the net force rounds to 0).
  for (int n = 0; n < 20 * 15000; ++n) plant.substep(hold);
  REQUIRE(ringing_m() < 0.005e-6);
  REQUIRE(static_cast<double>(plant.position_m()) == Approx(x1).margin(0.01e-6));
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

// ---- the realistic inner loop: the coil under the drive's current regulator ----

namespace {
template <class S>
ValveParams<S> regulated_params() {
  ValveParams<S> p{};
  p.inner_loop = ehvalve::InnerLoop::regulated_coil;
  return p;
}
}  // namespace

TEMPLATE_TEST_CASE(
    "the inner loop defaults to the regulated coil; the regulated coil's fields are validated",
    "[valve]", float, double) {
  using S = TestType;
  STATIC_REQUIRE(ValveParams<S>{}.inner_loop == ehvalve::InnerLoop::regulated_coil);
  REQUIRE(ValveParams<S>{}.validate().ok());
  REQUIRE(regulated_params<S>().validate().ok());
  const auto field = [](const ValveParams<S>& p) { return std::string(p.validate().field); };
  ValveParams<S> p = regulated_params<S>();
  p.coil.resistance_ohm = S(0);
  REQUIRE(field(p) == "coil.resistance_ohm");
  p = regulated_params<S>();
  p.coil.supply_v = std::numeric_limits<S>::quiet_NaN();
  REQUIRE(p.validate().status == ehvalve::Status::not_finite);
  REQUIRE(field(p) == "coil.supply_v");
  p = regulated_params<S>();
  p.regulator.bandwidth_hz = S(5000);
  REQUIRE(field(p) == "regulator.bandwidth_hz");
  p = regulated_params<S>();
  p.regulator.pwm_frequency_hz = S(16e3);
  REQUIRE(field(p) == "regulator.pwm_frequency_hz");
  p = regulated_params<S>();
  p.substeps = 25;  // 4 us: 12.5 steps per PWM period
  REQUIRE(field(p) == "coil.pwm_frequency_hz");
  p.inner_loop = ehvalve::InnerLoop::ideal;  // the ideal loop has no PWM
  REQUIRE(p.validate().ok());
  p = regulated_params<S>();
  p.coil.pwm_frequency_hz = S(15e3);  // 1.5 periods per tick
  p.regulator.pwm_frequency_hz = S(15e3);
  REQUIRE(field(p) == "coil.pwm_frequency_hz");
}

TEMPLATE_TEST_CASE("reset_at with the regulated coil is a true static equilibrium", "[valve]",
                   float, double) {
  using S = TestType;
  for (const S temperature : {S(20), S(80)})
    for (const S offset : {S(0), S(5e-3)}) {
      ValveParams<S> p = regulated_params<S>().at_pressure_bar(S(100));
      p.coil.temperature_c = temperature;
      p.coil.sense_offset_a = offset;
      ValvePlant<S> plant(p, PlantOptions::noiseless());
      REQUIRE(plant.validation().ok());
      for (const S x : {S(0), S(0.5e-3), S(-1e-3)}) {
        plant.reset_at(x);
        const S coil_a = plant.coil_current_a();
        const S reference = plant.equilibrium_current_a();
        REQUIRE(static_cast<double>(reference - coil_a) ==
                Approx(static_cast<double>(offset)).margin(1e-6));
        REQUIRE(static_cast<double>(coil_a - plant.lagged_current_a()) ==
                Approx(0.15).epsilon(1e-5));
        const double r = 3.5 * (1 + 0.0039 * (static_cast<double>(temperature) - 20));
        REQUIRE(static_cast<double>(plant.coil_voltage_v()) ==
                Approx(r * static_cast<double>(coil_a)).epsilon(1e-5));
        S worst_m = S(0), worst_a = S(0);
        bool saturated = false;
        for (int n = 0; n < 20 * 2000; ++n) {  // 0.2 s
          plant.substep(reference);
          worst_m = std::max(worst_m, std::abs(plant.position_m() - x));
          worst_a = std::max(worst_a, std::abs(plant.coil_current_a() - coil_a));
          saturated = saturated || plant.coil_voltage_saturated();
        }
        REQUIRE(worst_m < S(1e-9));
        REQUIRE(worst_a < S(2e-6));
        REQUIRE_FALSE(saturated);
      }
    }
}

TEMPLATE_TEST_CASE(
    "with the regulated coil the dead band and lag still sit between the coil current and the "
    "force",
    "[valve]", float, double) {
  using S = TestType;
  const ValveParams<S> p = regulated_params<S>();
  ValvePlant<S> plant(p, PlantOptions::noiseless());
  plant.reset_at(S(0));
  // The same eq. 6 chain fed with the plant's own coil current reproduces its lagged current.
  ehvalve::PlayOperator<S> play(p.hysteresis.dead_band_width_a, plant.lagged_current_a());
  ehvalve::FirstOrderLag<S> lag(p.hysteresis.lag_time_constant_s, p.step_s(),
                                plant.lagged_current_a());
  bool same = true;
  S lowest = S(10), highest = S(0);
  for (int n = 0; n < 20 * 400; ++n) {  // a 25 Hz square of ±0.4 A about the hold
    const S reference = plant.equilibrium_current_a() + ((n / 400) % 2 == 0 ? S(0.4) : S(-0.4));
    plant.substep(reference);
    lag.step(play.step(plant.coil_current_a()));
    same = same && identical(lag.output(), plant.lagged_current_a());
    lowest = std::min(lowest, plant.coil_current_a());
    highest = std::max(highest, plant.coil_current_a());
  }
  REQUIRE(same);
  REQUIRE(highest > S(2.0));  // the coil followed the square ...
  REQUIRE(lowest < S(1.3));
}

TEMPLATE_TEST_CASE("the regulated coil's voltage is bounded by the supply and flags its saturation",
                   "[valve]", float, double) {
  using S = TestType;
  const ValveParams<S> p = regulated_params<S>();
  ValvePlant<S> plant(p, PlantOptions{}, 4);  // every noise on, the sense noise too
  plant.reset_at(S(0));
  const S hold = plant.equilibrium_current_a();
  int saturated = 0;
  S highest_v = S(-100), lowest_v = S(100), rising = S(0), falling = S(0),
    previous = plant.coil_current_a();
  bool never_negative = true, within_bridge = true;
  const std::size_t allocations = ehvalve::test::allocations_during([&] {
    for (int n = 0; n < 20 * 1000; ++n) {  // 1.5 A jumps every 25 ms: the bridge must saturate
      const S v = plant.velocity_m_per_s();
      plant.substep((n / 5000) % 2 == 0 ? hold + S(1) : hold - S(1));
      saturated += plant.coil_voltage_saturated() ? 1 : 0;
      highest_v = std::max(highest_v, plant.coil_voltage_v());
      lowest_v = std::min(lowest_v, plant.coil_voltage_v());
      const S slope = (plant.coil_current_a() - previous) / p.step_s();
      rising = std::max(rising, slope);
      falling = std::max(falling, -slope);
      // |dI/dt| <= (U_s + R·I + φ·|ẋ|)/L: what the bridge can do against the coil.
      const S bound =
          (S(24) + S(3.5) * previous + S(35) * (std::abs(v) + std::abs(plant.velocity_m_per_s()))) /
          S(20e-3);
      within_bridge = within_bridge && std::abs(slope) <= bound * S(1.01);
      previous = plant.coil_current_a();
      never_negative = never_negative && plant.coil_current_a() >= S(0);
    }
  });
  REQUIRE(allocations == 0);
  REQUIRE(never_negative);
  REQUIRE(identical(highest_v, S(24)));
  REQUIRE(identical(lowest_v, S(-24)));
  REQUIRE(saturated > 20 * 3 * 10);    // at least 1 ms at each of the 4 edges ...
  REQUIRE(saturated < 20 * 1000 / 4);  // ... but not most of the time
  WARN("max dI/dt at 24 V: rising " << rising << " A/s, falling " << falling
                                    << " A/s (ideal loop: unbounded)");
  // (±U_s - R·I - φ·ẋ)/L: the rise is slowed by R·I, the fast decay sped up by it, and the spool's
  // motion adds its back-EMF either way.
  REQUIRE(within_bridge);
  REQUIRE(rising > S(0.8) * (S(24) - S(3.5) * S(2.65)) / S(20e-3));
  // The same plant with the sense noise off differs; with it on it reproduces from its seed.
  ValvePlant<S> twin(p, PlantOptions{}, 4), quiet(
                                                p,
                                                [] {
                                                  PlantOptions o{};
                                                  o.current_sense_noise = false;
                                                  return o;
                                                }(),
                                                4);
  twin.reset_at(S(0));
  quiet.reset_at(S(0));
  bool same = true, differs = false;
  for (int n = 0; n < 2000; ++n) {
    twin.substep(hold);
    quiet.substep(hold);
  }
  ValvePlant<S> first(p, PlantOptions{}, 4), again(p, PlantOptions{}, 4);
  first.reset_at(S(0));
  again.reset_at(S(0));
  for (int n = 0; n < 2000; ++n) {
    first.substep(hold);
    again.substep(hold);
    same = same && identical(first.coil_current_a(), again.coil_current_a());
  }
  differs = !identical(twin.coil_current_a(), quiet.coil_current_a());
  REQUIRE(same);
  REQUIRE(differs);
  REQUIRE(std::abs(quiet.coil_current_a() - hold) < S(1e-5));
}

TEMPLATE_TEST_CASE("the regulated plant's small-signal I/I_ref matches the inner-loop model",
                   "[valve]", float, double) {
  using S = TestType;
  const ValveParams<S> p = regulated_params<S>();
  const auto model = ehvalve::inner_loop_model(p.regulator);
  double worst_gain_db = 0, worst_phase_deg = 0;
  for (const double f : {10.0, 30.0, 100.0, 300.0, 1000.0}) {
    ValvePlant<S> plant(p, PlantOptions::noiseless());
    plant.reset_at(S(0));
    const double bias = static_cast<double>(plant.equilibrium_current_a()), amplitude = 0.02;
    const double w = 2 * std::numbers::pi * f, h = static_cast<double>(p.step_s());
    const int settle = static_cast<int>(0.02 / h),
              span = static_cast<int>(std::lround(std::ceil(0.02 * f) / f / h));
    std::complex<double> in{}, out{};
    S reference = S(bias);
    for (int n = 0; n < settle + span; ++n) {
      if (n % 20 == 0)
        reference = static_cast<S>(bias + amplitude * std::sin(w * n * h));  // held per tick
      plant.substep(reference);
      if (n < settle) continue;
      in += (static_cast<double>(reference) - bias) * std::polar(1.0, -w * (n + 0.5) * h);
      out +=
          (static_cast<double>(plant.coil_current_a()) - bias) * std::polar(1.0, -w * (n + 1) * h);
    }
    const std::complex<double> measured = out / in;
    const std::complex<double> predicted =
        std::polar(1.0, -w * static_cast<double>(model.delay_s)) /
        std::complex<double>(1.0, w * static_cast<double>(model.time_constant_s));
    const double gain_db = std::abs(20 * std::log10(std::abs(measured / predicted)));
    const double phase_deg = std::abs(std::arg(measured / predicted)) * 180 / std::numbers::pi;
    WARN(f << " Hz: |I/I_ref| " << 20 * std::log10(std::abs(measured)) << " dB, phase "
           << std::arg(measured) * 180 / std::numbers::pi << " deg; off the model by " << gain_db
           << " dB, " << phase_deg << " deg");
    worst_gain_db = std::max(worst_gain_db, gain_db);
    worst_phase_deg = std::max(worst_phase_deg, phase_deg);
  }
  REQUIRE(worst_gain_db < 0.2);
  REQUIRE(worst_phase_deg < 1.5);
}

TEMPLATE_TEST_CASE("halving the plant step barely changes the regulated plant's response",
                   "[valve]", double) {
  using S = TestType;
  ValveParams<S> coarse_params = regulated_params<S>(), fine_params = regulated_params<S>();
  fine_params.substeps = 40;
  REQUIRE(fine_params.validate().ok());
  ValvePlant<S> coarse(coarse_params, PlantOptions::noiseless()),
      fine(fine_params, PlantOptions::noiseless());
  coarse.reset_at(S(0));
  fine.reset_at(S(0));
  const S hold = coarse.equilibrium_current_a();
  S worst_m = S(0), worst_a = S(0), peak_m = S(0);
  // ±0.2 A keeps the spool off its stops: an inelastic impact lands in a different step at either
  // step size, and its velocity jump then differs in the back-EMF for one step.
  for (int tick = 0; tick < 2000; ++tick) {
    const S reference = (tick / 250) % 2 == 0 ? hold + S(0.2) : hold - S(0.2);
    for (int k = 0; k < 20; ++k) coarse.substep(reference);
    for (int k = 0; k < 40; ++k) fine.substep(reference);
    worst_m = std::max(worst_m, std::abs(coarse.position_m() - fine.position_m()));
    worst_a = std::max(worst_a, std::abs(coarse.coil_current_a() - fine.coil_current_a()));
    peak_m = std::max(peak_m, std::abs(coarse.position_m()));
  }
  WARN("halving the step: position " << worst_m / peak_m << " of its peak, current "
                                     << worst_a * 1e3 << " mA");
  REQUIRE(peak_m > S(0.1e-3));
  REQUIRE(peak_m < S(1.2e-3));
  REQUIRE(worst_m < S(1e-3) * peak_m);
  REQUIRE(worst_a < S(5e-5));  // 10 uA measured
}

TEMPLATE_TEST_CASE("a hot coil at run time keeps the regulated current", "[valve]", double) {
  using S = TestType;
  ValvePlant<S> plant(regulated_params<S>(), PlantOptions::noiseless());
  plant.reset_at(S(0));
  const S hold = plant.equilibrium_current_a(), before = plant.coil_current_a();
  plant.set_coil_temperature_c(S(80));  // R +23 %: the embedded model's d̂ takes up R error·I
  REQUIRE(identical(plant.coil_current_a(), before));
  for (int n = 0; n < 20 * 500; ++n) plant.substep(hold);
  REQUIRE(static_cast<double>(plant.coil_current_a()) ==
          Approx(static_cast<double>(hold)).margin(1e-5));
  REQUIRE(static_cast<double>(plant.coil_voltage_v()) ==
          Approx(3.5 * (1 + 0.0039 * 60) * static_cast<double>(hold)).epsilon(1e-4));
}
