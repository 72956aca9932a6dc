#include "controller_tick.hpp"

#include <ehvalve/control/innovation_monitor.hpp>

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

}  // namespace fw

// The supervisor's innovation monitor alone, for its instruction count beside the controller's:
// one call per tick with the input stage's y_x and the predictor's x̂ (Supervisor::step makes the
// same call). Kept in the image by `used`; a scenario may call it through this declaration.
namespace fw {
namespace {
constinit ehvalve::InnovationMonitor<float> innovation{ehvalve::InnovationMonitorParams<float>{}};
}  // namespace

[[gnu::noinline, gnu::used]] ehvalve::InnovationStatus innovation_tick(float measured_m,
                                                                       float predicted_m) noexcept;
ehvalve::InnovationStatus innovation_tick(float measured_m, float predicted_m) noexcept {
  return innovation.update(measured_m, predicted_m);
}
}  // namespace fw
