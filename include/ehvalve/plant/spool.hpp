// Solenoid plunger and spool (eq. 2, docs/MODEL.md §2.3): m*a = F_s - F_a - F_f - K*(X_0 + x), with
// the solenoid force F_s = phi*max(c, 0), LuGre friction F_a, flow force F_f and inelastic end
// stops.
#pragma once
#include <algorithm>
#include <concepts>

#include <ehvalve/plant/flow_force.hpp>
#include <ehvalve/plant/lugre_friction.hpp>
#include <ehvalve/plant/valve_params.hpp>

namespace ehvalve {

// Semi-implicit (symplectic) Euler at the plant step h: v+ = v + h*a(x, v, z), x+ = x + h*v+.
// It keeps the oscillator's energy (no numerical damping or growth; the 50 Hz frequency is off by
// (w*h)^2/24 ~ 1e-7) and is stable for the bristle spring sigma0 (w*h = 0.011 at 5 us).
// Stops at X_min and X_max are inelastic: the position is clamped and a velocity into the stop
// zeroed; the next step's force balance decides whether the spool leaves.
template <std::floating_point S>
class Spool {
 public:
  // `with_friction = false` drops F_a (for tests); the flow force vanishes with dp = 0.
  Spool(const SpoolParams<S>& spool, const FrictionParams<S>& friction,
        const FlowForceParams<S>& flow, S step_s, bool with_friction = true) noexcept
      : step_s_(step_s),
        inverse_mass_(S(1) / spool.mass_kg),
        force_per_current_n_per_a_(spool.force_per_current_n_per_a),
        stiffness_n_per_m_(spool.spring_stiffness_n_per_m()),
        preload_deflection_m_(spool.preload_deflection_m()),
        min_position_m_(spool.min_position_m),
        max_position_m_(spool.max_position_m),
        with_friction_(with_friction),
        friction_(friction, step_s),
        flow_(flow, spool.max_position_m) {
    reset(spool.min_position_m);
  }

  // One plant step with the lagged current c (A) held over it.
  void step(S lagged_current_a) noexcept {
    const S solenoid_n = force_per_current_n_per_a_ * std::max(lagged_current_a, S(0));
    const S friction_n = with_friction_ ? friction_.step(velocity_m_per_s_) : S(0);
    const S net_n = solenoid_n - friction_n - flow_.force_n(position_m_, velocity_m_per_s_) -
                    stiffness_n_per_m_ * (preload_deflection_m_ + position_m_);
    velocity_m_per_s_ += step_s_ * inverse_mass_ * net_n;
    position_m_ += step_s_ * velocity_m_per_s_;
    if (position_m_ >= max_position_m_) {
      position_m_ = max_position_m_;
      velocity_m_per_s_ = std::min(velocity_m_per_s_, S(0));
    } else if (position_m_ <= min_position_m_) {
      position_m_ = min_position_m_;
      velocity_m_per_s_ = std::max(velocity_m_per_s_, S(0));
    }
  }

  // At rest at `position_m` (clamped to the stops), bristles relaxed.
  constexpr void reset(S position_m) noexcept {
    position_m_ = std::clamp(position_m, min_position_m_, max_position_m_);
    velocity_m_per_s_ = S(0);
    friction_.reset();
  }

  // Run-time changes of the operating condition (a pressure step, worn friction): the motion and
  // the bristle deflection carry over.
  void set_friction(const FrictionParams<S>& friction) noexcept {
    const S z = friction_.bristle_deflection_m();
    friction_ = LugreFriction<S>(friction, step_s_);
    friction_.reset(z);
  }
  void set_flow_force(const FlowForceParams<S>& flow) noexcept {
    flow_ = FlowForce<S>(flow, max_position_m_);
  }

  // The lagged current that holds the spool at rest at `position_m` with relaxed bristles:
  // (K*(X_0 + x) + F_f(x, 0))/phi (eq. 5 and 31's phi*c = K*x, plus the flow force).
  [[nodiscard]] constexpr S holding_current_a(S position_m) const noexcept {
    return (stiffness_n_per_m_ * (preload_deflection_m_ + position_m) +
            flow_.force_n(position_m, S(0))) /
           force_per_current_n_per_a_;
  }

  [[nodiscard]] constexpr S position_m() const noexcept { return position_m_; }
  [[nodiscard]] constexpr S velocity_m_per_s() const noexcept { return velocity_m_per_s_; }
  [[nodiscard]] constexpr S bristle_deflection_m() const noexcept {
    return friction_.bristle_deflection_m();
  }

 private:
  S step_s_;
  S inverse_mass_;
  S force_per_current_n_per_a_;
  S stiffness_n_per_m_;
  S preload_deflection_m_;
  S min_position_m_;
  S max_position_m_;
  bool with_friction_;
  LugreFriction<S> friction_;
  FlowForce<S> flow_;
  S position_m_ = S(0);
  S velocity_m_per_s_ = S(0);
};

}  // namespace ehvalve
