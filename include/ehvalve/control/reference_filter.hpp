// The reference pre-filter of the digital law (docs/MODEL.md §4.3): a second-order low-pass with
// unity DC gain that also gives the filtered reference's rate. Firmware block: no libm, no heap.
#pragma once
#include <concepts>
#include <limits>

#include <ehvalve/numeric.hpp>
#include <ehvalve/status.hpp>

namespace ehvalve {

// r_x = ω²/(s² + 2ζω s + ω²)·r_s, r_s = r slew-limited (max_rate_m_per_s > 0), optionally
// acceleration-limited (max_acceleration_m_per_s2 > 0), then smoothed by a first-order stage
// (input_time_constant_s); the second-order part by the trapezoidal rule
// (Tustin), the first-order by backward Euler: DC gain exactly 1, coefficients by arithmetic
// only, so a design can be constexpr. Its low-frequency delay is 2ζ/ω + τ_in (delay_s()), part of
// the ~3 ms budget of docs/MODEL.md §5.
template <std::floating_point S>
struct ReferenceFilterParams {
  // ω/2π: low enough that a triangle corner's feedforward (r̈_x, its jerk) asks little above the
  // coil's reach, as little delay as that allows (docs/MODEL.md §4.3 has the measured choice).
  // Tustin warps it by less than 2 % below 700 Hz at 10 kHz.
  S natural_frequency_hz = S(250);
  S damping_ratio = S(0.8);  // ζ; 0.8 keeps the overshoot of a step under 1.6 %
  // A slew limit on the input before the filter, m/s (0: none): a jump becomes a ramp the filter
  // then rounds, so that the feedforward of a big step asks less beyond the 0-3 A range; twice
  // docs/MODEL.md §5's slew target (§4.3: the measured trade between overshoot and delay).
  S max_rate_m_per_s = S(0.5);
  // A first-order stage after the slew limit, s: r̈_x is then continuous, so its difference (the
  // jerk the feedforward inverts the solenoid lag with) spreads over ticks instead of one tick's
  // impulse that the current clamp would cut to a net push the wrong way (docs/MODEL.md §4.3);
  // 0: none.
  S input_time_constant_s = S(0.2e-3);
  // An acceleration limit on the slewed input, m/s² (0: none): a jump becomes a time-optimal
  // accelerate-coast-brake move (docs/MODEL.md §4.3) instead of a ramp whose two corners ask the
  // feedforward for current pulses. A reference whose own acceleration stays below it passes
  // unchanged (tick by tick), so small signals see the linear filter alone.
  S max_acceleration_m_per_s2 = S(0);
  // A lead on the jerk output, s (0: none): j + t_j·(j - j⁻)/T, so that the one jerk gain of the
  // law also carries a fourth feedforward term, on the jerk's own difference (the fitted design
  // sets it, docs/MODEL.md §4.3).
  S jerk_lead_s = S(0);
  // A bound on the lead's share of the jerk output, m/s³ (0: none): the small signals the lead is
  // fitted for pass it whole, a triangle's corner or a step asks it no more than they do.
  S max_jerk_lead_m_per_s3 = S(0);

  [[nodiscard]] constexpr S angular_frequency_rad_per_s() const noexcept {
    return S(6.283185307179586) * natural_frequency_hz;
  }
  [[nodiscard]] constexpr S delay_s() const noexcept {
    return S(2) * damping_ratio / angular_frequency_rad_per_s() + input_time_constant_s;
  }
  // The input stage's gain g of r_s ← r_s + g·(r - r_s) at tick T (backward Euler: exact DC, no
  // libm).
  [[nodiscard]] constexpr S input_gain(S tick_s) const noexcept {
    return tick_s / (input_time_constant_s + tick_s);
  }

  // A positive frequency below the Nyquist frequency of the loop's tick T (its owner's, named
  // tick_s when bad), a damping ratio in (0, 100].
  [[nodiscard]] constexpr Validation validate(S tick_s) const noexcept {
    if (!is_finite(natural_frequency_hz)) return reject(Status::not_finite, "natural_frequency_hz");
    if (!is_finite(damping_ratio)) return reject(Status::not_finite, "damping_ratio");
    if (!is_finite(tick_s)) return reject(Status::not_finite, "tick_s");
    if (!(tick_s > S(0))) return reject(Status::out_of_range, "tick_s");
    if (!(natural_frequency_hz > S(0) && natural_frequency_hz * tick_s < S(0.5)))
      return reject(Status::out_of_range, "natural_frequency_hz");
    // ζ ≤ 100: beyond, its two real poles are more than 4·10⁴ apart (a first-order lag, no use as
    // a reference filter), and a huge ζ overflows the trapezoidal step's coefficients.
    if (!(damping_ratio > S(0) && damping_ratio <= S(100)))
      return reject(Status::out_of_range, "damping_ratio");
    if (!is_finite(max_rate_m_per_s)) return reject(Status::not_finite, "max_rate_m_per_s");
    if (!(max_rate_m_per_s >= S(0))) return reject(Status::out_of_range, "max_rate_m_per_s");
    if (!is_finite(input_time_constant_s))
      return reject(Status::not_finite, "input_time_constant_s");
    if (!(input_time_constant_s >= S(0)))
      return reject(Status::out_of_range, "input_time_constant_s");
    if (!is_finite(max_acceleration_m_per_s2))
      return reject(Status::not_finite, "max_acceleration_m_per_s2");
    if (!(max_acceleration_m_per_s2 >= S(0)))
      return reject(Status::out_of_range, "max_acceleration_m_per_s2");
    if (!is_finite(jerk_lead_s)) return reject(Status::not_finite, "jerk_lead_s");
    if (!is_finite(max_jerk_lead_m_per_s3))
      return reject(Status::not_finite, "max_jerk_lead_m_per_s3");
    if (!(max_jerk_lead_m_per_s3 >= S(0)))
      return reject(Status::out_of_range, "max_jerk_lead_m_per_s3");
    return {};
  }
};

// States (r_x, ṙ_x), which with the input also give r̈_x and its difference for feedforward; with h
// = T/2 the trapezoidal step is (I - hA)·s⁺ = (I + hA)·s + hB·(r + r⁺).
template <std::floating_point S>
class ReferenceFilter {
 public:
  struct Output {
    S position_m;             // r_x
    S rate_m_per_s;           // ṙ_x
    S acceleration_m_per_s2;  // r̈_x = ω²(r - r_x) - 2ζω·ṙ_x, from the model with this tick's r
    S jerk_m_per_s3;          // the backward difference of r̈_x over the tick, led by t_j
  };

  // tick_s: the loop's T, stored once by the filter's owner (validate with p.validate(tick_s)).
  constexpr ReferenceFilter(const ReferenceFilterParams<S>& p, S tick_s) noexcept {
    const S h = S(0.5) * tick_s;
    const S w = p.angular_frequency_rad_per_s();
    const S zw = S(2) * p.damping_ratio * w;
    const S det = S(1) + h * zw + h * h * w * w;
    // (I - hA)^-1 (I + hA) and (I - hA)^-1 hB, A = [0 1; -ω² -2ζω], B = [0; ω²].
    a00_ = (S(1) + h * zw - h * h * w * w) / det;
    a01_ = S(2) * h / det;
    a10_ = -S(2) * h * w * w / det;
    a11_ = (S(1) - h * zw - h * h * w * w) / det;
    b0_ = h * h * w * w / det;
    b1_ = h * w * w / det;
    w2_ = w * w;
    zw_ = zw;
    inverse_tick_ = S(1) / tick_s;
    input_gain_ = p.input_gain(tick_s);
    // No limit (0) as an infinite step, which never binds: the tick needs no test for it.
    max_step_m_ = p.max_rate_m_per_s > S(0) ? p.max_rate_m_per_s * tick_s
                                            : std::numeric_limits<S>::infinity();
    max_step_change_m_ = p.max_acceleration_m_per_s2 * tick_s * tick_s;
    jerk_lead_ticks_ = p.jerk_lead_s / tick_s;
    max_lead_ = p.max_jerk_lead_m_per_s3 > S(0) ? p.max_jerk_lead_m_per_s3
                                                : std::numeric_limits<S>::infinity();
  }

  // One tick: the filtered reference and its rate at this tick (the input enters at once).
  constexpr Output step(S reference_m) noexcept {
    reference_m = max_step_change_m_ > S(0) ? shaped(reference_m) : slewed(reference_m);
    slewed_ = reference_m;
    reference_m = previous_input_ + input_gain_ * (reference_m - previous_input_);
    const S drive = previous_input_ + reference_m;
    const S position = a00_ * position_ + a01_ * rate_ + b0_ * drive;
    rate_ = a10_ * position_ + a11_ * rate_ + b1_ * drive;
    position_ = position;
    previous_input_ = reference_m;
    const S acceleration = w2_ * (reference_m - position_) - zw_ * rate_;
    const S jerk = (acceleration - acceleration_) * inverse_tick_;
    acceleration_ = acceleration;
    S lead = jerk_lead_ticks_ * (jerk - jerk_);
    lead = lead > max_lead_ ? max_lead_ : lead < -max_lead_ ? -max_lead_ : lead;
    const S led = jerk + lead;
    jerk_ = jerk;
    return {position_, rate_, acceleration, led};
  }

  // Steady state at value: r_x = value, ṙ_x = 0 (so a constant input leaves it there).
  constexpr void reset(S value_m) noexcept {
    position_ = value_m;
    rate_ = S(0);
    acceleration_ = S(0);
    jerk_ = S(0);
    previous_input_ = value_m;
    slewed_ = value_m;
    last_input_ = value_m;
    step_m_ = S(0);
  }
  constexpr void reset() noexcept { reset(S(0)); }

 private:
  // The slew limit alone: the input moved by at most max_step_m_ per tick.
  [[nodiscard]] constexpr S slewed(S reference_m) const noexcept {
    const S change = reference_m - slewed_;
    if (change > max_step_m_) [[unlikely]]
      return slewed_ + max_step_m_;  // layout:
    if (change < -max_step_m_) [[unlikely]]
      return slewed_ - max_step_m_;  // no jump
    return reference_m;
  }

  // Slew and acceleration limit: the per-tick step s (m/tick) moves by at most A = a_max·T² per
  // tick. It takes the step that lands on the input when that is within A of the last one (an
  // input inside the limits passes unchanged); otherwise it accelerates towards the input, or
  // brakes at A once the distance left to it, relative to the input's own step, is within the
  // braking distance s_r²/(2A) + 1.5·s_r of the relative step s_r (the discrete sum of a braking
  // ramp, plus a tick's margin), so that it arrives without overshoot.
  constexpr S shaped(S reference_m) noexcept {
    const S a = max_step_change_m_;
    const S distance = reference_m - slewed_;
    S target_step = reference_m - last_input_;
    last_input_ = reference_m;
    target_step = target_step > max_step_m_    ? max_step_m_
                  : target_step < -max_step_m_ ? -max_step_m_
                                               : target_step;
    S want = distance > max_step_m_    ? max_step_m_
             : distance < -max_step_m_ ? -max_step_m_
                                       : distance;
    const S gap = want - step_m_;
    // Not landing this tick (the input beyond reach of either limit): brake once it is due.
    if (gap > a || gap < -a || want < distance || want > distance) {
      const S ahead = distance - target_step;  // the distance left beyond the input's own step
      const S closing = ahead > S(0) ? step_m_ - target_step : target_step - step_m_;
      const S left = ahead > S(0) ? ahead : -ahead;
      if (closing > S(0) && closing * closing / (S(2) * a) + S(1.5) * closing >= left)
        want = step_m_ - (ahead > S(0) ? a : -a);
    }
    S change = want - step_m_;
    change = change > a ? a : change < -a ? -a : change;
    step_m_ += change;
    return slewed_ + step_m_;
  }

  S a00_, a01_, a10_, a11_, b0_, b1_, w2_, zw_, inverse_tick_, max_step_m_, input_gain_;
  S max_step_change_m_, jerk_lead_ticks_, max_lead_;
  S slewed_ = S(0);
  S last_input_ = S(0);  // the raw input of the last tick (its step is the input's own rate)
  S step_m_ = S(0);      // the shaped input's step of the last tick, m/tick
  S position_ = S(0);
  S rate_ = S(0);
  S acceleration_ = S(0);
  S jerk_ = S(0);  // the last tick's jerk (before the lead)
  S previous_input_ = S(0);
};

}  // namespace ehvalve
