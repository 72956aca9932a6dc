// The inner loop's block under measurement, the coil-current regulator in float, alone in its
// translation unit (regulator_tick.cpp) like the position controller: its code, disassembly and
// undefined symbols are its own. The plant of the scenario runs it through MeasuredRegulator once
// per PWM period (20 kHz, two calls per position tick) when the scenario's inner loop is the
// regulated coil.
#pragma once
#include <ehvalve/control/current_regulator.hpp>

namespace fw {

using Regulator = ehvalve::CurrentRegulator<float>;

// Replaces the regulator by one built from these parameters (it validates them itself).
void regulator_configure(const ehvalve::CurrentRegulatorParams<float>& params) noexcept;

// Steady state holding current_a with voltage_v.
void regulator_reset(float current_a, float voltage_v) noexcept;

// One PWM period: reference and sensed current (A), velocity estimate (m/s) to the bridge voltage
// of the next period (V). Never inlined, so the tick has two markers for the instruction count.
[[gnu::noinline]] float regulator_tick(float reference_a, float measured_a,
                                       float velocity_m_per_s) noexcept;

// Whether the last tick's output was clamped to the supply.
bool regulator_saturated() noexcept;

// The plant's regulator type (ehvalve::CurrentRegulatorBlock): forwards to the one statically
// allocated regulator, so the plant's calls are the measured tick.
struct MeasuredRegulator {
  explicit MeasuredRegulator(const ehvalve::CurrentRegulatorParams<float>& params) noexcept {
    regulator_configure(params);
  }
  float step(float reference_a, float measured_a, float velocity_m_per_s) noexcept {
    return regulator_tick(reference_a, measured_a, velocity_m_per_s);
  }
  void reset(float current_a, float voltage_v) noexcept { regulator_reset(current_a, voltage_v); }
  [[nodiscard]] bool saturated() const noexcept { return regulator_saturated(); }
};

}  // namespace fw
