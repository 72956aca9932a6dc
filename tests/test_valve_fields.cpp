// The valve's field table (sim/valve_fields.hpp) and the tools' valve files built on it
// (examples/valve_file.hpp): every field once, reached by its key path, named as validate() names
// it; files round-trip, fill from the nominal valve and reject bad keys, types and values.
#include <cmath>
#include <set>
#include <string>

#include <catch2/catch.hpp>

#include <ehvalve/sim/valve_fields.hpp>

#include "../examples/valve_file.hpp"

using namespace ehvalve;

TEMPLATE_TEST_CASE("every real field is reached by its key path and validate() names it there",
                   "[valve_fields]", float, double) {
  using S = TestType;
  std::set<std::string_view> paths;
  std::size_t reals = 0;
  for (const ValveField<S>& f : valve_fields<S>()) {
    CHECK(paths.insert(f.path).second);  // once
    if (f.kind == FieldKind::count) continue;
    for (std::size_t k = 0; k < (f.kind == FieldKind::numbers ? f.size : 1); ++k) {
      ValveParams<S> v;
      S& x = f.kind == FieldKind::number ? f.number(v) : f.numbers(v)[k];
      x = std::numeric_limits<S>::quiet_NaN();
      const Validation bad = v.validate();
      INFO(f.path);
      if (f.path == "sensor.saturation_v") {
        // validate() meets it first as sensor.bias_v's bound (|b_0| <= V_m,max).
        CHECK(std::string_view(bad.field) == "sensor.bias_v");
      } else {
        CHECK(bad.status == Status::not_finite);
        CHECK(std::string_view(bad.field) == f.path);
      }
      std::string element(f.path);
      if (f.kind == FieldKind::numbers) {
        element += '[';
        element += std::to_string(k);
        element += ']';
      }
      CHECK(valve_number(v, element) == &x);
      ++reals;
    }
  }
  CHECK(reals == 52);  // 49 numbers and the 3 ripple harmonics: every rule of validate()
  ValveParams<S> v;
  CHECK(valve_number(v, "friction") == nullptr);
  CHECK(valve_number(v, "substeps") == nullptr);
  CHECK(valve_number(v, "sensor.ripple_amplitude_v") == nullptr);
  CHECK(valve_number(v, "sensor.ripple_amplitude_v[3]") == nullptr);
  CHECK(valve_number(v, "friction.coulomb_n[0]") == nullptr);
}

TEST_CASE("a valve file round-trips, fills from the nominal valve and names what it rejects",
          "[valve_fields]") {
  ValveParams<double> mine;
  mine.friction.coulomb_n = 1.0;
  mine.friction.stiction_n = 1.6;
  mine.hysteresis.dead_band_width_a = 0.4;
  mine.flow.pressure_drop_pa = 50e5;
  mine.substeps = 10;
  mine.sensor.ripple_amplitude_v[2] = 2e-3;
  ValveParams<double> back;
  std::string error;
  REQUIRE(cli::parse_valve_json(cli::valve_json(mine).dump(), "t", back, error));
  for (const ValveField<double>& f : valve_fields<double>())
    CHECK(cli::field_text(back, f.path) == cli::field_text(mine, f.path));

  ValveParams<double> partial;
  cli::TypedValues given;
  REQUIRE(
      cli::parse_valve_json(R"({"friction": {"coulomb_n": 7e-1}})", "t", partial, error, &given));
  CHECK(partial.friction.coulomb_n == Approx(0.7));
  CHECK(partial.friction.stiction_n == Approx(ValveParams<double>{}.friction.stiction_n));
  CHECK(given == cli::TypedValues{{"friction.coulomb_n", "7e-1"}});

  const auto rejected = [&](const char* text) {
    ValveParams<double> v;
    const bool ok = cli::parse_valve_json(text, "f.json", v, error);
    CHECK(error.find('\n') == std::string::npos);
    return !ok && error.starts_with("valve file f.json: ");
  };
  CHECK(rejected(R"({"friction": {"colomb_n": 1}})"));
  CHECK(error.find("unknown key friction.colomb_n") != std::string::npos);
  CHECK(rejected(R"({"coil": {"inductance_h": 0.02, "inductance_h": 0.001}})"));
  CHECK(error.find("key coil.inductance_h is given twice") != std::string::npos);
  CHECK(rejected(R"({"coil": {"inductance_h": 0.02}, "coil": {"resistance_ohm": 4}})"));
  CHECK(error.find("key coil is given twice") != std::string::npos);
  CHECK(rejected(R"({"frction": {"coulomb_n": 1}})"));
  CHECK(error.find("unknown key frction") != std::string::npos);
  CHECK(rejected(R"({"friction": 1})"));
  CHECK(error.find("friction = 1: expected an object") != std::string::npos);
  CHECK(rejected(R"({"friction": {"coulomb_n": "1"}})"));
  CHECK(error.find("friction.coulomb_n = \"1\": expected a number") != std::string::npos);
  CHECK(rejected(R"({"substeps": -3})"));
  CHECK(error.find("substeps = -3: expected a whole number") != std::string::npos);
  CHECK(rejected(R"({"sensor": {"ripple_amplitude_v": [1, 2]}})"));
  CHECK(error.find("expected an array of 3 numbers") != std::string::npos);
  CHECK(rejected(R"({"friction": {"coulomb_n": 2}})"));  // above the nominal stiction 0.8
  CHECK(error.find(
            "friction.stiction_n = 0.8 is out of range (from friction.coulomb_n = 2 to 1e+30)") !=
        std::string::npos);
  CHECK(rejected(R"({"current": {"delay_s": -1e-3}})"));
  // A range of its own is quoted from the table validate() checks.
  CHECK(error.find("current.delay_s = -1e-3 is out of range (from 0 to 0.0005)") !=
        std::string::npos);
  CHECK(rejected(R"({"tick_s": 1.0})"));
  CHECK(error.find("tick_s = 1.0 is out of range (above 0 and at most 0.01)") != std::string::npos);
  CHECK(rejected(R"({"friction": {"viscous_n_s_per_m": -2}})"));
  CHECK(error.find("(from 0 to 1e+30)") != std::string::npos);
  CHECK(rejected(R"({"tick_s": {}})"));
  CHECK(error.find("tick_s = {}: expected a number") != std::string::npos);
  CHECK(rejected(R"({"sensor": {"saturation_v": 1e-300}})"));
  CHECK(error.find("sensor.bias_v = 0.005 is out of range (from -sensor.saturation_v to "
                   "sensor.saturation_v = 1e-300)") != std::string::npos);
  CHECK(rejected(R"({"regulator": {"supply_v": 2e4}})"));
  CHECK(error.find("regulator.supply_v = 2e4 is out of range (above 0 and below 10000)") !=
        std::string::npos);
  CHECK(rejected(R"({"substeps": 0})"));
  CHECK(error.find("substeps = 0 is out of range (a whole number from 1 to 1000)") !=
        std::string::npos);
  // A number beyond a double is named by its key path, as typed; a syntax error without
  // nlohmann's exception tag.
  CHECK(rejected(R"({"spool": {"mass_kg": 1e400}})"));
  CHECK(error ==
        "valve file f.json: spool.mass_kg = 1e400 is out of range (beyond a double's "
        "1.8e308)");
  CHECK(rejected(R"({"sensor": {"ripple_amplitude_v": [0, -1e999, 0]}})"));
  CHECK(error.find("sensor.ripple_amplitude_v[1] = -1e999 is out of range") != std::string::npos);
  {
    ValveParams<double> v;
    CHECK_FALSE(cli::parse_valve_json(std::string_view("{}\0junk", 7), "f.json", v, error));
    CHECK(error == "valve file f.json: a NUL byte at offset 2 (not a text file)");
  }
  CHECK(rejected(R"({"friction": {"coulomb_n": 1,}})"));
  CHECK(error.starts_with("valve file f.json: parse error at line 1"));
  // A rule across fields names the field checked and what it was checked against.
  CHECK(rejected(R"({"regulator": {"bandwidth_hz": 100}})"));
  CHECK(error.find("regulator.disturbance_bandwidth_hz = 200.0 is out of range (from 0 to "
                   "regulator.bandwidth_hz = 100)") != std::string::npos);
  CHECK(rejected(
      R"({"coil": {"pwm_frequency_hz": 16000}, "regulator": {"pwm_frequency_hz": 16000}})"));
  CHECK(error.find("coil.pwm_frequency_hz = 16000 is out of range (a whole number of PWM periods "
                   "per tick (tick_s = 0.0001 s)") != std::string::npos);
  // Values are quoted as typed, arrays too.
  CHECK(rejected(R"({"substeps": 2.50})"));
  CHECK(error == "valve file f.json: substeps = 2.50: expected a whole number");
  CHECK(rejected(R"({"sensor": {"ripple_amplitude_v": [0, 2E-3]}})"));
  CHECK(error.find("sensor.ripple_amplitude_v = [0, 2E-3]: expected an array of 3") !=
        std::string::npos);
  CHECK(rejected(R"({"sensor": {"ripple_amplitude_v": [0, "x", 1]}})"));
  CHECK(error.find(R"(sensor.ripple_amplitude_v = [0,"x",1]: expected)") != std::string::npos);
  CHECK(rejected(R"({"sensor": {"resolution_v": 1e-320}})"));
  CHECK(error.find("sensor.resolution_v = 1e-320 is out of range (0 for an exact reading, else "
                   "from 1e-9 to 1)") != std::string::npos);
  CHECK(rejected(R"({"sensor": 1e400})"));
  CHECK(error == "valve file f.json: sensor = 1e400: expected an object");
  CHECK(rejected(R"({"sensor": {"ripple_amplitude_v": [0, 1e400, 0]}})"));
  CHECK(error.find("sensor.ripple_amplitude_v[1] = 1e400 is out of range") != std::string::npos);
  // One field by two spellings, nested and dotted: given twice.
  CHECK(rejected(R"({"sensor": {"bias_v": 0}, "sensor.bias_v": 1e-3})"));
  CHECK(error.find("key sensor.bias_v is given twice") != std::string::npos);
  CHECK(rejected(R"({"substeps": 2, "substeps": 4})"));
  CHECK(error.find("key substeps is given twice") != std::string::npos);
  {
    ValveParams<double> v;
    REQUIRE(cli::parse_valve_json(R"({"substeps": 10, "sensor.bias_v": 2e-3})", "f", v, error));
    CHECK(v.substeps == 10);
    CHECK(v.sensor.bias_v == Approx(2e-3).epsilon(0));
    CHECK_FALSE(cli::parse_valve_json(R"({"substeps": -0})", "f", v, error));  // 0 steps
    CHECK(error.find("substeps = 0 is out of range") != std::string::npos);
  }
  CHECK(rejected(R"({"spool": {"mass_kg": -1.50e-3}})"));
  CHECK(error.find("spool.mass_kg = -1.50e-3 is out of range") != std::string::npos);
  CHECK(rejected("[1, 2]"));
  CHECK(rejected("{"));
}

TEST_CASE("a message quotes a field as its file typed it while the field holds that value") {
  ValveParams<double> valve;
  valve.flow.pressure_drop_pa = 1e7;
  valve.sensor.ripple_amplitude_v = {0, 2e-3, 0};
  const cli::TypedValues typed{{"flow.pressure_drop_pa", "100e5"},
                               {"sensor.ripple_amplitude_v", "[0, 2E-3, 0.0]"},
                               {"substeps", "20"}};
  CHECK(cli::quoted(valve, "flow.pressure_drop_pa", &typed) == "100e5");
  CHECK(cli::quoted(valve, "sensor.ripple_amplitude_v", &typed) == "[0, 2E-3, 0.0]");
  CHECK(cli::quoted(valve, "substeps", &typed) == "20");
  // Replaced since (an option, the plant's regulator): the value held, not the file's text.
  valve.flow.pressure_drop_pa = 2e6;
  valve.sensor.ripple_amplitude_v[2] = 1e-3;
  valve.substeps = 10;
  CHECK(cli::quoted(valve, "flow.pressure_drop_pa", &typed) == "2000000.0");
  CHECK(cli::quoted(valve, "sensor.ripple_amplitude_v", &typed) ==
        cli::field_text(valve, "sensor.ripple_amplitude_v"));
  CHECK(cli::quoted(valve, "substeps", &typed) == "10");
  CHECK(cli::quoted(valve, "spool.mass_kg", &typed) == cli::field_text(valve, "spool.mass_kg"));
  CHECK(cli::quoted(valve, "spool.mass_kg", nullptr) == cli::field_text(valve, "spool.mass_kg"));
}
