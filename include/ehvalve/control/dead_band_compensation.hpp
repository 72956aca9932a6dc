// Dead-band and friction compensation, policies of the digital law (SPEC §4.3): what the law adds
// to its current reference so that the solenoid's play operator (eq. 6) and Coulomb friction
// (eq. 2) are inverted. Firmware block: no libm, no heap, bounded work.
#pragma once
#include <concepts>
#include <cstdint>

#include <ehvalve/control/triangle_dither.hpp>
#include <ehvalve/control/two_slope_gain.hpp>
#include <ehvalve/numeric.hpp>
#include <ehvalve/plant/play_operator.hpp>
#include <ehvalve/status.hpp>

namespace ehvalve {

enum class DeadBandPolicy : std::uint8_t {
  none,           // no compensation: the integral alone crosses the dead band
  paper_literal,  // the paper's: a steep K_dp(e) around zero whose step supplies w/2 (eq. 12, 32)
  play_inverse,   // +w/2 while the smoothed control current rises, -w/2 while it falls
  dither,         // a triangle of amplitude above w/2 keeps the play open (triangle_dither.hpp)
};

[[nodiscard]] constexpr const char* to_string(DeadBandPolicy p) noexcept {
  switch (p) {
    case DeadBandPolicy::none:
      return "none";
    case DeadBandPolicy::paper_literal:
      return "paper_literal";
    case DeadBandPolicy::play_inverse:
      return "play_inverse";
    case DeadBandPolicy::dither:
      return "dither";
  }
  return "unknown";
}

template <std::floating_point S>
struct DeadBandCompensationParams {
  DeadBandPolicy policy = DeadBandPolicy::play_inverse;
  S dead_band_width_a = S(0.3);  // w of the valve's play operator (total width)
  // play_inverse: the smoothed current must turn by this much for the compensation to swap sign
  // (a play of this width detects the direction; the swap follows a C¹ cubic over it).
  S transition_width_a = S(0.01);
  S smoothing_time_constant_s = S(0);  // first-order low-pass on the current before the play
  // paper_literal: the knee of the steep part of K_dp (the step is set to supply w/2).
  S knee_v = S(16.7e-3) * S(2.93);   // the analogue knee times G = K_s/(R·b) of SPEC §4.3
  TriangleDitherParams<S> dither{};  // dither: its period and amplitude

  [[nodiscard]] constexpr Validation validate() const noexcept {
    if (!is_finite(dead_band_width_a)) return reject(Status::not_finite, "dead_band_width_a");
    if (!is_finite(transition_width_a)) return reject(Status::not_finite, "transition_width_a");
    if (!is_finite(smoothing_time_constant_s))
      return reject(Status::not_finite, "smoothing_time_constant_s");
    if (!is_finite(knee_v)) return reject(Status::not_finite, "knee_v");
    if (policy != DeadBandPolicy::none && policy != DeadBandPolicy::paper_literal &&
        policy != DeadBandPolicy::play_inverse && policy != DeadBandPolicy::dither)
      return reject(Status::not_supported, "policy");
    if (policy == DeadBandPolicy::dither) {
      if (const auto v = dither.validate(); !v) return v;
      if (!(dither.amplitude_a >= S(0.5) * dead_band_width_a))
        return reject(Status::out_of_range, "dither.amplitude_a");  // below w/2 the play sticks
    }
    if (!(dead_band_width_a >= S(0))) return reject(Status::out_of_range, "dead_band_width_a");
    if (!(transition_width_a > S(0))) return reject(Status::out_of_range, "transition_width_a");
    if (!(smoothing_time_constant_s >= S(0)))
      return reject(Status::out_of_range, "smoothing_time_constant_s");
    if (!(knee_v > S(0))) return reject(Status::out_of_range, "knee_v");
    return {};
  }
};

// The K_dp the law uses under a policy: paper_literal raises the inner slope so that the step
// (inner - outer)·knee, times b/K_s, is the half width w/2 (SPEC §3's (40 - 4)·16.7 mV = R·w/2);
// the other policies keep `base`. b in A/m, K_s in V/m.
template <std::floating_point S>
[[nodiscard]] constexpr TwoSlopeGainParams<S> proportional_gain_under(
    const DeadBandCompensationParams<S>& c, const TwoSlopeGainParams<S>& base,
    S length_to_current_a_per_m, S sensor_gain_v_per_m) noexcept {
  if (c.policy != DeadBandPolicy::paper_literal) return base;
  const S step_v = S(0.5) * c.dead_band_width_a * sensor_gain_v_per_m / length_to_current_a_per_m;
  return {base.outer_slope + step_v / c.knee_v, base.outer_slope, c.knee_v};
}

// Inverse of the play operator driven by the direction of the control current u (A):
// u_f = low-pass(u); p = P_ε(u_f) (a play of width ε); ξ = 2(u_f - p)/ε ∈ [-1, 1];
// compensation = (w/2)·(3ξ - ξ³)/2, i.e. +w/2 after a rise of ε, -w/2 after a fall of ε, a C¹
// cubic between (its slope in u at most 1.5·(w/2)·2/ε: the transition's extra loop gain).
// Under dither it adds the triangle of triangle_dither.hpp whatever u; under the other policies
// nothing.
template <std::floating_point S>
class DeadBandCompensation {
 public:
  constexpr DeadBandCompensation(const DeadBandCompensationParams<S>& p, S tick_s) noexcept
      : active_(p.policy == DeadBandPolicy::play_inverse),
        dithered_(p.policy == DeadBandPolicy::dither),
        half_width_a_(S(0.5) * p.dead_band_width_a),
        dither_(p.dither),
        quarter_width_a_(S(0.25) * p.dead_band_width_a),  // (w/2)·(…)/2 folded
        inverse_half_transition_(S(2) / p.transition_width_a),
        smoothing_(p.smoothing_time_constant_s > S(0)
                       ? tick_s / (tick_s + p.smoothing_time_constant_s)
                       : S(1)),
        play_(p.transition_width_a, S(0)) {}

  // The current to add to the law's output u this tick, A.
  constexpr S step(S control_current_a) noexcept {
    if (dithered_) return last_dither_a_ = dither_.step();
    if (!active_) return S(0);
    filtered_a_ += smoothing_ * (control_current_a - filtered_a_);
    const S xi = (filtered_a_ - play_.step(filtered_a_)) * inverse_half_transition_;
    return quarter_width_a_ * xi * (S(3) - xi * xi);
  }

  // What step(control_current_a) would return without advancing (for a bumpless preset).
  [[nodiscard]] constexpr S peek(S control_current_a) const noexcept {
    DeadBandCompensation copy = *this;
    return copy.step(control_current_a);
  }

  // How far below the current at rest after a rise the law's output u must sit so that the play's
  // output does not move when the policy starts: w/2 under dither (the play then follows the
  // dither's centre), 0 otherwise (play_inverse supplies its +w/2 through step()).
  [[nodiscard]] constexpr S centre_offset_a() const noexcept {
    return dithered_ ? half_width_a_ : S(0);
  }

  // The dither in the last step()'s output, A (0 under the other policies): deliberate, so the
  // chatter figure leaves it out.
  [[nodiscard]] constexpr S dither_a() const noexcept { return last_dither_a_; }

  // Steady state at control_current_a as after a rising current (+w/2), the plant's default; the
  // dither restarts at its phase 0.
  constexpr void reset(S control_current_a) noexcept {
    dither_.reset();
    last_dither_a_ = S(0);
    filtered_a_ = control_current_a;
    play_.reset(control_current_a - S(0.5) * play_.width_a());
  }

 private:
  bool active_;
  bool dithered_;
  S half_width_a_;
  TriangleDither<S> dither_;
  S last_dither_a_ = S(0);
  S quarter_width_a_;
  S inverse_half_transition_;
  S smoothing_;
  PlayOperator<S> play_;
  S filtered_a_ = S(0);
};

template <std::floating_point S>
class FrictionCompensation;

// Friction feedforward on the Stribeck curve (SPEC §4.3: 0.5 N is a large share of a 5 % signal's
// force, and a 5 % sine below 13 Hz never leaves the Stribeck region, v < v_st = 5 mm/s):
// with w = ṙ_x + t_l·r̈_x (the filtered reference's rate led by t_l) and u = w/v_st,
//   i_f = sat(w/v_s)·(i_c + (i_st - i_c)·(1 - u²/8)⁸ for u² < 8, i_c beyond),
// the smooth sign (sat of smooth_gain.hpp) times the steady friction of LuGre's curve
// F_c + (F_st - F_c)·e^{-u²} over φ, its Gaussian replaced by (1 - u²/8)⁸ (within 0.036 of it,
// C¹ where it reaches 0; three multiplications, no libm, no division). t_l = τ_a - τ - T/2 so that
// the force, which lags the current by τ_a, turns when the spool (τ + T/2 behind r_x) does. Driven
// by the reference, sensor noise cannot chatter it. i_c = i_st = 0 turns it off.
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

// The law's friction feedforward, per tick: w/v_s from ṙ_x·T and r̈_x·T² with 1/(T·v_s) and
// t_l/(T²·v_s) folded at construction so that the tick multiplies, and u = (v_s/v_st)·(w/v_s).
template <std::floating_point S>
class FrictionCompensation {
 public:
  constexpr FrictionCompensation(const FrictionCompensationParams<S>& p, S tick_s) noexcept
      : current_a_(p.current_a),
        hump_a_(p.breakaway_current_a > p.current_a ? p.breakaway_current_a - p.current_a : S(0)),
        rate_gain_(S(1) / (tick_s * p.velocity_scale_m_per_s)),
        acceleration_gain_(p.lead_s / (tick_s * tick_s * p.velocity_scale_m_per_s)),
        stribeck_ratio_(p.velocity_scale_m_per_s / p.stribeck_velocity_m_per_s) {}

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

 private:
  S current_a_;
  S hump_a_;
  S rate_gain_;
  S acceleration_gain_;
  S stribeck_ratio_;
};

// Steady flow-force feedforward (eq. 2's F_f, SPEC §2.3) for a known pressure drop: the current
// that balances k_f·sgn(r)·min((|r| - lap)⁺, X_max - lap) at the filtered reference r_x, i.e.
// i = (k_f/φ)·sgn(r_x)·min((|r_x| - lap)⁺, X_max - lap): continuous in r_x, so no jump in I_ref.
// It needs the pressure drop (measured, as on the paper's rig); 0 N/m turns it off and leaves
// the flow force to the integral.
template <std::floating_point S>
class FlowForceCompensation;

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
  constexpr explicit FlowForceCompensation(const FlowForceCompensationParams<S>& p) noexcept
      : current_per_position_a_per_m_(p.current_per_position_a_per_m),
        lap_m_(p.lap_m),
        travel_m_(p.max_opening_m - p.lap_m) {}

  // One comparison decides both the sign and the lap (the same values as with |r_x| and sgn).
  [[nodiscard]] constexpr S step(S reference_m) const noexcept {
    if (reference_m > lap_m_) return current_per_position_a_per_m_ * opening(reference_m - lap_m_);
    if (reference_m < -lap_m_)
      return -current_per_position_a_per_m_ * opening(-reference_m - lap_m_);
    return S(0);  // inside the lap, or NaN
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
