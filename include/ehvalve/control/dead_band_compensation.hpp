// Dead-band compensation of the digital law: the policies that make the solenoid's play operator
// (eq. 6) cross its dead band, one type each, all DeadBandCompensator (controller_concepts.hpp).
// A policy acts on K_dp at construction (proportional_gain), on the demand in the tick (demand_a)
// or both; the law calls nothing else, so a policy that does nothing costs nothing. Firmware
// blocks: no libm, no heap, bounded work.
#pragma once
#include <concepts>

#include <ehvalve/control/controller_concepts.hpp>
#include <ehvalve/control/triangle_dither.hpp>
#include <ehvalve/control/two_slope_gain.hpp>
#include <ehvalve/numeric.hpp>
#include <ehvalve/plant/play_operator.hpp>
#include <ehvalve/status.hpp>

namespace ehvalve {

namespace detail {
template <std::floating_point S>
[[nodiscard]] constexpr Validation check_dead_band_width(S dead_band_width_a) noexcept {
  if (!is_finite(dead_band_width_a)) return reject(Status::not_finite, "dead_band_width_a");
  if (!(dead_band_width_a >= S(0))) return reject(Status::out_of_range, "dead_band_width_a");
  return {};
}
}  // namespace detail

// No compensation: the integral alone crosses the dead band.
template <std::floating_point S>
class NoDeadBandCompensation {
 public:
  struct Params {
    [[nodiscard]] constexpr Validation validate() const noexcept { return {}; }
  };

  constexpr NoDeadBandCompensation(const Params&, S /*tick_s*/) noexcept {}

  [[nodiscard]] static constexpr TwoSlopeGainParams<S> proportional_gain(
      const Params&, const TwoSlopeGainParams<S>& base, S /*b*/, S /*K_s*/) noexcept {
    return base;
  }
  [[nodiscard]] constexpr S demand_a(S control_current_a) const noexcept {
    return control_current_a;
  }
  [[nodiscard]] constexpr S reset_for_output(S current_a) const noexcept { return current_a; }
  [[nodiscard]] constexpr S dither_a() const noexcept { return S(0); }
};

template <std::floating_point S>
struct SteepProportionalGainParams {
  S dead_band_width_a = S(0.3);  // w of the valve's play operator (total width)
  // The knee of the steep part of K_dp: the analogue knee times G = K_s/(R·b).
  S knee_v = S(16.7e-3) * S(2.93);

  [[nodiscard]] constexpr Validation validate() const noexcept {
    if (const auto v = detail::check_dead_band_width(dead_band_width_a); !v) return v;
    if (!is_finite(knee_v)) return reject(Status::not_finite, "knee_v");
    if (!(knee_v > S(0))) return reject(Status::out_of_range, "knee_v");
    return {};
  }
};

// The paper's K_dp reshaping (eqs. 12, 32): a steep K_dp around zero error whose step supplies
// the half width w/2, nothing in the tick.
template <std::floating_point S>
class SteepProportionalGain {
 public:
  using Params = SteepProportionalGainParams<S>;

  constexpr SteepProportionalGain(const Params&, S /*tick_s*/) noexcept {}

  // The inner slope raised so that the step (inner - outer)·knee, times b/K_s, is w/2 (the
  // analogue design's (40 - 4)·16.7 mV = R·w/2). b in A/m, K_s in V/m.
  [[nodiscard]] static constexpr TwoSlopeGainParams<S> proportional_gain(
      const Params& c, const TwoSlopeGainParams<S>& base, S length_to_current_a_per_m,
      S sensor_gain_v_per_m) noexcept {
    const S step_v = S(0.5) * c.dead_band_width_a * sensor_gain_v_per_m / length_to_current_a_per_m;
    return {base.outer_slope + step_v / c.knee_v, base.outer_slope, c.knee_v};
  }
  [[nodiscard]] constexpr S demand_a(S control_current_a) const noexcept {
    return control_current_a;
  }
  [[nodiscard]] constexpr S reset_for_output(S current_a) const noexcept { return current_a; }
  [[nodiscard]] constexpr S dither_a() const noexcept { return S(0); }
};

template <std::floating_point S>
struct PlayInverseParams {
  S dead_band_width_a = S(0.3);  // w of the valve's play operator (total width)
  // The smoothed current must turn by this much for the compensation to swap sign (a play of
  // this width detects the direction; the swap follows a C¹ cubic over it).
  S transition_width_a = S(0.01);
  S smoothing_time_constant_s = S(0);  // first-order low-pass on the current before the play

  [[nodiscard]] constexpr Validation validate() const noexcept {
    if (const auto v = detail::check_dead_band_width(dead_band_width_a); !v) return v;
    if (!is_finite(transition_width_a)) return reject(Status::not_finite, "transition_width_a");
    if (!is_finite(smoothing_time_constant_s))
      return reject(Status::not_finite, "smoothing_time_constant_s");
    if (!(transition_width_a > S(0))) return reject(Status::out_of_range, "transition_width_a");
    if (!(smoothing_time_constant_s >= S(0)))
      return reject(Status::out_of_range, "smoothing_time_constant_s");
    return {};
  }
};

// Inverse of the play operator driven by the direction of the control current u (A):
// u_f = low-pass(u); p = P_ε(u_f) (a play of width ε); ξ = 2(u_f - p)/ε ∈ [-1, 1];
// compensation = (w/2)·(3ξ - ξ³)/2, i.e. +w/2 after a rise of ε, -w/2 after a fall of ε, a C¹
// cubic between (its slope in u at most 1.5·(w/2)·2/ε: the transition's extra loop gain).
template <std::floating_point S>
class PlayInverse {
 public:
  using Params = PlayInverseParams<S>;

  constexpr PlayInverse(const Params& p, S tick_s) noexcept
      : quarter_width_a_(S(0.25) * p.dead_band_width_a),  // (w/2)·(…)/2 folded
        inverse_half_transition_(S(2) / p.transition_width_a),
        smoothing_(p.smoothing_time_constant_s > S(0)
                       ? tick_s / (tick_s + p.smoothing_time_constant_s)
                       : S(1)),
        play_(p.transition_width_a, S(0)) {}

  [[nodiscard]] static constexpr TwoSlopeGainParams<S> proportional_gain(
      const Params&, const TwoSlopeGainParams<S>& base, S /*b*/, S /*K_s*/) noexcept {
    return base;
  }

  // The compensation current for the control current u this tick, A.
  constexpr S step(S control_current_a) noexcept {
    filtered_a_ += smoothing_ * (control_current_a - filtered_a_);
    const S xi = (filtered_a_ - play_.step(filtered_a_)) * inverse_half_transition_;
    return quarter_width_a_ * xi * (S(3) - xi * xi);
  }
  // u plus the compensation: the demand the law clamps, A.
  constexpr S demand_a(S control_current_a) noexcept {
    return control_current_a + step(control_current_a);
  }

  // Steady state at control_current_a as after a rising current (+w/2), the plant's default.
  constexpr void reset(S control_current_a) noexcept {
    filtered_a_ = control_current_a;
    play_.reset(control_current_a - S(0.5) * play_.width_a());
  }
  // Steady state for a demand current_a after a rise; returns the u that gives it (current_a
  // less the +w/2 the compensation then adds).
  constexpr S reset_for_output(S current_a) noexcept {
    reset(current_a);
    PlayInverse copy = *this;
    const S u = current_a - copy.step(current_a);
    reset(u);
    return u;
  }
  [[nodiscard]] constexpr S dither_a() const noexcept { return S(0); }

 private:
  S quarter_width_a_;
  S inverse_half_transition_;
  S smoothing_;
  PlayOperator<S> play_;
  S filtered_a_ = S(0);
};

template <std::floating_point S>
struct DitherCompensationParams {
  S dead_band_width_a = S(0.3);  // w of the valve's play operator (total width)
  // Its period and amplitude: 500 Hz at 10 kHz and 1.75·w/2 (design/controller_params.hpp's
  // default_dither() sets them for a valve and its coil).
  TriangleDitherParams<S> dither{20, S(0.2625)};

  [[nodiscard]] constexpr Validation validate() const noexcept {
    if (const auto v = detail::check_dead_band_width(dead_band_width_a); !v) return v;
    if (const auto v = dither.validate(); !v) return v;
    if (!(dither.amplitude_a >= S(0.5) * dead_band_width_a))
      return reject(Status::out_of_range, "dither.amplitude_a");  // below w/2 the play sticks
    return {};
  }
};

// A triangle of amplitude above w/2 added whatever u (triangle_dither.hpp): it keeps the play
// open, so the force follows the dither's centre.
template <std::floating_point S>
class DitherCompensation {
 public:
  using Params = DitherCompensationParams<S>;

  constexpr DitherCompensation(const Params& p, S /*tick_s*/) noexcept
      : half_width_a_(S(0.5) * p.dead_band_width_a), dither_(p.dither) {}

  [[nodiscard]] static constexpr TwoSlopeGainParams<S> proportional_gain(
      const Params&, const TwoSlopeGainParams<S>& base, S /*b*/, S /*K_s*/) noexcept {
    return base;
  }

  // The dither this tick, A.
  constexpr S step() noexcept { return last_dither_a_ = dither_.step(); }
  constexpr S demand_a(S control_current_a) noexcept { return control_current_a + step(); }

  // The dither restarts at its phase 0.
  constexpr void reset() noexcept {
    dither_.reset();
    last_dither_a_ = S(0);
  }
  // For a demand current_a as after a rise: u sits w/2 below current_a less the first dither
  // sample, at the dither's centre, where the play's output (current_a - w/2 after a rise) stays.
  constexpr S reset_for_output(S current_a) noexcept {
    reset();
    DitherCompensation copy = *this;
    const S u = current_a - copy.step() - half_width_a_;
    reset();
    return u;
  }

  // The dither in the last step()'s output, A: deliberate, so the chatter figure leaves it out.
  [[nodiscard]] constexpr S dither_a() const noexcept { return last_dither_a_; }

 private:
  S half_width_a_;
  TriangleDither<S> dither_;
  S last_dither_a_ = S(0);
};

}  // namespace ehvalve
