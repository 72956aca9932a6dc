// Control-deviation monitor (docs/SUPERVISION.md): the measured position against the
// filtered reference as the loop is expected to follow it (delayed by the loop's delay), tripping
// when the deviation stays outside a window, and a run-time estimate of how much of the
// reference's motion the spool follows. Firmware block: no heap, no libm.
#pragma once
#include <array>
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <limits>

#include <ehvalve/numeric.hpp>
#include <ehvalve/plant/valve_params.hpp>
#include <ehvalve/status.hpp>

namespace ehvalve {

// Three statistics of d = y - r_x(i - D), r_x the filtered reference, D the loop's delay:
//   persistent:  |d| above window_m + the step allowance for trip_delay_s (control_deviation);
//   mean square: the RMS over mean_square_s of what |d| exceeds the step allowance by, above
//                following_window_m (spool_not_following);
//   following:   the gain ĝ = E[Δy·Δr_d]/E[Δr_d²] of the spool's motion on the delayed reference's,
//                Δ over following_span_s, E over following_time_s: 1 for a spool that follows, 0
//                for one held; below following_gain_min (judged only where the reference moved
//                enough for ĝ's noise to be small, and not through a step larger than window_m)
//                it is a warning, not a latch.
// The step allowance: step_allowance·E, E = |r_x(i) - r_x(i - D)| held and decaying with
// step_settle_s. The design's linear model does not hold through a step that saturates the coil
// (the nominal valve's overshoot and settling: docs/SUPERVISION.md, "The deviation monitor's
// windows"): the window widens in proportion to the step and narrows as the loop settles.
// Why these defaults (figures in docs/SUPERVISION.md): the fixed design on the Monte Carlo
// spread's corners leaves uncompensated up to 0.05 A of dead band (0.4 A against 0.3 A) and up to
// 0.8 N of friction (F_st × 2), 2.55 N over K = 9870 N/m: 258 µm before the integral removes it.
// window_m = 0.2·X_max = 250 µm (half as much again as the corners' largest measured deviation);
// following_window_m 0.16·X_max = 200 µm RMS. ĝ's standard error with tick noise σ is about
// √(2σ²·M/(N·E[Δr²])); it is judged where that is below 0.1, so 0.5 is 5 standard errors from
// a spool that follows.
template <std::floating_point S>
struct DeviationMonitorParams {
  S window_m = S(0.2) * SpoolParams<S>{}.max_position_m;
  S trip_delay_s = S(30e-3);
  S reference_delay_s = S(1.5e-3);
  // After reset the count starts once the deviation has first been inside the window, or after
  // settle_s, longer than a start from the rest stop (2.5 mm away) takes to arrive
  // (docs/SUPERVISION.md).
  S settle_s = S(0.1);
  // The mean square over mean_square_s (an exponential average); 0 turns it off.
  S mean_square_s = S(20e-3);
  S following_window_m = S(0.16) * SpoolParams<S>{}.max_position_m;
  S step_allowance = S(0.5);  // of E, the reference's recent motion over the loop's delay
  S step_settle_s = S(30e-3);
  // The following gain ĝ; following_time_s = 0 turns it off.
  S following_span_s = S(5e-3);   // Δ: M ticks, ≤ Capacity - 1 - D
  S following_time_s = S(20e-3);  // N: the exponential average's time constant
  S following_gain_min = S(0.5);
  S following_error = S(0.1);  // ĝ's standard error below which it is judged
  // The datasheet's tick-mean noise σ (as InnovationMonitorParams::noise_m), unless the caller
  // passes a run-time estimate to update().
  S noise_m = SensorParams<S>{}.noise_density_m_per_sqrt_hz * S(70.710678);

  // tick_s: the loop's T (the supervised controller's), named as such when bad.
  [[nodiscard]] constexpr Validation validate(S tick_s) const noexcept {
    if (!is_finite(tick_s)) return reject(Status::not_finite, "tick_s");
    if (!is_finite(window_m)) return reject(Status::not_finite, "window_m");
    if (!is_finite(trip_delay_s)) return reject(Status::not_finite, "trip_delay_s");
    if (!is_finite(reference_delay_s)) return reject(Status::not_finite, "reference_delay_s");
    if (!(tick_s > S(0))) return reject(Status::out_of_range, "tick_s");
    if (!(window_m > S(0))) return reject(Status::out_of_range, "window_m");
    if (!(trip_delay_s >= S(0) && trip_delay_s <= S(1e6) * tick_s))
      return reject(Status::out_of_range, "trip_delay_s");
    if (!is_finite(settle_s)) return reject(Status::not_finite, "settle_s");
    if (!(reference_delay_s >= S(0))) return reject(Status::out_of_range, "reference_delay_s");
    if (!(settle_s >= S(0) && settle_s <= S(1e6) * tick_s))
      return reject(Status::out_of_range, "settle_s");
    if (!is_finite(mean_square_s)) return reject(Status::not_finite, "mean_square_s");
    if (!is_finite(following_window_m)) return reject(Status::not_finite, "following_window_m");
    if (!(following_window_m > S(0))) return reject(Status::out_of_range, "following_window_m");
    if (!(mean_square_s >= S(0) && mean_square_s <= S(1e6) * tick_s))
      return reject(Status::out_of_range, "mean_square_s");
    if (!is_finite(step_allowance)) return reject(Status::not_finite, "step_allowance");
    if (!(step_allowance >= S(0) && step_allowance <= S(10)))
      return reject(Status::out_of_range, "step_allowance");
    if (!is_finite(step_settle_s)) return reject(Status::not_finite, "step_settle_s");
    if (!(step_settle_s >= S(0) && step_settle_s <= S(1e6) * tick_s))
      return reject(Status::out_of_range, "step_settle_s");
    if (!is_finite(following_span_s)) return reject(Status::not_finite, "following_span_s");
    if (!is_finite(following_time_s)) return reject(Status::not_finite, "following_time_s");
    if (!(following_time_s >= S(0) && following_time_s <= S(1e6) * tick_s))
      return reject(Status::out_of_range, "following_time_s");
    if (following_time_s > S(0) && ticks_of(following_span_s, tick_s) < 1)
      return reject(Status::out_of_range, "following_span_s");
    if (!is_finite(following_gain_min)) return reject(Status::not_finite, "following_gain_min");
    if (!(following_gain_min > S(-10) && following_gain_min < S(10)))
      return reject(Status::out_of_range, "following_gain_min");
    if (!is_finite(following_error)) return reject(Status::not_finite, "following_error");
    if (!(following_error > S(0) && following_error < S(10)))
      return reject(Status::out_of_range, "following_error");
    if (!is_finite(noise_m)) return reject(Status::not_finite, "noise_m");
    if (!(noise_m > S(0) && noise_m < S(1))) return reject(Status::out_of_range, "noise_m");
    return {};
  }
  // The delays in ticks of T, rounded to the nearest.
  [[nodiscard]] constexpr unsigned trip_ticks(S tick_s) const noexcept {
    return ticks_of(trip_delay_s, tick_s);
  }
  [[nodiscard]] constexpr unsigned settle_ticks(S tick_s) const noexcept {
    return ticks_of(settle_s, tick_s);
  }
  [[nodiscard]] constexpr unsigned mean_square_ticks(S tick_s) const noexcept {
    return ticks_of(mean_square_s, tick_s);
  }
  [[nodiscard]] constexpr unsigned reference_delay_ticks(S tick_s) const noexcept {
    return ticks_of(reference_delay_s, tick_s);
  }
  [[nodiscard]] constexpr unsigned step_settle_ticks(S tick_s) const noexcept {
    return ticks_of(step_settle_s, tick_s);
  }
  [[nodiscard]] constexpr unsigned following_span_ticks(S tick_s) const noexcept {
    return ticks_of(following_span_s, tick_s);
  }
  [[nodiscard]] constexpr unsigned following_ticks(S tick_s) const noexcept {
    return ticks_of(following_time_s, tick_s);
  }

 private:
  // Saturating: a negative or NaN duration is 0 ticks, a huge one (or a tiny tick) the largest
  // count, so no parameter makes the conversion undefined (found by fuzzing).
  [[nodiscard]] static constexpr unsigned ticks_of(S seconds, S tick_s) noexcept {
    const S ticks = seconds / tick_s + S(0.5);
    if (!(ticks >= S(1))) return 0U;
    if (!(ticks < S(1e9))) return 1000000000U;
    return static_cast<unsigned>(ticks);
  }
};

// Which statistic tripped: the deviation outside the window for trip_ticks in a row, or its
// mean square above window² (the spool not following the design's response).
enum class DeviationTrip : std::uint8_t { none = 0, persistent, mean_square };

// update(r, y[, σ̂²]): d = y - r(i - D) with D = reference_delay_ticks; tripped() once |d| >
// window_m + a on max(trip_ticks, 1) consecutive ticks, or once the mean over mean_square_ticks
// of (|d| - a)⁺² exceeds following_window_m² (latched until reset), a = step_allowance·E; counted
// once armed: from the first tick inside the window after reset(r), or settle_ticks after it.
// not_following() while ĝ < following_gain_min where it is judged (a warning: it clears when the
// spool follows again). σ̂² is the reading's tick noise variance (m², e.g. the innovation monitor's
// run-time estimate; noise_m² when not given). The delay lines hold Capacity ticks; validate()
// rejects D + M beyond them. reset(r) fills them with r.
template <std::floating_point S, std::size_t Capacity = 128>
class DeviationMonitor {
 public:
  using Params = DeviationMonitorParams<S>;

  // tick_s: the loop's T (the supervised controller's tick_s()).
  constexpr DeviationMonitor(const Params& p, S tick_s) noexcept
      : window_m_(p.window_m),
        trip_ticks_(p.trip_ticks(tick_s) > 0 ? p.trip_ticks(tick_s)
                                             : 1U),  // at least the tick outside
        settle_ticks_(p.settle_ticks(tick_s)),
        delay_(p.reference_delay_ticks(tick_s) < Capacity ? p.reference_delay_ticks(tick_s)
                                                          : Capacity - 1),
        span_(span_of(p, tick_s, delay_)),
        window2_(p.following_window_m * p.following_window_m),
        mean_gain_(p.mean_square_ticks(tick_s) > 0
                       ? S(1) / static_cast<S>(p.mean_square_ticks(tick_s))
                       : S(0)),
        step_allowance_(p.step_allowance),
        step_decay_(p.step_settle_ticks(tick_s) > 0
                        ? S(1) - S(1) / static_cast<S>(p.step_settle_ticks(tick_s))
                        : S(0)),
        following_gain_(p.following_ticks(tick_s) > 0 && span_ > 0
                            ? S(1) / static_cast<S>(p.following_ticks(tick_s))
                            : S(0)),
        gain_min_(p.following_gain_min),
        // Q ≥ 2σ²·M/(N·ε²): ĝ's standard error below ε (the noise of Δy over N/M blocks).
        judge_factor_(p.following_ticks(tick_s) > 0
                          ? S(2) * static_cast<S>(span_) /
                                (static_cast<S>(p.following_ticks(tick_s)) * p.following_error *
                                 p.following_error)
                          : S(0)),
        noise2_(p.noise_m * p.noise_m) {}

  [[nodiscard]] static constexpr Validation validate(const Params& p, S tick_s) noexcept {
    if (const auto v = p.validate(tick_s); !v) return v;
    if (p.reference_delay_ticks(tick_s) >= Capacity)
      return reject(Status::out_of_range, "reference_delay_s");
    if (p.following_time_s > S(0) &&
        std::size_t{p.reference_delay_ticks(tick_s)} + p.following_span_ticks(tick_s) >= Capacity)
      return reject(Status::out_of_range, "following_span_s");
    return {};
  }

  // Returns true while tripped.
  constexpr bool update(S reference_m, S measured_m) noexcept {
    return update(reference_m, measured_m, noise2_);
  }
  constexpr bool update(S reference_m, S measured_m, S noise_variance_m2) noexcept {
    const S delayed = push(reference_m, measured_m);
    deviation_m_ = measured_m - delayed;
    follow(measured_m, noise_variance_m2);
    const S allowance = step_allowance_ * envelope_m_;
    const S size = abs_of(deviation_m_);
    const bool inside = size <= window_m_ + allowance;  // NaN counts as outside
    if (!armed_) {
      armed_ = inside || ++since_reset_ >= settle_ticks_;
      if (!armed_) return false;
    }
    if (!inside) {
      if (outside_ticks_ < trip_ticks_) ++outside_ticks_;
    } else {
      outside_ticks_ = 0;
    }
    // A NaN deviation is outside: the mean square takes the window's square instead.
    const S excess = size > allowance ? size - allowance : S(0);
    const S d2 = is_finite(deviation_m_) ? excess * excess : window2_;
    mean_square_m2_ += mean_gain_ * (d2 - mean_square_m2_);
    if (trip_ == DeviationTrip::none) {
      if (outside_ticks_ >= trip_ticks_)
        trip_ = DeviationTrip::persistent;
      else if (mean_gain_ > S(0) && mean_square_m2_ > window2_)
        trip_ = DeviationTrip::mean_square;
    }
    tripped_ = trip_ != DeviationTrip::none;
    return tripped_;
  }

  // A tick without a trusted measurement: the reference enters the delay line, nothing is judged
  // (the following gain's averages hold), so the comparison resumes against the right reference.
  constexpr void skip(S reference_m) noexcept {
    push(reference_m, quiet_nan());  // y taken as r(i - D): the design's own spool
  }

  constexpr void reset(S reference_m) noexcept {
    line_.fill(reference_m);
    measured_.fill(reference_m);
    head_ = 0;
    outside_ticks_ = 0;
    deviation_m_ = S(0);
    tripped_ = false;
    trip_ = DeviationTrip::none;
    mean_square_m2_ = S(0);
    armed_ = false;
    since_reset_ = 0;
    envelope_m_ = S(0);
    product_m2_ = S(0);
    power_m2_ = S(0);
    judged_ = false;
    not_following_ = false;
  }

  [[nodiscard]] constexpr bool tripped() const noexcept { return tripped_; }
  [[nodiscard]] constexpr S deviation_m() const noexcept { return deviation_m_; }
  [[nodiscard]] constexpr unsigned outside_ticks() const noexcept { return outside_ticks_; }
  [[nodiscard]] constexpr bool armed() const noexcept { return armed_; }
  [[nodiscard]] constexpr DeviationTrip trip() const noexcept { return trip_; }
  // The run-time estimate the spool verdict rests on: the mean square of (|d| - a)⁺, m².
  [[nodiscard]] constexpr S mean_square_m2() const noexcept { return mean_square_m2_; }
  // m² / following_window_m²: 1 trips the mean square.
  [[nodiscard]] constexpr S mean_square_ratio() const noexcept {
    return mean_square_m2_ / window2_;
  }
  // The step allowance a of the last tick, m.
  [[nodiscard]] constexpr S step_allowance_m() const noexcept {
    return step_allowance_ * envelope_m_;
  }
  // ĝ, the spool's motion on the delayed reference's (1: it follows; 0: it does not move); 1
  // where the reference has not moved enough to judge (following_judged() false).
  [[nodiscard]] constexpr S following_gain() const noexcept {
    return judged_ ? product_m2_ / power_m2_ : S(1);
  }
  [[nodiscard]] constexpr bool following_judged() const noexcept { return judged_; }
  // The warning: ĝ judged and below following_gain_min.
  [[nodiscard]] constexpr bool not_following() const noexcept { return not_following_; }

 private:
  [[nodiscard]] static constexpr S quiet_nan() noexcept {
    return std::numeric_limits<S>::quiet_NaN();
  }
  [[nodiscard]] static constexpr std::size_t span_of(const Params& p, S tick_s,
                                                     std::size_t delay) noexcept {
    if (!(p.following_time_s > S(0))) return 0;
    const std::size_t m = p.following_span_ticks(tick_s);
    return delay + m < Capacity ? m : Capacity - 1 - delay;
  }
  [[nodiscard]] constexpr std::size_t back(std::size_t ticks) const noexcept {
    return head_ >= ticks ? head_ - ticks : head_ + Capacity - ticks;
  }

  // Enters r and y; returns r(i - D) and updates the step envelope E.
  constexpr S push(S reference_m, S measured_m) noexcept {
    line_[head_] = reference_m;
    measured_[head_] = is_finite(measured_m) ? measured_m : line_[back(delay_)];
    const S delayed = line_[back(delay_)];
    const S motion = is_finite(reference_m - delayed) ? abs_of(reference_m - delayed) : S(0);
    envelope_m_ = motion > step_decay_ * envelope_m_ ? motion : step_decay_ * envelope_m_;
    head_ = head_ + 1 == Capacity ? 0 : head_ + 1;
    return delayed;
  }

  // ĝ's averages on the tick just pushed (head_ already advanced: the newest is back(1)).
  constexpr void follow(S measured_m, S noise_variance_m2) noexcept {
    if (!(following_gain_ > S(0)) || !is_finite(measured_m)) return;
    const S dy = measured_m - measured_[back(1 + span_)];
    const S dr = line_[back(1 + delay_)] - line_[back(1 + delay_ + span_)];
    if (!is_finite(dy) || !is_finite(dr)) return;
    product_m2_ += following_gain_ * (dy * dr - product_m2_);
    power_m2_ += following_gain_ * (dr * dr - power_m2_);
    const S noise2 =
        is_finite(noise_variance_m2) && noise_variance_m2 > S(0) ? noise_variance_m2 : noise2_;
    // Not through a step that saturates the coil (E above the window): the spool then lags r_x
    // by more than the span, the linear model's delay does not hold, and the windows judge it.
    judged_ = power_m2_ > judge_factor_ * noise2 && power_m2_ > S(0) && envelope_m_ <= window_m_;
    not_following_ = judged_ && product_m2_ < gain_min_ * power_m2_;
  }

  S window_m_;
  unsigned trip_ticks_;
  unsigned settle_ticks_;
  std::size_t delay_;
  std::size_t span_;
  std::array<S, Capacity> line_{};
  std::array<S, Capacity> measured_{};
  std::size_t head_ = 0;
  unsigned outside_ticks_ = 0;
  S deviation_m_ = S(0);
  S window2_;
  S mean_gain_;
  S step_allowance_;
  S step_decay_;
  S following_gain_;
  S gain_min_;
  S judge_factor_;
  S noise2_;
  S mean_square_m2_ = S(0);
  S envelope_m_ = S(0);
  S product_m2_ = S(0);
  S power_m2_ = S(0);
  DeviationTrip trip_ = DeviationTrip::none;
  bool tripped_ = false;
  bool armed_ = false;
  bool judged_ = false;
  bool not_following_ = false;
  unsigned since_reset_ = 0;
};

}  // namespace ehvalve
