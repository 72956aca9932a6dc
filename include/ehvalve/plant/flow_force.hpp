// Flow force closing the valve on both sides (docs/MODEL.md §2.3, Merritt), part of F_f in eq. 2:
// F_f = k_f*sgn(x)*min(|x| - lap, X_max - lap) + b_f*v while |x| > lap, zero inside the lap.
#pragma once
#include <algorithm>
#include <concepts>

#include <ehvalve/plant/valve_params.hpp>

namespace ehvalve {

// k_f = 0.43*w_f*dp (steady, capped at full port opening X_max) and b_f =
// 2*L_d*C_d*w_f*sqrt(rho*dp) (transient damping); both vanish at dp = 0.
template <std::floating_point S>
class FlowForce {
 public:
  // `max_opening_m` is the spool's end stop X_max, where the port is fully open.
  FlowForce(const FlowForceParams<S>& params, S max_opening_m) noexcept
      : stiffness_n_per_m_(params.steady_stiffness_n_per_m()),
        damping_n_s_per_m_(params.damping_n_s_per_m()),
        lap_m_(params.lap_m),
        max_stroke_m_(max_opening_m - params.lap_m) {}

  // N, positive when it pushes towards negative x (it always pushes towards x = 0).
  [[nodiscard]] constexpr S force_n(S position_m, S velocity_m_per_s) const noexcept {
    const S opening = (position_m < S(0) ? -position_m : position_m) - lap_m_;
    if (!(opening > S(0))) return S(0);
    const S steady = stiffness_n_per_m_ * std::min(opening, max_stroke_m_);
    return (position_m > S(0) ? steady : -steady) + damping_n_s_per_m_ * velocity_m_per_s;
  }

  [[nodiscard]] constexpr S steady_stiffness_n_per_m() const noexcept { return stiffness_n_per_m_; }
  [[nodiscard]] constexpr S damping_n_s_per_m() const noexcept { return damping_n_s_per_m_; }

 private:
  S stiffness_n_per_m_;
  S damping_n_s_per_m_;
  S lap_m_;
  S max_stroke_m_;
};

}  // namespace ehvalve
