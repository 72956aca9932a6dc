#include "controller_tick.hpp"

#include <ehvalve/control/emc_predictor.hpp>
#include <ehvalve/design/predictor_design.hpp>

namespace fw {
namespace {
// The paper's predictor (Table 2), its gains computed at compile time.
constinit ehvalve::EmcPredictor<float, 4> predictor{ehvalve::paper_predictor_gains<float>()};
}  // namespace

void controller_start(float, float measurement_v, float) noexcept { predictor.reset(measurement_v); }

float controller_tick(float, float measurement_v) noexcept {
  return predictor.update(measurement_v).position_m;
}

}  // namespace fw
