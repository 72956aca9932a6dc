#include "controller_tick.hpp"

namespace fw {
namespace {
// Statically allocated; built from default parameters at compile time, replaced at configure.
constinit Controller controller{Controller::Params{}};
}  // namespace

void controller_configure(const Controller::Params& params) noexcept { controller = Controller(params); }

void controller_reset(float reference_m, float measurement_v, float current_a) noexcept {
  controller.reset_bumpless(reference_m, measurement_v, current_a);
}

float controller_tick(float reference_m, float measurement_v) noexcept {
  return controller.step(reference_m, measurement_v);
}

}  // namespace fw
