#include "drift_tick.hpp"

namespace fw {
namespace {
// Statically allocated, from the supervisor's default monitor parameters at the 10 kHz tick; built
// by the start-up code's constructors (its window in ticks, window_s/T, is an inexact float
// division, which is not a constant expression).
ehvalve::DriftMonitor<float> drift{ehvalve::DriftMonitorParams<float>{}, 100e-6f};
}  // namespace

bool drift_tick(float integral_current_a, float reference_m) noexcept {
  return drift.update(integral_current_a, reference_m);
}

void drift_reset() noexcept { drift.reset(); }

}  // namespace fw
