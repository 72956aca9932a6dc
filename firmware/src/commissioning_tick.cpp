#include "commissioning_tick.hpp"

namespace fw {
namespace {
// Statically allocated; replaced at configure by a test for the drive's own settings.
constinit ehvalve::CoilIdentification<float> test{ehvalve::CoilIdentificationParams<float>{},
                                                  ehvalve::CurrentRegulatorParams<float>{}};
}  // namespace

void commissioning_configure(const ehvalve::CurrentRegulatorParams<float>& drive) noexcept {
  test = ehvalve::CoilIdentification<float>(
      ehvalve::CoilIdentificationParams<float>::for_drive(drive), drive);
}

float commissioning_tick(float measured_a) noexcept { return test.step(measured_a); }

void commissioning_note_position_m(float position_m) noexcept { test.note_position_m(position_m); }

bool commissioning_done() noexcept { return test.done(); }

ehvalve::CoilEstimate<float> commissioning_estimate() noexcept { return test.estimate(); }

}  // namespace fw
