#include "controller_tick.hpp"

namespace fw {
namespace {
// Statically allocated; built from default parameters at compile time, replaced at configure.
constinit Controller controller{Controller::Params{}};
}  // namespace

void controller_configure(const Controller::Params& params) noexcept {
  controller = Controller(params);
}

void controller_reset(float reference_m, float measurement_v, float current_a) noexcept {
  controller.reset_bumpless(reference_m, measurement_v, current_a);
}

float controller_tick(float reference_m, float measurement_v) noexcept {
  return controller.step(reference_m, measurement_v);
}

float controller_measured_position_m(float measurement_v) noexcept {
  return controller.measured_position_m(measurement_v);
}

float controller_predicted_position_m() noexcept { return controller.predicted_position_m(); }

float controller_integral_current_a() noexcept { return controller.integral_current_a(); }

float controller_filtered_reference_m() noexcept { return controller.filtered_reference_m(); }

}  // namespace fw
