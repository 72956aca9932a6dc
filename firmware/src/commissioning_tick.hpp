// The drive's commissioning test of its coil (control/coil_identification.hpp) in float, alone in
// its translation unit (commissioning_tick.cpp) like the loops' ticks: its code, disassembly and
// undefined symbols are its own. The plant of the scenario runs it through MeasuredCommissioning,
// once per PWM period in the regulator's place, before the loops start (when the scenario's inner
// loop is the regulated coil).
#pragma once
#include <ehvalve/control/coil_identification.hpp>

namespace fw {

// Starts a new test for a drive's regulator settings (CoilIdentificationParams::for_drive).
void commissioning_configure(const ehvalve::CurrentRegulatorParams<float>& drive) noexcept;

// One PWM period: the sensed current (A) to the bridge voltage of the next period (V). Never
// inlined, so the step has two markers for the instruction count.
[[gnu::noinline]] float commissioning_tick(float measured_a) noexcept;

void commissioning_note_position_m(float position_m) noexcept;
bool commissioning_done() noexcept;
ehvalve::CoilEstimate<float> commissioning_estimate() noexcept;

// The plant's commissioning type (ehvalve::CoilCommissioningBlock): forwards to the one statically
// allocated test, so the plant's calls are the measured step.
struct MeasuredCommissioning {
  explicit MeasuredCommissioning(const ehvalve::CurrentRegulatorParams<float>& drive) noexcept {
    commissioning_configure(drive);
  }
  float step(float /*reference_a*/, float measured_a, float /*velocity_m_per_s*/) noexcept {
    return commissioning_tick(measured_a);
  }
  void reset(float /*current_a*/, float /*voltage_v*/) noexcept {}
  [[nodiscard]] bool saturated() const noexcept { return false; }
  void note_position_m(float position_m) noexcept { commissioning_note_position_m(position_m); }
  [[nodiscard]] bool done() const noexcept { return commissioning_done(); }
  [[nodiscard]] ehvalve::CoilEstimate<float> estimate() const noexcept {
    return commissioning_estimate();
  }
  [[nodiscard]] static constexpr unsigned max_periods() noexcept {
    return ehvalve::CoilIdentificationParams<float>{}.max_periods();
  }
};

}  // namespace fw
