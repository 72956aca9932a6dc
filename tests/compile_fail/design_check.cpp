// A constexpr design is checked at compile time (docs/MODEL.md §4.2). Built by try_compile with
// EHVALVE_DESIGN = 0 (valid: must compile), 1 (γ = 1.5, outside (0, 1]: must fail in the
// consteval design) or 2 (gains taken unchecked from γ = {-0.2, 0.4, 0.04, 0.04}: β = c_3 = 0.28
// passes the gains' own check 0 < β < 2, but the eigenvalue λ = 1 - γ = 1.2 lies outside the unit
// circle, so only the stability test of validate() rejects it). compile_fail.cmake matches each
// failure's diagnostic, so a case that fails for another reason does not pass.
#include <array>
#include <string_view>

#include <ehvalve/control/position_controller.hpp>
#include <ehvalve/design/predictor_design.hpp>

#ifndef EHVALVE_DESIGN
#error "define EHVALVE_DESIGN to 0, 1 or 2"
#endif

namespace {
[[maybe_unused]] constexpr std::array<double, 4> gamma_valid = {0.4, 0.4, 0.04, 0.04};
[[maybe_unused]] constexpr std::array<double, 4> gamma_out_of_range = {1.5, 0.4, 0.04, 0.04};
[[maybe_unused]] constexpr std::array<double, 4> gamma_unstable = {-0.2, 0.4, 0.04, 0.04};

constexpr ehvalve::DigitalControllerParams<double> design() {
  ehvalve::DigitalControllerParams<double> p;
#if EHVALVE_DESIGN == 0
  p.predictor = ehvalve::compile_time_predictor_gains(gamma_valid);
#elif EHVALVE_DESIGN == 1
  p.predictor =
      ehvalve::compile_time_predictor_gains(gamma_out_of_range);  // not a constant expression
#else
  p.predictor = ehvalve::predictor_gains(ehvalve::predictor_coefficients(gamma_unstable), {0.0});
#endif
  return p;
}
constexpr auto params = design();
constexpr ehvalve::Validation verdict = params.validate();
// The reason is spelled out so that the test can tell the stability test from any other check.
static_assert(verdict.ok() || verdict.status != ehvalve::Status::unstable ||
                  std::string_view(verdict.field) != "predictor",
              "ehvalve design check: the predictor is unstable");
static_assert(verdict.ok(), "ehvalve design check: the frozen design must be valid");
}  // namespace

int main() { return 0; }
