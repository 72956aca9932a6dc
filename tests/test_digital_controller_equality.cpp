// DigitalController<S>, the composed default design, reproduces the I_ref that the hand-composed
// controller gave before the composition refactor (tests/golden/digital_controller_iref.cpp
// recorded it): a closed-loop run against the nominal valve, 70 % triangle at 10 Hz for 0.1 s.
#include <cstdio>
#include <fstream>
#include <string>
#include <type_traits>
#include <vector>

#include <catch2/catch.hpp>

#include <ehvalve/design/gain_design.hpp>
#include <ehvalve/plant/valve.hpp>
#include <ehvalve/sim/closed_loop.hpp>
#include <ehvalve/sim/reference.hpp>

namespace {
std::vector<double> recorded(const char* name) {
  std::ifstream in(std::string(EHVALVE_TEST_DATA_DIR) + "/" + name);
  std::vector<double> out;
  for (std::string line; std::getline(in, line);) out.push_back(std::stod(line));
  return out;
}

template <class S>
std::vector<S> run() {
  const auto valve = ehvalve::ValveParams<S>{};
  ehvalve::DigitalController<S> controller = ehvalve::make_digital_controller(valve);
  ehvalve::ValvePlant<S> plant(valve, 7);
  plant.reset_at(S(0));
  const auto r = ehvalve::Reference<S>::from_stroke(ehvalve::Waveform::triangle, S(0.7), S(10),
                                                    valve.spool.max_position_m);
  return ehvalve::simulate<S>(plant, controller, r, 1000).i_ref_a;
}
}  // namespace

static_assert(std::is_same_v<decltype(ehvalve::make_digital_controller(
                                 std::declval<const ehvalve::ValveParams<double>&>())),
                             ehvalve::DigitalController<double>>);

TEMPLATE_TEST_CASE("DigitalController reproduces the recorded I_ref of the default design",
                   "[digital_controller]", float, double) {
  using S = TestType;
  const auto expected = recorded(std::is_same_v<S, double> ? "digital_controller_iref_double.txt"
                                                           : "digital_controller_iref_float.txt");
  const auto got = run<S>();
  REQUIRE(expected.size() == 1000);
  REQUIRE(got.size() == expected.size());
  std::size_t differing = 0;
  for (std::size_t k = 0; k < got.size(); ++k) {
    INFO("tick " << k);
    // The same operations in the same order: equal to the last bit (1e-12 would admit a
    // reordering; float rounding is then exact as well).
    const double value = static_cast<double>(got[k]);
    REQUIRE(value == Approx(expected[k]).epsilon(1e-12).margin(1e-15));
    if (value < expected[k] || value > expected[k]) ++differing;
  }
  INFO(differing << " ticks differ in their last bits");
  CHECK(differing == 0);
}
