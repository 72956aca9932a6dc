// A constexpr design is checked at compile time (issue 7 item 3). Built by try_compile with
// EHVALVE_DESIGN = 0 (valid: must compile), 1 (γ = 1.5, outside (0, 1]: must fail) or 2 (γ = 2.5
// taken unchecked, an eigenvalue λ = 1 - γ = -1.5 outside the unit circle: must fail).
#include <ehvalve/control/position_controller.hpp>
#include <ehvalve/design/predictor_design.hpp>

#include <array>

#ifndef EHVALVE_DESIGN
#error "define EHVALVE_DESIGN to 0, 1 or 2"
#endif

namespace {
[[maybe_unused]] constexpr std::array<double, 4> gamma_valid = {0.4, 0.4, 0.04, 0.04};
[[maybe_unused]] constexpr std::array<double, 4> gamma_out_of_range = {1.5, 0.4, 0.04, 0.04};
[[maybe_unused]] constexpr std::array<double, 4> gamma_unstable = {2.5, 0.4, 0.04, 0.04};

constexpr ehvalve::PositionControllerParams<double, 4> design() {
  ehvalve::PositionControllerParams<double, 4> p;
#if EHVALVE_DESIGN == 0
  p.predictor = ehvalve::compile_time_predictor_gains(gamma_valid);
#elif EHVALVE_DESIGN == 1
  p.predictor = ehvalve::compile_time_predictor_gains(gamma_out_of_range);  // not a constant expression
#else
  p.predictor = ehvalve::predictor_gains(ehvalve::predictor_coefficients(gamma_unstable), {0.0});
#endif
  return p;
}
constexpr auto params = design();
static_assert(params.validate().ok(), "the frozen design must be valid and its predictor stable");
}  // namespace

int main() { return 0; }
