#include "regulator_tick.hpp"

namespace fw {
namespace {
// Statically allocated; designed from default parameters at compile time, replaced at configure.
constinit Regulator regulator{ehvalve::CurrentRegulatorParams<float>{}};
}  // namespace

void regulator_configure(const ehvalve::CurrentRegulatorParams<float>& params) noexcept {
  regulator = Regulator(params);
}

void regulator_reset(float current_a, float voltage_v) noexcept {
  regulator.reset(current_a, voltage_v);
}

float regulator_tick(float reference_a, float measured_a, float velocity_m_per_s) noexcept {
  return regulator.step(reference_a, measured_a, velocity_m_per_s);
}

bool regulator_saturated() noexcept { return regulator.saturated(); }

}  // namespace fw
