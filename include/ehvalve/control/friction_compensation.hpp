// Friction feedforward on the Stribeck curve: a current the digital law adds to its output so that
// the spool's Coulomb and Stribeck friction (eq. 2) is supplied before the integral has to find it.
// A CurrentCompensation (controller_concepts.hpp). Firmware block: no libm, no heap, bounded work.
#pragma once
#include <concepts>

#include <ehvalve/control/controller_concepts.hpp>
#include <ehvalve/numeric.hpp>
#include <ehvalve/status.hpp>

namespace ehvalve {

template <std::floating_point S>
class FrictionCompensation;

// With w = ṙ_x + t_l·r̈_x (the filtered reference's rate led by t_l) and u = w/v_st,
//   i_f = sat(w/v_s)·(i_c + (i_st - i_c)·(1 - u²/8)⁸ for u² < 8, i_c beyond),
// the smooth sign (sat of numeric.hpp) times the steady friction of LuGre's curve
// F_c + (F_st - F_c)·e^{-u²} over φ, its Gaussian replaced by (1 - u²/8)⁸ (within 0.036 of it,
// C¹ where it reaches 0; three multiplications, no libm, no division). t_l = τ_a - τ - T/2 so that
// the force, which lags the current by τ_a, turns when the spool (τ + T/2 behind r_x) does. Driven
// by the reference, sensor noise cannot chatter it. i_c = i_st = 0 gives no current, but a
// controller without friction compensation leaves the block out of its type instead.
template <std::floating_point S>
struct FrictionCompensationParams {
  S current_a = S(0);                     // i_c = F_c/φ, A (Coulomb level)
  S breakaway_current_a = S(0);           // i_st = F_st/φ ≥ i_c, A (at rest); ≤ i_c: no hump
  S stribeck_velocity_m_per_s = S(5e-3);  // v_st
  S velocity_scale_m_per_s = S(1e-4);  // v_s: sat(1) ≈ 0.78 (a 5 % 1 Hz sine peaks at 0.4 mm/s)
  S lead_s = S(0);                     // t_l

  [[nodiscard]] constexpr Validation validate() const noexcept {
    if (!is_finite(current_a)) return reject(Status::not_finite, "current_a");
    if (!is_finite(breakaway_current_a)) return reject(Status::not_finite, "breakaway_current_a");
    if (!is_finite(stribeck_velocity_m_per_s))
      return reject(Status::not_finite, "stribeck_velocity_m_per_s");
    if (!is_finite(velocity_scale_m_per_s))
      return reject(Status::not_finite, "velocity_scale_m_per_s");
    if (!is_finite(lead_s)) return reject(Status::not_finite, "lead_s");
    if (!(current_a >= S(0))) return reject(Status::out_of_range, "current_a");
    if (!(breakaway_current_a >= S(0))) return reject(Status::out_of_range, "breakaway_current_a");
    if (!(stribeck_velocity_m_per_s > S(0)))
      return reject(Status::out_of_range, "stribeck_velocity_m_per_s");
    if (!(velocity_scale_m_per_s > S(0)))
      return reject(Status::out_of_range, "velocity_scale_m_per_s");
    if (!(lead_s >= S(0))) return reject(Status::out_of_range, "lead_s");
    return {};
  }

  // i_f for a rate in m/s and an acceleration in m/s² (the tick's formula with a 1 s tick).
  [[nodiscard]] constexpr S current_for(S reference_rate_m_per_s,
                                        S reference_acceleration_m_per_s2) const noexcept {
    return FrictionCompensation<S>(*this, S(1))
        .step(reference_rate_m_per_s, reference_acceleration_m_per_s2);
  }
};

// The law's friction feedforward. It reads the law's per-tick inputs (ṙ_x·T, r̈_x·T²) and folds
// 1/(T·v_s) and t_l/(T²·v_s) at construction, so that the tick multiplies and stays in SI inside:
// w/v_s, then u = (v_s/v_st)·(w/v_s).
template <std::floating_point S>
class FrictionCompensation {
 public:
  using Params = FrictionCompensationParams<S>;
  // Where a controller's law parameters hold this block's: `law.friction`.
  struct Slot {
    Params friction{};
    [[nodiscard]] constexpr const Params& params() const noexcept { return friction; }
  };

  constexpr FrictionCompensation(const Params& p, S tick_s) noexcept
      : current_a_(p.current_a),
        hump_a_(p.breakaway_current_a > p.current_a ? p.breakaway_current_a - p.current_a : S(0)),
        rate_gain_(S(1) / (tick_s * p.velocity_scale_m_per_s)),
        acceleration_gain_(p.lead_s / (tick_s * tick_s * p.velocity_scale_m_per_s)),
        stribeck_ratio_(p.velocity_scale_m_per_s / p.stribeck_velocity_m_per_s) {}

  // i_f, A, from the filtered reference's rate (m/tick) and acceleration (m/tick²).
  [[nodiscard]] constexpr S step(S reference_rate_m_per_tick,
                                 S reference_acceleration_m_per_tick2) const noexcept {
    const S w = rate_gain_ * reference_rate_m_per_tick +
                acceleration_gain_ * reference_acceleration_m_per_tick2;
    const S u = stribeck_ratio_ * w;
    const S t = S(1) - S(0.125) * u * u;
    if (!(t > S(0))) return smooth_saturation(w) * current_a_;  // far up the curve (or NaN)
    const S t2 = t * t, t4 = t2 * t2;
    return smooth_saturation(w) * (current_a_ + hump_a_ * (t4 * t4));
  }

  // The CurrentCompensation tick: i_f from the law's inputs, A.
  [[nodiscard]] constexpr S current_a(const Pidd2Inputs<S>& in) const noexcept {
    return step(in.reference_rate_m_per_tick, in.reference_acceleration_m_per_tick2);
  }

 private:
  S current_a_;
  S hump_a_;
  S rate_gain_;
  S acceleration_gain_;
  S stribeck_ratio_;
};

}  // namespace ehvalve
