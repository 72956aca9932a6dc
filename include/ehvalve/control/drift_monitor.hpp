// Drift monitor (docs/SUPERVISION.md, creeping readings): a creeping reading is motion to the
// kinematic predictor (eqs. 13-17) and the loop keeps the reading on the reference, so the creep
// shows only in the current: the spool, held by its spring, needs K·c/(φ·K_s) more current per
// second for a creep of c V/s, which the law's integral (eq. 31's b·K_di·x_i) supplies. Normal
// operation leaves the integral's long-window mean constant (a periodic reference, rest) or
// steps it once (a pressure or friction change, which settles); a creep ramps it. The monitor
// compares consecutive window means of the integral's current and trips when `windows` changes
// in a row have the same sign and each exceeds min_rate_a_per_s·window_s. A change is judged only
// where the window mean of the filtered reference r_x moved less than max_reference_rate_m_per_s·
// window_s (else the count restarts): the integral also carries the part of the spring and of the
// sensor gain the design does not know, which moves with the position, so a slow reference ramps
// it as a creep would; the reference at rest or periodic within the window leaves r_x's mean still.
// Firmware block: float or double, no heap, no libm, O(1) work per tick.
#pragma once
#include <concepts>
#include <cstdint>

#include <ehvalve/numeric.hpp>
#include <ehvalve/status.hpp>

namespace ehvalve {

template <std::floating_point S>
struct DriftMonitorParams {
  S window_s = S(0.1);           // one mean: whole periods of 10, 20, 40 Hz
  S min_rate_a_per_s = S(0.04);  // the integral's ramp rate each change must exceed, A/s
  unsigned windows = 4;          // changes of one sign in a row that trip
  S max_reference_rate_m_per_s = S(0.1e-3);  // r_x's mean motion beyond which it does not judge

  // tick_s: the loop's T (the supervised controller's), named as such when bad.
  [[nodiscard]] constexpr Validation validate(S tick_s) const noexcept {
    if (!is_finite(tick_s)) return reject(Status::not_finite, "tick_s");
    if (!(tick_s > S(0))) return reject(Status::out_of_range, "tick_s");
    if (!is_finite(window_s)) return reject(Status::not_finite, "window_s");
    // At least one tick and at most 10⁶ per window (the count is an unsigned).
    if (!(window_s >= tick_s && window_s <= S(1e6) * tick_s))
      return reject(Status::out_of_range, "window_s");
    if (!is_finite(min_rate_a_per_s)) return reject(Status::not_finite, "min_rate_a_per_s");
    if (!(min_rate_a_per_s > S(0))) return reject(Status::out_of_range, "min_rate_a_per_s");
    if (windows < 1 || windows > 1000U) return reject(Status::out_of_range, "windows");
    if (!is_finite(max_reference_rate_m_per_s))
      return reject(Status::not_finite, "max_reference_rate_m_per_s");
    if (!(max_reference_rate_m_per_s >= S(0)))
      return reject(Status::out_of_range, "max_reference_rate_m_per_s");
    return {};
  }
};

template <std::floating_point S>
class DriftMonitor {
 public:
  using Params = DriftMonitorParams<S>;

  // tick_s: the supervised controller's T (validate with params.validate(tick_s)).
  constexpr DriftMonitor(const Params& p, S tick_s) noexcept
      : window_ticks_(window_ticks(p, tick_s)),
        inverse_ticks_(S(1) / static_cast<S>(window_ticks_)),
        min_change_a_(p.min_rate_a_per_s * static_cast<S>(window_ticks_) * tick_s),
        max_reference_change_m_(p.max_reference_rate_m_per_s * static_cast<S>(window_ticks_) *
                                tick_s),
        windows_(p.windows) {}

  // One tick with the law's integral current (A) and the filtered reference r_x (m); true once
  // the drift trips (it stays tripped until reset). A tick with either non-finite is skipped.
  constexpr bool update(S integral_current_a, S reference_m) noexcept {
    if (tripped_) return true;
    if (!is_finite(integral_current_a) || !is_finite(reference_m)) return false;
    sum_a_ += integral_current_a;
    sum_m_ += reference_m;
    if (++count_ < window_ticks_) return false;
    const S mean = sum_a_ * inverse_ticks_;
    const S mean_m = sum_m_ * inverse_ticks_;
    sum_a_ = S(0);
    sum_m_ = S(0);
    count_ = 0;
    ++completed_;
    if (completed_ > 1) {
      change_a_ = mean - mean_a_;
      const S moved = mean_m - mean_m_;
      judged_ = moved <= max_reference_change_m_ && moved >= -max_reference_change_m_;
      const std::int8_t sign = !judged_                    ? 0
                               : change_a_ > min_change_a_ ? 1
                                                           : (change_a_ < -min_change_a_ ? -1 : 0);
      run_ = sign != 0 && sign == sign_ ? run_ + 1 : (sign != 0 ? 1U : 0U);
      sign_ = sign;
      tripped_ = run_ >= windows_;
    }
    mean_a_ = mean;
    mean_m_ = mean_m;
    return tripped_;
  }

  // Forget the history (a new start: the bumpless preset steps the integral).
  constexpr void reset() noexcept {
    sum_a_ = S(0);
    sum_m_ = S(0);
    mean_a_ = S(0);
    mean_m_ = S(0);
    change_a_ = S(0);
    judged_ = false;
    count_ = 0;
    completed_ = 0;
    run_ = 0;
    sign_ = 0;
    tripped_ = false;
  }

  [[nodiscard]] constexpr bool tripped() const noexcept { return tripped_; }
  // The last change of the window mean (A) and the same-sign changes in a row above the
  // threshold; completed_windows() counts the means since reset.
  [[nodiscard]] constexpr S last_change_a() const noexcept { return change_a_; }
  [[nodiscard]] constexpr unsigned run_windows() const noexcept { return run_; }
  // Whether the last change was judged (r_x's mean still enough).
  [[nodiscard]] constexpr bool judged() const noexcept { return judged_; }
  [[nodiscard]] constexpr std::uint32_t completed_windows() const noexcept { return completed_; }
  [[nodiscard]] constexpr S min_change_a() const noexcept { return min_change_a_; }

 private:
  [[nodiscard]] static constexpr std::uint32_t window_ticks(const Params& p, S tick_s) noexcept {
    const S n = p.window_s / tick_s + S(0.5);
    return n >= S(1) && n < S(1e6) + S(1) ? static_cast<std::uint32_t>(n) : 1U;
  }

  std::uint32_t window_ticks_;
  S inverse_ticks_;
  S min_change_a_;
  S max_reference_change_m_;
  unsigned windows_;
  S sum_a_ = S(0);
  S sum_m_ = S(0);
  S mean_a_ = S(0);
  S mean_m_ = S(0);
  S change_a_ = S(0);
  std::uint32_t count_ = 0;
  std::uint32_t completed_ = 0;
  unsigned run_ = 0;
  std::int8_t sign_ = 0;
  bool judged_ = false;
  bool tripped_ = false;
};

}  // namespace ehvalve
