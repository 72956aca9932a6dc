#include <limits>

#include <catch2/catch.hpp>

#include <ehvalve/control/measurement_monitor.hpp>

#include "support/allocation_counter.hpp"

using ehvalve::MeasurementMonitor;
using ehvalve::MeasurementMonitorParams;
using ehvalve::MeasurementStatus;

TEMPLATE_TEST_CASE("the default range covers the stroke seen through K_s and stops below the rail",
                   "[measurement_monitor]", float, double) {
  using S = TestType;
  const MeasurementMonitorParams<S> p;
  REQUIRE(p.validate().ok());
  const ehvalve::ValveParams<S> v;
  const S ks = v.sensor.gain_v_per_m * (S(1) + v.sensor.gain_error);
  REQUIRE(p.min_voltage_v < ks * v.spool.min_position_m + v.sensor.bias_v);
  REQUIRE(p.max_voltage_v > ks * v.spool.max_position_m + v.sensor.bias_v);
  REQUIRE(-p.min_voltage_v < p.rail_voltage_v);
  REQUIRE(p.rail_voltage_v < v.sensor.saturation_v);
}

TEMPLATE_TEST_CASE("readings are classified: not finite, at a rail, out of range, ok",
                   "[measurement_monitor]", float, double) {
  using S = TestType;
  MeasurementMonitor<S> m(MeasurementMonitorParams<S>{});
  const S inf = std::numeric_limits<S>::infinity();
  REQUIRE(m.update(std::numeric_limits<S>::quiet_NaN(), S(1.5)) == MeasurementStatus::not_finite);
  REQUIRE(m.update(inf, S(1.5)) == MeasurementStatus::not_finite);
  REQUIRE(m.update(-inf, S(1.5)) == MeasurementStatus::not_finite);
  REQUIRE(m.update(S(10), S(1.5)) == MeasurementStatus::at_rail);    // open LVDT: saturated
  REQUIRE(m.update(S(-9.9), S(1.5)) == MeasurementStatus::at_rail);  // shorted, the other rail
  REQUIRE(m.update(S(6), S(1.5)) == MeasurementStatus::out_of_range);
  REQUIRE(m.update(S(-9.5), S(1.5)) == MeasurementStatus::out_of_range);
  REQUIRE(m.update(S(0.005), S(1.5)) == MeasurementStatus::ok);
  REQUIRE(m.update(S(-8.3), S(1.5)) == MeasurementStatus::ok);  // resting on X_min
}

TEMPLATE_TEST_CASE("stuck only when the reading stays put for stuck_ticks while the current moves",
                   "[measurement_monitor]", float, double) {
  using S = TestType;
  MeasurementMonitorParams<S> p;
  MeasurementMonitor<S> m(p);
  SECTION("a constant reading with a constant current is a valve at rest, not a fault") {
    for (unsigned k = 0; k < 3 * p.stuck_ticks; ++k)
      REQUIRE(m.update(S(0.1), S(1.5)) == MeasurementStatus::ok);
  }
  SECTION("a frozen reading under a ramping current is stuck exactly at stuck_ticks") {
    unsigned first = 0;
    for (unsigned k = 0; k <= 2 * p.stuck_ticks && first == 0; ++k) {
      const S current = S(1.5) + S(0.01) * static_cast<S>(k);  // 0.5 A after 50 ticks
      if (m.update(S(0.1), current) == MeasurementStatus::stuck) first = k;
    }
    REQUIRE(first == p.stuck_ticks);
  }
  SECTION("a current moving inside the dead band's width is not enough") {
    for (unsigned k = 0; k < 3 * p.stuck_ticks; ++k) {
      const S current = S(1.5) + (k % 2 == 0 ? S(0.2) : S(-0.2));
      REQUIRE(m.update(S(0.1), current) == MeasurementStatus::ok);
    }
  }
  SECTION("a reading that moves beyond the band restarts the count") {
    for (unsigned k = 0; k < 3 * p.stuck_ticks; ++k) {
      const S v = S(0.1) + (k % 60 == 0 ? S(2) * p.stuck_band_v : S(0)) * static_cast<S>(k / 60);
      REQUIRE(m.update(v, S(1.5) + S(0.01) * static_cast<S>(k)) == MeasurementStatus::ok);
    }
  }
  SECTION("stuck_ticks = 0 turns the check off") {
    p.stuck_ticks = 0;
    MeasurementMonitor<S> off(p);
    for (unsigned k = 0; k < 500; ++k)
      REQUIRE(off.update(S(0.1), S(0.01) * static_cast<S>(k)) == MeasurementStatus::ok);
  }
}

TEMPLATE_TEST_CASE("validate() names the first bad field", "[measurement_monitor]", float, double) {
  using S = TestType;
  auto bad = [](auto edit) {
    MeasurementMonitorParams<S> p;
    edit(p);
    return p.validate();
  };
  using P = MeasurementMonitorParams<S>;
  REQUIRE(std::string(bad([](P& p) {
                        p.min_voltage_v = std::numeric_limits<S>::quiet_NaN();
                      }).field) == "min_voltage_v");
  REQUIRE(bad([](P& p) { p.min_voltage_v = std::numeric_limits<S>::quiet_NaN(); }).status ==
          ehvalve::Status::not_finite);
  REQUIRE(std::string(bad([](P& p) { p.max_voltage_v = p.min_voltage_v; }).field) ==
          "min_voltage_v");
  REQUIRE(std::string(bad([](P& p) { p.rail_voltage_v = S(0); }).field) == "rail_voltage_v");
  REQUIRE(std::string(bad([](P& p) { p.stuck_band_v = S(-1); }).field) == "stuck_band_v");
  REQUIRE(std::string(bad([](P& p) { p.stuck_current_a = S(0); }).field) == "stuck_current_a");
  REQUIRE(bad([](P& p) { p.stuck_current_a = S(0); }).status == ehvalve::Status::out_of_range);
  static_assert(MeasurementMonitorParams<S>{}.validate().ok());
}

TEMPLATE_TEST_CASE("the monitor allocates nothing", "[measurement_monitor]", float, double) {
  using S = TestType;
  REQUIRE(ehvalve::test::allocations_during([] {
            MeasurementMonitor<S> m(MeasurementMonitorParams<S>{});
            for (int k = 0; k < 1000; ++k) (void)m.update(S(0.001) * static_cast<S>(k % 7), S(1.5));
          }) == 0);
}
