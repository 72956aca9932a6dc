// The commissioning test of the inner loop (control/coil_identification.hpp), run on the plant's
// coil model (plant/coil.hpp's measure_coil): exact on a noiseless coil, within a fraction of a
// percent with the sense noise and offset, and a status naming what it could not measure.
#include <cstdint>
#include <limits>
#include <string>
#include <support/allocation_counter.hpp>
#include <type_traits>

#include <catch2/catch.hpp>

#include <ehvalve/control/coil_identification.hpp>
#include <ehvalve/plant/coil.hpp>
#include <ehvalve/plant/valve.hpp>

using ehvalve::CoilIdentification;
using ehvalve::CoilIdentificationParams;
using ehvalve::CoilParams;
using ehvalve::CurrentRegulatorParams;

namespace {
constexpr unsigned per_period = 10;  // plant steps of 5 µs per PWM period (20 kHz)

template <class S>
CoilParams<S> coil(double r_scale, double l_scale, double noise_a, double offset_a) {
  CoilParams<S> c{};
  c.resistance_ohm = static_cast<S>(3.5 * r_scale);
  c.inductance_h = static_cast<S>(20e-3 * l_scale);
  c.sense_noise_a = static_cast<S>(noise_a);
  c.sense_offset_a = static_cast<S>(offset_a);
  return c;
}
}  // namespace

TEMPLATE_TEST_CASE("a noiseless coil is measured exactly (the coil's discrete model is exact)",
                   "[coil_identification]", float, double) {
  using S = TestType;
  // double: what the settling time leaves of the start's transient (e^{-12} at L/R = 8 ms).
  const double tolerance = std::is_same_v<S, float> ? 2e-3 : 2e-6;
  for (const double r : {0.85, 1.0, 1.25})
    for (const double l : {0.8, 1.0, 1.2}) {
      const auto e = ehvalve::measure_coil(coil<S>(r, l, 0, 0), CurrentRegulatorParams<S>{},
                                           S(5e-6), per_period, 1);
      INFO("R x" << r << ", L x" << l);
      REQUIRE(e.validation.ok());
      CHECK(double(e.resistance_ohm) == Approx(3.5 * r).epsilon(tolerance));
      CHECK(double(e.inductance_h) == Approx(20e-3 * l).epsilon(tolerance));
    }
}

TEST_CASE("with the sense's noise and offset the coil is measured within 0.3 %",
          "[coil_identification]") {
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    // 1 mA RMS of noise, the nominal sense; a 20 mA offset, which the bridge-off phase removes.
    const auto e = ehvalve::measure_coil(coil<double>(1.25, 1.2, 1e-3, 20e-3),
                                         CurrentRegulatorParams<double>{}, 5e-6, per_period, seed);
    INFO("seed " << seed);
    REQUIRE(e.validation.ok());
    CHECK(e.sense_offset_a == Approx(20e-3).margin(3e-4));
    CHECK(e.resistance_ohm == Approx(3.5 * 1.25).epsilon(3e-3));
    CHECK(e.inductance_h == Approx(24e-3).epsilon(3e-3));
  }
}

TEST_CASE("a test the bridge cannot apply, or a coil that does not answer, is named",
          "[coil_identification]") {
  const CurrentRegulatorParams<double> drive{};
  CoilIdentificationParams<double> p;
  p.square_v = 30;  // beyond the 24 V supply
  CHECK(p.validate(drive).field == std::string("square_v"));
  CoilIdentification<double> idle(p, drive);
  CHECK(idle.done());
  CHECK(idle.step(0.1) == Approx(0.0).margin(0));
  CHECK(idle.estimate().inductance_h == Approx(drive.inductance_h).epsilon(0));  // the datasheet's
  auto freewheeling = drive;
  freewheeling.fast_decay = false;  // R̂·I_t - ΔU < 0 needs the bridge's negative voltage
  CHECK(CoilIdentificationParams<double>{}.validate(freewheeling).field == std::string("square_v"));
  p = {};
  p.test_current_a = std::nan("");
  CHECK(p.validate(drive).field == std::string("test_current_a"));
  // An open coil (1 MΩ): no current reaches the sense.
  const auto open =
      ehvalve::measure_coil(coil<double>(3e5, 1, 1e-3, 0), drive, 5e-6, per_period, 1);
  CHECK(open.validation.field == std::string("resistance_ohm"));
  CHECK(ehvalve::commissioned_regulator(drive, open).inductance_h ==
        Approx(drive.inductance_h).epsilon(0));
}

TEST_CASE("the commissioned regulator takes the measured L and keeps the datasheet's R",
          "[coil_identification]") {
  ehvalve::ValveParams<double> valve{};
  valve.coil.inductance_h = 24e-3;  // 20 % above the datasheet
  valve.coil.temperature_c = 80;
  const ehvalve::ValvePlant<double> plant(valve, 3);
  const auto& used = plant.regulated_coil().regulator().params();
  CHECK(used.inductance_h == Approx(24e-3).epsilon(3e-3));
  CHECK(used.resistance_ohm == Approx(valve.regulator.resistance_ohm).epsilon(0));
  valve.coil_commissioning = ehvalve::CoilCommissioning::datasheet;
  const ehvalve::ValvePlant<double> as_given(valve, 3);
  CHECK(as_given.regulated_coil().regulator().params().inductance_h == Approx(20e-3).epsilon(0));
}

TEST_CASE("the test allocates nothing and its steps are bounded", "[coil_identification]") {
  const CurrentRegulatorParams<float> drive{};
  const CoilIdentificationParams<float> p{};
  CoilIdentification<float> id(p, drive);
  unsigned steps = 0;
  const std::size_t allocations = ehvalve::test::allocations_during([&] {
    while (!id.done() && steps < 10000000) {
      (void)id.step(0.4f);
      ++steps;
    }
  });
  CHECK(allocations == 0);
  // One try (no position read, so no retry), the bound tight within the aligning square.
  CHECK(steps <= p.max_periods_per_try());
  CHECK(p.max_periods_per_try() - steps <= 2 * p.half_period + 1);
  CHECK(id.done());
}

// The plant runs the drive's test on a copy of the whole valve (plant/valve.hpp), spool free. On
// the nominal valve the test's current (0.4 A and its ±75 mA ripple, against a lift-off of the
// coil current near 0.87 A at 20 bar and 0.58 A at 100 bar) leaves the spool on its rest stop, so
// the back-EMF is exactly 0 and the full plant must measure what the coil alone does, to the bit
// (the same noise stream).
TEST_CASE("on the full plant the test leaves the nominal spool on its stop and measures the coil",
          "[coil_identification]") {
  for (const double bar : {20.0, 100.0}) {
    ehvalve::ValveParams<double> valve{};
    valve.flow.pressure_drop_pa = bar * 1e5;
    valve.coil.inductance_h = 23e-3;  // away from the datasheet's 20 mH, so the L̂ is a measurement
    const std::uint64_t seed = 7;
    const ehvalve::ValvePlant<double> plant(valve, seed);
    CHECK(plant.commissioning_travel_m() == Approx(0.0).margin(0));
    const auto coil_only = ehvalve::measure_coil(valve.coil, valve.regulator, valve.step_s(),
                                                 per_period, ehvalve::stream_seed(seed, 4));
    REQUIRE(coil_only.validation.ok());
    CHECK(plant.regulated_coil().regulator().params().inductance_h ==
          Approx(coil_only.inductance_h).epsilon(0));
    CHECK(coil_only.inductance_h == Approx(23e-3).epsilon(3e-3));
  }
}

// A valve whose spring holds the spool on its stop with less than the test's current (I_0 0.9 A
// at 20 bar: a lift-off of the coil current near 0.27 A): the first try lifts the spool, which
// the plant shows (about 0.3 mm in all: the try stops at 50 µm, the decaying current carries it
// on); the drive, reading its LVDT through the test, stops it and measures at half the current
// (0.2 A and its ±37.5 mA ripple stay below the lift-off), so the L̂ is the coil's again.
TEST_CASE("a test current that lifts the spool off its stop is retried at half the current",
          "[coil_identification]") {
  ehvalve::ValveParams<double> valve{};
  valve.spool.bias_current_a = 0.9;
  valve.coil.inductance_h = 23e-3;
  const ehvalve::ValvePlant<double> plant(valve, 7);
  CHECK(plant.commissioning_travel_m() > 0.2e-3);
  CHECK(plant.commissioning_travel_m() < 0.4e-3);
  CHECK(plant.regulated_coil().regulator().params().inductance_h == Approx(23e-3).epsilon(3e-3));
  valve.coil_commissioning = ehvalve::CoilCommissioning::datasheet;
  CHECK(ehvalve::ValvePlant<double>(valve, 7).commissioning_travel_m() == Approx(0.0).margin(0));
}

TEMPLATE_TEST_CASE("a position reading beyond the travel allowed, or not finite, ends the try",
                   "[coil_identification]", float, double) {
  using S = TestType;
  const CurrentRegulatorParams<S> drive{};
  // The test on a noiseless coil with the position read every period: at rest (-2.5 mm) but for
  // `moved(k)` on period k of the run (counted over every try).
  struct Run {
    ehvalve::CoilEstimate<S> estimate;
    S last_current_a;
    unsigned periods;
  };
  const auto run = [&](unsigned attempts, auto moved) {
    ehvalve::Coil<S> model(coil<S>(1, 1.1, 0, 0), S(0), S(5e-6), 1);
    CoilIdentificationParams<S> p{};
    p.attempts = attempts;
    CoilIdentification<S> id(p, drive);
    S applied_v = S(0);
    unsigned k = 0;
    for (; !id.done() && k < p.max_periods() + 10; ++k) {
      id.note_position_m(S(-2.5e-3) + moved(k));
      const S next_v = id.step(model.sense());
      for (unsigned j = 0; j < per_period; ++j) model.step(applied_v, S(0));
      applied_v = next_v;
    }
    return Run{id.estimate(), id.test_current_a(), k};
  };
  const auto at = [](unsigned when, S by) {
    return [=](unsigned k) { return k == when ? by : S(0); };
  };
  // One try: within the travel it measures, beyond it (or NaN) it stops at once and fails.
  CHECK(run(1, at(3000, S(49e-6))).estimate.validation.ok());
  CHECK(run(1, at(3000, S(-49e-6))).estimate.validation.ok());
  for (const S by : {S(51e-6), S(-51e-6), std::numeric_limits<S>::quiet_NaN()}) {
    const Run r = run(1, at(3000, by));
    CHECK(r.estimate.validation.field == std::string("test_current_a"));
    CHECK(r.estimate.inductance_h == Approx(drive.inductance_h).epsilon(0));
    CHECK(r.periods == 3001);  // the bridge off from the next period
  }
  // Three tries: one reading off the rest starts the test over at half the current, which then
  // measures the coil as exactly as the first try would have.
  const Run retried = run(3, at(3000, S(1e-3)));
  REQUIRE(retried.estimate.validation.ok());
  CHECK(retried.last_current_a == Approx(0.2).epsilon(1e-6));
  CHECK(retried.estimate.inductance_h ==
        Approx(22e-3).epsilon(std::is_same_v<S, float> ? 2e-4 : 2e-6));
  CHECK(retried.periods > 3000 + 4400);
  // A spool that moves on every try: three tries, then the failure, within the bound.
  const Run always = run(3, [](unsigned k) { return k % 1000 > 600 ? S(1e-3) : S(0); });
  CHECK(always.estimate.validation.field == std::string("test_current_a"));
  CHECK(always.last_current_a == Approx(0.1).epsilon(1e-6));
  CHECK(always.periods <= CoilIdentificationParams<S>{}.max_periods());
  CHECK(always.periods > 2 * 1000);  // the third try started
  CoilIdentificationParams<S> bad{};
  bad.max_travel_m = S(0);
  CHECK(bad.validate(drive).field == std::string("max_travel_m"));
  bad = {};
  bad.attempts = 0;
  CHECK(bad.validate(drive).field == std::string("attempts"));
}

// The test for a drive's settings fits what the bridge can apply and keeps the coil current off
// zero, so it measures drives far from the nominal one as exactly as the nominal (a noiseless coil
// equal to the drive's datasheet). With the nominal test a 6 V supply or a bridge without fast
// decay cannot apply the square, and a 3 mH coil's ±0.5 A ripple would cut the current at zero.
TEST_CASE("the test for a drive fits its supply, its bridge and its coil",
          "[coil_identification]") {
  const CurrentRegulatorParams<double> nominal{};
  const auto fitted = CoilIdentificationParams<double>::for_drive(nominal);
  CHECK(fitted.test_current_a == Approx(0.4).epsilon(0));
  CHECK(fitted.square_v == Approx(6.0).epsilon(0));
  struct Drive {
    const char* what;
    double supply_v, resistance_ohm, inductance_h;
    bool fast_decay;
  };
  for (const Drive& d :
       {Drive{"6 V supply", 6, 3.5, 20e-3, true}, Drive{"12 V, 8 ohm", 12, 8, 40e-3, true},
        Drive{"30 ohm", 24, 30, 100e-3, true}, Drive{"3 mH", 24, 1.5, 3e-3, true},
        Drive{"no fast decay", 24, 3.5, 20e-3, false}}) {
    INFO(d.what);
    CurrentRegulatorParams<double> drive{};
    drive.supply_v = d.supply_v;
    drive.resistance_ohm = d.resistance_ohm;
    drive.inductance_h = d.inductance_h;
    drive.fast_decay = d.fast_decay;
    REQUIRE(drive.validate().ok());
    const auto p = CoilIdentificationParams<double>::for_drive(drive);
    REQUIRE(p.validate(drive).ok());
    CoilParams<double> c = coil<double>(d.resistance_ohm / 3.5, d.inductance_h / 20e-3, 0, 0);
    c.supply_v = d.supply_v;
    const auto e = ehvalve::measure_coil(c, drive, 5e-6, per_period, 1);
    REQUIRE(e.validation.ok());
    CHECK(e.inductance_h == Approx(d.inductance_h).epsilon(1e-5));
    CHECK(e.resistance_ohm == Approx(d.resistance_ohm).epsilon(1e-5));
  }
}
