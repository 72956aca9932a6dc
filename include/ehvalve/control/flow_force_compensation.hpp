// Steady flow-force feedforward (eq. 2's F_f) for a known pressure drop: the current the digital
// law adds so that the flow force at the filtered reference is balanced before the integral has
// to find it. A CurrentCompensation (controller_concepts.hpp). Firmware block: no libm, no heap.
#pragma once
#include <concepts>

#include <ehvalve/control/controller_concepts.hpp>
#include <ehvalve/numeric.hpp>
#include <ehvalve/status.hpp>

namespace ehvalve {

template <std::floating_point S>
class FlowForceCompensation;

// The current that balances k_f·sgn(r)·min((|r| - lap)⁺, X_max - lap) at the filtered reference
// r_x, i.e. i = (k_f/φ)·sgn(r_x)·min((|r_x| - lap)⁺, X_max - lap): continuous in r_x, so no jump in
// I_ref. It needs the pressure drop (measured, as on the paper's rig); a controller that does not
// know it leaves the block out of its type and the flow force to the integral.
template <std::floating_point S>
struct FlowForceCompensationParams {
  S current_per_position_a_per_m = S(0);  // k_f/φ, A/m
  S lap_m = S(0.05e-3);
  S max_opening_m = S(1.25e-3);  // X_max, where the port is fully open

  [[nodiscard]] constexpr Validation validate() const noexcept {
    if (!is_finite(current_per_position_a_per_m))
      return reject(Status::not_finite, "current_per_position_a_per_m");
    if (!is_finite(lap_m)) return reject(Status::not_finite, "lap_m");
    if (!is_finite(max_opening_m)) return reject(Status::not_finite, "max_opening_m");
    if (!(current_per_position_a_per_m >= S(0)))
      return reject(Status::out_of_range, "current_per_position_a_per_m");
    if (!(lap_m >= S(0) && max_opening_m > lap_m)) return reject(Status::out_of_range, "lap_m");
    return {};
  }

  [[nodiscard]] constexpr S current_for(S reference_m) const noexcept {
    return FlowForceCompensation<S>(*this).step(reference_m);
  }
};

// The law's flow-force feedforward, with the port's travel X_max - lap computed once.
template <std::floating_point S>
class FlowForceCompensation {
 public:
  using Params = FlowForceCompensationParams<S>;
  // Where a controller's law parameters hold this block's: `law.flow_force`.
  struct Slot {
    Params flow_force{};
    [[nodiscard]] constexpr const Params& params() const noexcept { return flow_force; }
  };

  // A static map of r_x: the tick does not enter it (the argument is there for the concept).
  constexpr explicit FlowForceCompensation(const Params& p, S /*tick_s*/ = S(0)) noexcept
      : current_per_position_a_per_m_(p.current_per_position_a_per_m),
        lap_m_(p.lap_m),
        travel_m_(p.max_opening_m - p.lap_m) {}

  // One comparison decides both the sign and the lap (the same values as with |r_x| and sgn), A.
  [[nodiscard]] constexpr S step(S reference_m) const noexcept {
    if (reference_m > lap_m_) return current_per_position_a_per_m_ * opening(reference_m - lap_m_);
    if (reference_m < -lap_m_)
      return -current_per_position_a_per_m_ * opening(-reference_m - lap_m_);
    return S(0);  // inside the lap, or NaN
  }

  // The CurrentCompensation tick: the current at the law's r_x, A.
  [[nodiscard]] constexpr S current_a(const Pidd2Inputs<S>& in) const noexcept {
    return step(in.reference_m);
  }

 private:
  [[nodiscard]] constexpr S opening(S beyond_lap_m) const noexcept {
    return beyond_lap_m > travel_m_ ? travel_m_ : beyond_lap_m;
  }

  S current_per_position_a_per_m_;
  S lap_m_;
  S travel_m_;
};

}  // namespace ehvalve
