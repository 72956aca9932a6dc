// The default digital controller's whole tick against independent golden data: the parameters of
// the default design for the nominal valve (tests/data/controller_params.txt, written by the
// hidden test case "[.generate]" of this file) and the expected outputs of a fixed input sequence
// (tests/data/controller_tick.txt, written by tests/golden/controller_tick.py from the equations,
// not from this code). Regenerate both with
//   ./build/release/tests/test_controller_tick_golden "[.generate]"
//   /usr/bin/python3 tests/golden/controller_tick.py
#include <algorithm>
#include <bit>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <type_traits>
#include <vector>

#include <catch2/catch.hpp>

#include <ehvalve/control/position_controller.hpp>
#include <ehvalve/design/gain_design.hpp>
#include <ehvalve/plant/valve_params.hpp>

namespace {

using namespace ehvalve;

template <class S>
using Params = DigitalControllerParams<S>;  // the default composition: dither, friction, flow force

// Every field of the controller's parameters under the name the parameter file uses.
template <class S, class F>
void visit_fields(Params<S>& p, F&& f) {
  f("tick_s", p.tick_s);
  f("input.sensor_gain_v_per_m", p.input.sensor_gain_v_per_m);
  f("input.sensor_bias_v", p.input.sensor_bias_v);
  f("predictor.beta", p.predictor.beta);
  f("predictor.l_a", p.predictor.l_a);
  f("predictor.l_d", p.predictor.l_d[0]);
  f("predictor.m_a", p.predictor.m_a);
  f("predictor.m_d", p.predictor.m_d[0]);
  auto& r = p.reference;
  f("reference.natural_frequency_hz", r.natural_frequency_hz);
  f("reference.damping_ratio", r.damping_ratio);
  f("reference.max_rate_m_per_s", r.max_rate_m_per_s);
  f("reference.input_time_constant_s", r.input_time_constant_s);
  f("reference.max_acceleration_m_per_s2", r.max_acceleration_m_per_s2);
  f("reference.jerk_lead_s", r.jerk_lead_s);
  f("reference.max_jerk_lead_m_per_s3", r.max_jerk_lead_m_per_s3);
  auto& l = p.law;
  f("law.bias_current_a", l.bias_current_a);
  f("law.max_current_a", l.max_current_a);
  f("law.length_to_current_a_per_m", l.length_to_current_a_per_m);
  f("law.feedforward", l.feedforward);
  f("law.reference_rate", l.reference_rate);
  f("law.reference_acceleration", l.reference_acceleration);
  f("law.reference_jerk", l.reference_jerk);
  f("law.error_delay_s", l.error_delay_s);
  f("law.integral", l.integral);
  f("law.rate", l.rate);
  f("law.acceleration", l.acceleration);
  f("law.proportional.inner_slope", l.proportional.inner_slope);
  f("law.proportional.outer_slope", l.proportional.outer_slope);
  f("law.proportional.knee_v", l.proportional.knee_v);
  f("law.dead_band.dead_band_width_a", l.dead_band.dead_band_width_a);
  f("law.dead_band.dither.period_ticks", l.dead_band.dither.period_ticks);
  f("law.dead_band.dither.amplitude_a", l.dead_band.dither.amplitude_a);
  f("law.friction.current_a", l.friction.current_a);
  f("law.friction.breakaway_current_a", l.friction.breakaway_current_a);
  f("law.friction.stribeck_velocity_m_per_s", l.friction.stribeck_velocity_m_per_s);
  f("law.friction.velocity_scale_m_per_s", l.friction.velocity_scale_m_per_s);
  f("law.friction.lead_s", l.friction.lead_s);
  f("law.flow_force.current_per_position_a_per_m", l.flow_force.current_per_position_a_per_m);
  f("law.flow_force.lap_m", l.flow_force.lap_m);
  f("law.flow_force.max_opening_m", l.flow_force.max_opening_m);
}

constexpr const char* params_file = EHVALVE_TEST_DATA_DIR "/controller_params.txt";
constexpr const char* golden_file = EHVALVE_TEST_DATA_DIR "/controller_tick.txt";

Params<double> default_design() { return make_digital_controller_params(ValveParams<double>{}); }

std::map<std::string, std::string> read_pairs(const char* path) {
  std::ifstream in(path);
  REQUIRE(in.good());
  std::map<std::string, std::string> out;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream row(line);
    std::string key, value;
    row >> key >> value;
    out[key] = value;
  }
  return out;
}

// The parameter file in S (a float build rounds each double value once, as a drive would store
// the design it computed on a PC); every field must be present.
template <class S>
Params<S> read_params() {
  const auto pairs = read_pairs(params_file);
  Params<S> p;
  std::size_t read = 0;
  visit_fields<S>(p, [&](const char* name, auto& field) {
    const auto it = pairs.find(name);
    INFO("field " << name);
    REQUIRE(it != pairs.end());
    using T = std::remove_reference_t<decltype(field)>;
    if constexpr (std::is_same_v<T, unsigned>) {
      field = static_cast<unsigned>(std::stoul(it->second));
    } else {
      field = static_cast<S>(std::stod(it->second));
    }
    ++read;
  });
  REQUIRE(read == pairs.size());  // no field in the file that the controller lacks
  return p;
}

// The parameters as the file writes them: %.17g, so a double reads back exactly.
std::map<std::string, std::string> as_pairs(Params<double>& p) {
  std::map<std::string, std::string> out;
  visit_fields<double>(p, [&](const char* name, auto& field) {
    using T = std::remove_reference_t<decltype(field)>;
    char text[64];
    if constexpr (std::is_same_v<T, unsigned>)
      std::snprintf(text, sizeof text, "%u", field);
    else
      std::snprintf(text, sizeof text, "%.17g", field);
    out[name] = text;
  });
  return out;
}

// One tick of tests/data/controller_tick.txt: the inputs, then the expected outputs.
struct Row {
  double reference_m, measurement_v;
  double current_a;       // I_ref
  double predicted_m;     // x̂(i+1)
  double predicted_rate;  // v̂(i+1), m/tick
  double model_error_m;   // e_m = y_x - x̂(i) (0 for a non-finite reading)
  double filtered_m;      // r_x
  double integral_m;      // x_i after the tick, m·tick
  double dither_a;        // the dither in I_ref
};

std::vector<Row> read_golden() {
  std::ifstream in(golden_file);
  REQUIRE(in.good());
  std::vector<Row> out;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream row(line);
    std::string token;
    std::vector<double> v;
    row >> token;                                        // the tick index
    while (row >> token) v.push_back(std::stod(token));  // stod reads nan and inf
    REQUIRE(v.size() == 9);
    out.push_back({v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8]});
  }
  return out;
}

// The same outputs from the controller after a step.
template <class S>
Row observe(const DigitalController<S>& c, S reference_m, S measurement_v, S current_a) {
  return {static_cast<double>(reference_m),
          static_cast<double>(measurement_v),
          static_cast<double>(current_a),
          static_cast<double>(c.predicted_position_m()),
          static_cast<double>(c.predictor().predicted_rate_m_per_tick()),
          static_cast<double>(c.model_error_m()),
          static_cast<double>(c.filtered_reference_m()),
          static_cast<double>(c.law().integral_m()),
          static_cast<double>(c.dither_a())};
}

template <class S>
std::vector<Row> run(DigitalController<S>& c, const std::vector<Row>& in, std::size_t begin,
                     std::size_t end) {
  std::vector<Row> out;
  for (std::size_t i = begin; i < end; ++i) {
    const S r = static_cast<S>(in[i].reference_m);
    const S v = static_cast<S>(in[i].measurement_v);
    const S current = c.step(r, v);
    out.push_back(observe(c, r, v, current));
  }
  return out;
}

// Each output's error relative to its own full scale over the sequence (max |expected|): a
// pointwise relative error means nothing where a signal crosses 0 (v̂ at rest, e_m).
struct Worst {
  double current = 0, predicted = 0, rate = 0, model_error = 0, filtered = 0, integral = 0;
  double current_pointwise = 0;  // |ΔI_ref|/|I_ref| where I_ref ≠ 0
};

Worst compare(const std::vector<Row>& got, const std::vector<Row>& want) {
  REQUIRE(got.size() == want.size());
  const auto scale = [&](double Row::*m) {
    double s = 0;
    for (const auto& r : want) s = std::max(s, std::abs(r.*m));
    return s;
  };
  const double s_current = scale(&Row::current_a), s_predicted = scale(&Row::predicted_m),
               s_rate = scale(&Row::predicted_rate), s_error = scale(&Row::model_error_m),
               s_filtered = scale(&Row::filtered_m), s_integral = scale(&Row::integral_m);
  Worst w;
  for (std::size_t i = 0; i < got.size(); ++i) {
    const auto& g = got[i];
    const auto& e = want[i];
    w.current = std::max(w.current, std::abs(g.current_a - e.current_a) / s_current);
    if (e.current_a > 0)
      w.current_pointwise =
          std::max(w.current_pointwise, std::abs(g.current_a - e.current_a) / e.current_a);
    w.predicted = std::max(w.predicted, std::abs(g.predicted_m - e.predicted_m) / s_predicted);
    w.rate = std::max(w.rate, std::abs(g.predicted_rate - e.predicted_rate) / s_rate);
    w.model_error = std::max(w.model_error, std::abs(g.model_error_m - e.model_error_m) / s_error);
    w.filtered = std::max(w.filtered, std::abs(g.filtered_m - e.filtered_m) / s_filtered);
    w.integral = std::max(w.integral, std::abs(g.integral_m - e.integral_m) / s_integral);
    // The dither is an exact multiple of 4a/N: equal up to the rounding of that step.
    REQUIRE(std::abs(g.dither_a - e.dither_a) <= 1e-6 * std::abs(e.dither_a) + 1e-300);
    // The clamp: never outside [0, I_max], and at a limit exactly where the golden data is.
    REQUIRE(g.current_a >= 0);
    REQUIRE(g.current_a <= s_current);
  }
  return w;
}

bool bits_equal(double a, double b) {
  return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b);
}

bool same(const Row& a, const Row& b) {
  // Bit for bit: the same arithmetic on the same state.
  return bits_equal(a.current_a, b.current_a) && bits_equal(a.predicted_m, b.predicted_m) &&
         bits_equal(a.predicted_rate, b.predicted_rate) &&
         bits_equal(a.model_error_m, b.model_error_m) && bits_equal(a.filtered_m, b.filtered_m) &&
         bits_equal(a.integral_m, b.integral_m) && bits_equal(a.dither_a, b.dither_a);
}

}  // namespace

TEST_CASE("the parameter file is the default design of the nominal valve", "[controller_tick]") {
  auto design = default_design();
  REQUIRE(design.validate().ok());
  REQUIRE(read_params<double>().validate().ok());
  const auto file = read_pairs(params_file);
  const auto now = as_pairs(design);
  REQUIRE(file.size() == now.size());
  for (const auto& [name, value] : now) {
    INFO("field " << name << ": run \"[.generate]\" and the script if the design changed");
    REQUIRE(file.count(name) == 1);
    // 1e-9 leaves room for another compiler's rounding in the design's fits.
    CHECK(std::stod(file.at(name)) == Approx(std::stod(value)).epsilon(1e-9).margin(1e-300));
  }
}

TEST_CASE("double: the tick equals the golden data within 1e-12", "[controller_tick]") {
  const auto golden = read_golden();
  REQUIRE(golden.size() == 400);
  DigitalController<double> c(read_params<double>());
  const auto got = run(c, golden, 0, golden.size());
  const auto w = compare(got, golden);
  std::printf(
      "double: max relative error (to full scale) I_ref %.3g (pointwise %.3g), x̂ %.3g, v̂ %.3g, "
      "e_m %.3g, r_x %.3g, x_i %.3g\n",
      w.current, w.current_pointwise, w.predicted, w.rate, w.model_error, w.filtered, w.integral);
  CHECK(w.current <= 1e-12);
  CHECK(w.current_pointwise <= 1e-12);
  CHECK(w.predicted <= 1e-12);
  CHECK(w.rate <= 1e-12);
  CHECK(w.model_error <= 1e-12);
  CHECK(w.filtered <= 1e-12);
  CHECK(w.integral <= 1e-12);
  // The clamp: where the golden current sits at a limit the controller's does too, exactly.
  const double max_current_a = read_params<double>().law.max_current_a;
  std::size_t at_limit = 0;
  for (std::size_t i = 0; i < got.size(); ++i)
    if (bits_equal(golden[i].current_a, 0) || bits_equal(golden[i].current_a, max_current_a)) {
      ++at_limit;
      REQUIRE(bits_equal(got[i].current_a, golden[i].current_a));
    }
  CHECK(at_limit >= 20);  // the sequence saturates both ways
}

TEST_CASE("float: the tick equals the golden data within 2e-5 of full scale", "[controller_tick]") {
  const auto golden = read_golden();
  DigitalController<float> c(read_params<float>());
  const auto got = run(c, golden, 0, golden.size());
  const auto w = compare(got, golden);
  std::printf(
      "float: max relative error (to full scale) I_ref %.3g (pointwise %.3g), x̂ %.3g, v̂ %.3g, "
      "e_m %.3g, r_x %.3g, x_i %.3g\n",
      w.current, w.current_pointwise, w.predicted, w.rate, w.model_error, w.filtered, w.integral);
  // I_ref 2e-5 (1.5e-5 measured, 1e-5 before): the jerk lead's difference of jerks, a fourth
  // difference of the shaped reference, which float resolves coarsely.
  CHECK(w.current <= 2e-5);
  CHECK(w.predicted <= 1e-5);
  CHECK(w.rate <= 1e-5);
  // r_x and x_i 2e-5: the acceleration limit carries the shaped input's per-tick step, a
  // difference of nearby positions that float resolves to its 6e-8 of the position.
  CHECK(w.filtered <= 2e-5);
  CHECK(w.integral <= 2e-5);
}

TEMPLATE_TEST_CASE("two passes with the state carried equal one pass", "[controller_tick]", float,
                   double) {
  using S = TestType;
  const auto golden = read_golden();
  const std::size_t half = golden.size() / 2;
  const auto params = read_params<S>();
  DigitalController<S> one(params);
  const auto whole = run(one, golden, 0, golden.size());

  DigitalController<S> first(params);
  const auto a = run(first, golden, 0, half);
  DigitalController<S> second = first;  // the second half from a copy
  const auto b = run(second, golden, half, golden.size());
  const auto c = run(first, golden, half, golden.size());  // and from the original
  for (std::size_t i = 0; i < half; ++i) REQUIRE(same(a[i], whole[i]));
  for (std::size_t i = half; i < golden.size(); ++i) {
    INFO("tick " << i);
    REQUIRE(same(b[i - half], whole[i]));
    REQUIRE(same(c[i - half], whole[i]));
  }
  // The state matters: a fresh controller fed the second half alone answers otherwise.
  DigitalController<S> fresh(params);
  const auto d = run(fresh, golden, half, golden.size());
  REQUIRE_FALSE(same(d.front(), whole[half]));
}

// Not run by default: writes the parameter file from the current default design.
TEST_CASE("generate tests/data/controller_params.txt", "[.generate]") {
  auto p = default_design();
  REQUIRE(p.validate().ok());
  std::ofstream out(params_file);
  REQUIRE(out.good());
  out << "# make_digital_controller_params(ValveParams<double>{}): the default digital controller\n"
         "# of the nominal valve. Written by tests/test_controller_tick_golden \"[.generate]\";\n"
         "# read by tests/golden/controller_tick.py and by that test.\n";
  std::vector<std::pair<std::string, std::string>> ordered;
  visit_fields<double>(p, [&](const char* name, auto&) { ordered.emplace_back(name, ""); });
  const auto values = as_pairs(p);
  for (const auto& [name, unused] : ordered) out << name << ' ' << values.at(name) << '\n';
  REQUIRE(out.good());
}
