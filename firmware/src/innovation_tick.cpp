#include "innovation_tick.hpp"

namespace fw {
namespace {
// Statically allocated, from the supervisor's default monitor parameters.
constinit ehvalve::InnovationMonitor<float> innovation{ehvalve::InnovationMonitorParams<float>{}};
}  // namespace

ehvalve::InnovationStatus innovation_tick(float measured_m, float predicted_m) noexcept {
  return innovation.update(measured_m, predicted_m);
}

// The scenario starts as a newly built Supervisor does: the noise estimate is learnt anew too.
void innovation_reset() noexcept { innovation.reset_noise(); }

}  // namespace fw
