// Records the default digital controller's I_ref in closed loop against the nominal valve (70 %
// triangle at 10 Hz for 0.1 s, regulated coil, plant seed 7), one hexadecimal float per tick, so
// that test_digital_controller_equality.cpp proves a refactoring keeps its numbers. Regenerate
// (only when the default design is meant to change) from the source tree:
//   cmake --build --preset release --target golden_digital_controller_iref
//   g=build/release/tests/golden_digital_controller_iref
//   $g double > tests/data/digital_controller_iref_double.txt
//   $g float > tests/data/digital_controller_iref_float.txt
#include <cstdio>
#include <cstring>

#include <ehvalve/design/gain_design.hpp>
#include <ehvalve/plant/valve.hpp>
#include <ehvalve/sim/closed_loop.hpp>
#include <ehvalve/sim/reference.hpp>

namespace {
template <class S>
int print() {
  const auto valve = ehvalve::ValveParams<S>{};
  auto controller = ehvalve::make_digital_controller(valve);
  ehvalve::ValvePlant<S> plant(valve, 7);
  plant.reset_at(S(0));
  const auto r = ehvalve::Reference<S>::from_stroke(ehvalve::Waveform::triangle, S(0.7), S(10),
                                                    valve.spool.max_position_m);
  const auto t = ehvalve::simulate<S>(plant, controller, r, 1000);
  for (const S i : t.i_ref_a) std::printf("%a\n", static_cast<double>(i));
  return 0;
}
}  // namespace

int main(int argc, char** argv) {
  if (argc == 2 && std::strcmp(argv[1], "double") == 0) return print<double>();
  if (argc == 2 && std::strcmp(argv[1], "float") == 0) return print<float>();
  std::fputs("usage: golden_digital_controller_iref double|float\n", stderr);
  return 2;
}
