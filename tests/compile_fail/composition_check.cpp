// A controller is composed from block types checked by concepts (controller_concepts.hpp): a block
// that does not fit fails with the concept's name, not deep inside the tick. Built by try_compile
// with EHVALVE_COMPOSITION = 0 (a user's compensation that fits: must compile), 1 (a compensation
// whose current is not a scalar: must fail on CurrentCompensation) or 2 (a compensation given
// where the dead-band policy goes: must fail on DeadBandCompensator). compile_fail.cmake matches
// each failure's diagnostic.
#include <ehvalve/control/position_controller.hpp>

#ifndef EHVALVE_COMPOSITION
#error "define EHVALVE_COMPOSITION to 0, 1 or 2"
#endif

namespace {
struct ViscousParams {
  double current_per_rate_a_s_per_m = 0.0;
  [[nodiscard]] constexpr ehvalve::Validation validate() const noexcept { return {}; }
};

// A user's compensation: a viscous term on the filtered reference's rate.
struct Viscous {
  using Params = ViscousParams;
  struct Slot {
    Params viscous{};
    [[nodiscard]] constexpr const Params& params() const noexcept { return viscous; }
  };
  constexpr Viscous(const Params& p, double tick_s) noexcept
      : gain_(p.current_per_rate_a_s_per_m / tick_s) {}
#if EHVALVE_COMPOSITION == 1
  constexpr void current_a(const ehvalve::Pidd2Inputs<double>&) const noexcept {}
#else
  [[nodiscard]] constexpr double current_a(const ehvalve::Pidd2Inputs<double>& in) const noexcept {
    return gain_ * in.reference_rate_m_per_tick;
  }
#endif
  double gain_;
};

#if EHVALVE_COMPOSITION == 2
using Controller = ehvalve::PositionController<double, 4, Viscous>;
#else
using Controller =
    ehvalve::PositionController<double, 4, ehvalve::DitherCompensation<double>, Viscous>;
#endif
}  // namespace

int main() {
  Controller c(Controller::Params{});
  return c.step(0.0, 0.0) >= 0.0 ? 0 : 1;
}
