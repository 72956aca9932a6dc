// Innovation monitor: the reading judged against the EMC predictor's model (eqs. 14-17). Two
// statistics, both normalised by the reading's own noise, estimated at run time:
//   frozen:       the tick-to-tick change |y(i) - y(i-1)| below `freeze_ratio` of the noise for
//                 `freeze_ticks` ticks in a row; a live sensor cannot hold still to a fraction of
//                 its noise, whatever the spool does, and a frozen ADC or demodulator does;
//   inconsistent: the model error e_m = y - x̂ changed over `window_ticks` ticks by more than
//                 `sigmas` of what noise alone does plus what the design's model error allows,
//                 on `persist_ticks` ticks in a row: a step (jump), or a reading that stops or
//                 turns faster than the model can follow while it predicts motion.
// The noise is the mean square of the second difference of y (the motion drops out), so the
// thresholds follow the sensor actually fitted, not one plant's constants. Firmware block: no
// heap, no libm, bounded work.
#pragma once
#include <array>
#include <concepts>
#include <cstddef>
#include <cstdint>

#include <ehvalve/numeric.hpp>
#include <ehvalve/plant/valve_params.hpp>
#include <ehvalve/status.hpp>

namespace ehvalve {

enum class InnovationStatus : std::uint8_t { ok = 0, frozen, inconsistent };

[[nodiscard]] constexpr const char* to_string(InnovationStatus s) noexcept {
  switch (s) {
    case InnovationStatus::ok:
      return "ok";
    case InnovationStatus::frozen:
      return "frozen";
    case InnovationStatus::inconsistent:
      return "inconsistent";
  }
  return "unknown";
}

// Why these numbers (measured figures in docs/SUPERVISION.md): white tick noise σ gives a second
// difference of variance 6σ² (the estimate n²) and a one-tick change of e_m of 2σ² = n²/3. A live
// reading moves less than ε·n with probability erf(ε·√6/2) ≈ 1.4ε per tick: ε = 1e-3 on 4 ticks
// is ~4e-12 per tick, 2e-5 in ten minutes. The change test adds to k = 7 noise sigmas what the
// design's model error does in one tick on normal motion (the predictor lags a change of
// acceleration; largest at a 50 % square's step): a one-tick step beyond a = 50 µm is a jump.
template <std::floating_point S>
struct InnovationMonitorParams {
  // The datasheet's tick-mean noise σ, m (A_n·√(1/(2T))); the frozen test is off while the
  // estimate is below a hundredth of it (a sensor without noise cannot be judged so). The LVDT's
  // own low-pass makes the real tick-to-tick noise several times smaller than this bound.
  S noise_m = SensorParams<S>{}.noise_density_m_per_sqrt_hz * S(70.710678);  // √(1/(2·100 µs))
  unsigned noise_ticks = 1024;  // time constant of the noise estimate, ticks
  S freeze_ratio = S(1e-3);     // ε
  unsigned freeze_ticks = 4;
  unsigned window_ticks = 1;    // W ≤ max_window: the change of e_m is over W ticks
  S sigmas = S(7);              // k
  S model_change_m = S(50e-6);  // a: the change of e_m over W ticks the design's model error allows
  unsigned persist_ticks = 1;
  // κ: the predictor's largest one-tick change of e_m per unit step of the spool's acceleration,
  // ticks (from its gains: 9.1 for the default design, test_innovation_monitor.cpp). The change
  // test allows κ·A more, A the reading's recent acceleration |Δ²y| (low-passed over
  // acceleration_ticks, its peak held over acceleration_hold_ticks, learnt on trusted ticks only):
  // a spool that brakes hard (a 50 % square's steps on the corner valves) is motion
  // the predictor lags, not a jump. 0 turns it off.
  S acceleration_lag_ticks = S(10);
  unsigned acceleration_ticks = 4;
  unsigned acceleration_hold_ticks = 20;

  static constexpr unsigned max_window = 16;

  [[nodiscard]] constexpr Validation validate() const noexcept {
    if (!is_finite(noise_m)) return reject(Status::not_finite, "noise_m");
    if (!is_finite(freeze_ratio)) return reject(Status::not_finite, "freeze_ratio");
    if (!is_finite(sigmas)) return reject(Status::not_finite, "sigmas");
    if (!(noise_m > S(0) && noise_m < S(1))) return reject(Status::out_of_range, "noise_m");
    if (noise_ticks < 1 || noise_ticks > 1000000U)
      return reject(Status::out_of_range, "noise_ticks");
    if (!(freeze_ratio >= S(0) && freeze_ratio < S(1)))
      return reject(Status::out_of_range, "freeze_ratio");
    if (freeze_ticks > 1000000U) return reject(Status::out_of_range, "freeze_ticks");
    if (window_ticks < 1 || window_ticks > max_window)
      return reject(Status::out_of_range, "window_ticks");
    if (!(sigmas > S(0) && sigmas < S(1e3))) return reject(Status::out_of_range, "sigmas");
    if (!is_finite(model_change_m)) return reject(Status::not_finite, "model_change_m");
    if (!(model_change_m >= S(0) && model_change_m < S(1)))
      return reject(Status::out_of_range, "model_change_m");
    if (persist_ticks < 1 || persist_ticks > 1000000U)
      return reject(Status::out_of_range, "persist_ticks");
    if (!is_finite(acceleration_lag_ticks))
      return reject(Status::not_finite, "acceleration_lag_ticks");
    if (!(acceleration_lag_ticks >= S(0) && acceleration_lag_ticks < S(1e3)))
      return reject(Status::out_of_range, "acceleration_lag_ticks");
    if (acceleration_ticks < 1 || acceleration_ticks > 1000000U)
      return reject(Status::out_of_range, "acceleration_ticks");
    if (acceleration_hold_ticks < 1 || acceleration_hold_ticks > 1000000U)
      return reject(Status::out_of_range, "acceleration_hold_ticks");
    return {};
  }
};

// update(y, x̂) once per tick with the measured position y_x and the prediction x̂ it is compared
// with (the predictor's x̂(i) before its update), both in m and finite (the caller range-checks
// the reading first). freeze_ticks = 0 turns the frozen test off. The noise estimate starts at 0
// and learns only on ticks judged ok, so a fault does not raise its own threshold and a reading
// that never moved (no noise seen yet) is not called frozen.
template <std::floating_point S>
class InnovationMonitor {
 public:
  using Params = InnovationMonitorParams<S>;

  constexpr explicit InnovationMonitor(const Params& p) noexcept
      : freeze2_(p.freeze_ratio * p.freeze_ratio),
        sigmas2_third_(p.sigmas * p.sigmas / S(3)),
        allowance2_(p.model_change_m * p.model_change_m),
        min_noise2_(S(6e-4) * p.noise_m * p.noise_m),  // 6·(σ/100)²
        gain_(S(1) / static_cast<S>(p.noise_ticks)),
        noise_ticks_(p.noise_ticks),
        freeze_ticks_(p.freeze_ticks),
        window_(p.window_ticks < 1
                    ? 1U
                    : (p.window_ticks > Params::max_window ? Params::max_window : p.window_ticks)),
        persist_ticks_(p.persist_ticks < 1 ? 1U : p.persist_ticks),
        lag_(p.acceleration_lag_ticks),
        acceleration_gain_(S(1) /
                           static_cast<S>(p.acceleration_ticks < 1 ? 1U : p.acceleration_ticks)),
        hold_decay_(S(1) - S(1) / static_cast<S>(p.acceleration_hold_ticks < 1
                                                     ? 1U
                                                     : p.acceleration_hold_ticks)) {}

  constexpr InnovationStatus update(S measured_m, S predicted_m) noexcept {
    const S e = measured_m - predicted_m;
    if (history_ < 2) return prime(measured_m, e);
    const S d1 = measured_m - last_m_;
    const S d2 = d1 - last_d1_;
    last_m_ = measured_m;
    last_d1_ = d1;
    const S oldest = errors_[head_];
    errors_[head_] = e;
    head_ = head_ + 1 == window_ ? 0 : head_ + 1;
    change_m_ = e - oldest;  // over window_ ticks once the ring is full (before: over fewer)

    const bool still = freeze_ticks_ > 0 && noise2_ > min_noise2_ && d1 * d1 < freeze2_ * noise2_;
    still_ = still ? (still_ < freeze_ticks_ ? still_ + 1 : still_) : 0U;
    const bool far = change_m_ * change_m_ > threshold2();
    far_ = far ? (far_ < persist_ticks_ ? far_ + 1 : far_) : 0U;

    if (freeze_ticks_ > 0 && still_ >= freeze_ticks_)
      status_ = InnovationStatus::frozen;
    else if (far_ >= persist_ticks_)
      status_ = InnovationStatus::inconsistent;
    else
      status_ = InnovationStatus::ok;
    // The second difference holds a step of the reading for two ticks: nothing is learnt from the
    // two ticks after a verdict other than ok (a jump would teach its own size as noise and
    // acceleration, and the threshold would then let it pass).
    if (status_ != InnovationStatus::ok) quiet_ = 2;
    // Readings beyond any stroke (a range check configured wide open) can overflow d2²: nothing
    // is learnt from them, so the estimates stay finite (found by fuzzing).
    const bool learnable = status_ == InnovationStatus::ok && !still && !far && is_finite(d2 * d2);
    if (learnable && quiet_ > 0) {
      --quiet_;
    } else if (learnable) {
      learn(d2 * d2);
      acceleration_m_ += acceleration_gain_ * (d2 - acceleration_m_);
      const S a = acceleration_m_ < S(0) ? -acceleration_m_ : acceleration_m_;
      held_m_ = a > hold_decay_ * held_m_ ? a : hold_decay_ * held_m_;
    }
    return status_;
  }

  // Forget the reading's history (the noise estimate is kept: it describes the sensor).
  constexpr void reset() noexcept {
    history_ = 0;
    still_ = 0;
    far_ = 0;
    head_ = 0;
    change_m_ = S(0);
    acceleration_m_ = S(0);
    held_m_ = S(0);
    quiet_ = 0;
    status_ = InnovationStatus::ok;
  }
  // Also the noise estimate: learnt again from the next readings.
  constexpr void reset_noise() noexcept {
    reset();
    noise2_ = S(0);
    learnt_ = 0;
  }

  [[nodiscard]] constexpr InnovationStatus status() const noexcept { return status_; }
  // The run-time noise estimate: RMS tick noise σ̂ squared, m² (n²/6).
  [[nodiscard]] constexpr S noise_variance_m2() const noexcept { return noise2_ / S(6); }
  // The statistic of the inconsistent test against its threshold: > 1 is inconsistent.
  [[nodiscard]] constexpr S normalised_change2() const noexcept {
    return change_m_ * change_m_ / threshold2();
  }
  [[nodiscard]] constexpr S model_error_change_m() const noexcept { return change_m_; }
  // Whether a model error e is within the inconsistent test's threshold (k·√(n²/3)).
  [[nodiscard]] constexpr bool within_threshold(S e) const noexcept {
    return e * e <= threshold2();
  }
  // The change test's threshold squared: k²·n²/3 + a² + (κ·A)², m².
  [[nodiscard]] constexpr S threshold2() const noexcept {
    const S lagged = lag_ * held_m_;
    return sigmas2_third_ * noise2_ + allowance2_ + lagged * lagged;
  }
  // A, the reading's recent acceleration the threshold allows for, m/tick².
  [[nodiscard]] constexpr S acceleration_m_per_tick2() const noexcept { return held_m_; }
  [[nodiscard]] constexpr unsigned still_ticks() const noexcept { return still_; }

 private:
  // The running mean of d2² over the first noise_ticks readings, an exponential one after: the
  // estimate is usable within a few ticks of power-up and then forgets at 1/noise_ticks.
  constexpr void learn(S d2_squared) noexcept {
    if (learnt_ < noise_ticks_) {
      ++learnt_;
      noise2_ += (d2_squared - noise2_) / static_cast<S>(learnt_);
    } else {
      noise2_ += gain_ * (d2_squared - noise2_);
    }
  }

  constexpr InnovationStatus prime(S measured_m, S e) noexcept {
    if (history_ == 0) {
      errors_.fill(e);
      last_d1_ = S(0);
    } else {
      last_d1_ = measured_m - last_m_;
      for (auto& x : errors_) x = e;
    }
    last_m_ = measured_m;
    head_ = 0;
    ++history_;
    status_ = InnovationStatus::ok;
    return status_;
  }

  S freeze2_;
  S sigmas2_third_;
  S allowance2_;
  S min_noise2_;
  S gain_;
  unsigned noise_ticks_;
  unsigned freeze_ticks_;
  unsigned window_;
  unsigned persist_ticks_;
  S lag_;
  S acceleration_gain_;
  S hold_decay_;
  S acceleration_m_ = S(0);
  S held_m_ = S(0);
  S noise2_ = S(0);
  unsigned learnt_ = 0;
  std::array<S, Params::max_window> errors_{};
  unsigned head_ = 0;
  S last_m_ = S(0);
  S last_d1_ = S(0);
  S change_m_ = S(0);
  unsigned history_ = 0;
  unsigned still_ = 0;
  unsigned far_ = 0;
  unsigned quiet_ = 0;
  InnovationStatus status_ = InnovationStatus::ok;
};

}  // namespace ehvalve
