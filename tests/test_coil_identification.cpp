// The commissioning test of the inner loop (control/coil_identification.hpp), run on the plant's
// coil model (plant/coil.hpp's measure_coil): exact on a noiseless coil, within a fraction of a
// percent with the sense noise and offset, and a status naming what it could not measure.
#include <cstdint>
#include <support/allocation_counter.hpp>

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
  ehvalve::PlantOptions datasheet;
  datasheet.commission_coil = false;
  const ehvalve::ValvePlant<double> as_given(valve, datasheet, 3);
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
  // The bridge off, the settling time and the measured squares, plus the one to align on a square.
  CHECK(steps <=
        p.offset_periods + p.settle_periods + 2 + (p.measured_squares + 1) * 2 * p.half_period);
  CHECK(id.done());
}
