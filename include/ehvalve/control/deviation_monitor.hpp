// Control-deviation monitor (issue 7 item 2): the measured position against the reference as the
// loop is expected to follow it (delayed by the loop's delay, SPEC §5's τ_x), tripping when the
// deviation stays outside a window for a given time. Firmware block: no heap, no libm.
#pragma once
#include <array>
#include <concepts>
#include <cstddef>
#include <cstdint>

#include <ehvalve/numeric.hpp>
#include <ehvalve/plant/valve_params.hpp>
#include <ehvalve/status.hpp>

namespace ehvalve {

// Default: ±3 % of the stroke X_max (SPEC §1's "p % stroke" is an amplitude p·X_max: 37.5 µm)
// for 30 ms, against the reference delayed by 1.5 ms: the measured delay of the default design
// (max |y - r(t - 1.5 ms)| = 16 µm on a 70 % triangle at 10 Hz; 69 µm with the paper's 3 ms).
// Set reference_delay_s to the τ_x of the design in use.
template <std::floating_point S>
struct DeviationMonitorParams {
  S tick_s = ValveParams<S>{}.tick_s;
  S window_m = S(0.03) * SpoolParams<S>{}.max_position_m;
  S trip_delay_s = S(30e-3);
  S reference_delay_s = S(1.5e-3);
  // After reset the count starts once the deviation has first been inside the window, or after
  // settle_s: a start from the rest stop (2.5 mm away) takes ~25 ms to arrive.
  S settle_s = S(0.1);
  // The spool not following its model: the mean square of d over mean_square_s (an exponential
  // average) above following_window_m². It cannot exceed max d², so a loop that stays inside that
  // window never trips it, while stick-slip or a jam that crosses it often does, even where the
  // persistence count restarts at every crossing. mean_square_s = 0 turns it off.
  // Defaults: 8 % of X_max (100 µm) RMS over 20 ms, above the nominal valve's worst on the
  // paper's motions (a 50 % square's steps included; docs/SUPERVISION.md has the figures).
  S mean_square_s = S(20e-3);
  S following_window_m = S(0.08) * SpoolParams<S>{}.max_position_m;

  [[nodiscard]] constexpr Validation validate() const noexcept {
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
    return {};
  }
  // The delays in ticks, rounded to the nearest.
  [[nodiscard]] constexpr unsigned trip_ticks() const noexcept { return ticks_of(trip_delay_s); }
  [[nodiscard]] constexpr unsigned settle_ticks() const noexcept { return ticks_of(settle_s); }
  [[nodiscard]] constexpr unsigned mean_square_ticks() const noexcept {
    return ticks_of(mean_square_s);
  }
  [[nodiscard]] constexpr unsigned reference_delay_ticks() const noexcept {
    return ticks_of(reference_delay_s);
  }

 private:
  // Saturating: a negative or NaN duration is 0 ticks, a huge one (or a tiny tick) the largest
  // count, so no parameter makes the conversion undefined (found by fuzzing).
  [[nodiscard]] constexpr unsigned ticks_of(S seconds) const noexcept {
    const S ticks = seconds / tick_s + S(0.5);
    if (!(ticks >= S(1))) return 0U;
    if (!(ticks < S(1e9))) return 1000000000U;
    return static_cast<unsigned>(ticks);
  }
};

// Which statistic tripped: the deviation outside the window for trip_ticks in a row, or its
// mean square above window² (the spool not following the design's response).
enum class DeviationTrip : std::uint8_t { none = 0, persistent, mean_square };

// update(r, y): d = y - r(i - D) with D = reference_delay_ticks; tripped() once |d| > window_m on
// max(trip_ticks, 1) consecutive ticks, or once m² = mean of d² over mean_square_ticks exceeds
// following_window_m² (latched until reset), counted once armed: from the first tick inside the
// window after reset(r), or settle_ticks after it. The delay line holds Capacity ticks;
// validate(params) rejects a longer reference delay. reset(r) fills it with r.
template <std::floating_point S, std::size_t Capacity = 128>
class DeviationMonitor {
 public:
  using Params = DeviationMonitorParams<S>;

  constexpr explicit DeviationMonitor(const Params& p) noexcept
      : window_m_(p.window_m),
        trip_ticks_(p.trip_ticks() > 0 ? p.trip_ticks() : 1U),  // at least the tick outside
        settle_ticks_(p.settle_ticks()),
        delay_(p.reference_delay_ticks() < Capacity ? p.reference_delay_ticks() : Capacity - 1),
        window2_(p.following_window_m * p.following_window_m),
        mean_gain_(p.mean_square_ticks() > 0 ? S(1) / static_cast<S>(p.mean_square_ticks())
                                             : S(0)) {}

  [[nodiscard]] static constexpr Validation validate(const Params& p) noexcept {
    if (const auto v = p.validate(); !v) return v;
    if (p.reference_delay_ticks() >= Capacity)
      return reject(Status::out_of_range, "reference_delay_s");
    return {};
  }

  // Returns true while tripped.
  constexpr bool update(S reference_m, S measured_m) noexcept {
    line_[head_] = reference_m;
    const std::size_t tail = head_ >= delay_ ? head_ - delay_ : head_ + Capacity - delay_;
    head_ = head_ + 1 == Capacity ? 0 : head_ + 1;
    deviation_m_ = measured_m - line_[tail];
    const bool inside = abs_of(deviation_m_) <= window_m_;  // NaN counts as outside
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
    const S d2 = is_finite(deviation_m_) ? deviation_m_ * deviation_m_ : window2_;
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

  // A tick without a trusted measurement: the reference enters the delay line, nothing is judged,
  // so the comparison resumes against the right delayed reference.
  constexpr void skip(S reference_m) noexcept {
    line_[head_] = reference_m;
    head_ = head_ + 1 == Capacity ? 0 : head_ + 1;
  }

  constexpr void reset(S reference_m) noexcept {
    line_.fill(reference_m);
    head_ = 0;
    outside_ticks_ = 0;
    deviation_m_ = S(0);
    tripped_ = false;
    trip_ = DeviationTrip::none;
    mean_square_m2_ = S(0);
    armed_ = false;
    since_reset_ = 0;
  }

  [[nodiscard]] constexpr bool tripped() const noexcept { return tripped_; }
  [[nodiscard]] constexpr S deviation_m() const noexcept { return deviation_m_; }
  [[nodiscard]] constexpr unsigned outside_ticks() const noexcept { return outside_ticks_; }
  [[nodiscard]] constexpr bool armed() const noexcept { return armed_; }
  [[nodiscard]] constexpr DeviationTrip trip() const noexcept { return trip_; }
  // The run-time estimate the spool verdict rests on: the mean square of d, m² (0 until armed).
  [[nodiscard]] constexpr S mean_square_m2() const noexcept { return mean_square_m2_; }
  // m² / following_window_m²: 1 trips the mean square.
  [[nodiscard]] constexpr S mean_square_ratio() const noexcept {
    return mean_square_m2_ / window2_;
  }

 private:
  S window_m_;
  unsigned trip_ticks_;
  unsigned settle_ticks_;
  std::size_t delay_;
  std::array<S, Capacity> line_{};
  std::size_t head_ = 0;
  unsigned outside_ticks_ = 0;
  S deviation_m_ = S(0);
  S window2_;
  S mean_gain_;
  S mean_square_m2_ = S(0);
  DeviationTrip trip_ = DeviationTrip::none;
  bool tripped_ = false;
  bool armed_ = false;
  unsigned since_reset_ = 0;
};

}  // namespace ehvalve
