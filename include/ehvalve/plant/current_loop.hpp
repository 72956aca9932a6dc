// The current regulator seen from the position loop (eq. 1, docs/MODEL.md §2.1):
// I(t) = clamp(I_ref(t - tau) + e_t(t), 0, I_max), |e_t| <= jitter, optional slew-rate limit.
#pragma once
#include <algorithm>
#include <array>
#include <cmath>
#include <concepts>
#include <cstddef>
#include <cstdint>

#include <ehvalve/plant/noise.hpp>
#include <ehvalve/plant/valve_params.hpp>
#include <ehvalve/status.hpp>

namespace ehvalve {

// The delay is a whole number of plant steps, round(tau/h), held in a ring of `Capacity`
// samples (no heap). The jitter is uniform on [-jitter, +jitter], drawn by draw_jitter() once
// per control tick and held over that tick's sub-steps (the regulator's error is a per-PWM-period
// quantity); the slew limit, when on, bounds |I+ - I| to slew*h.
template <std::floating_point S, std::size_t Capacity>
class CurrentLoop {
  static_assert(Capacity >= 1, "the delay line needs at least one sample");

 public:
  CurrentLoop(const CurrentLoopParams<S>& params, S step_s, std::uint64_t seed) noexcept
      : jitter_bound_a_(params.jitter_a),
        max_current_a_(params.max_current_a),
        max_increment_a_(params.slew_rate_a_per_s * step_s),
        noise_(seed) {
    const long samples = std::lround(params.delay_s / step_s);
    if (!(samples >= 0 && static_cast<std::size_t>(samples) < Capacity)) {
      validation_ = reject(Status::out_of_range, "current.delay_s");  // does not fit: clamped
      delay_samples_ = samples < 0 ? 0 : Capacity - 1;
    } else {
      delay_samples_ = static_cast<std::size_t>(samples);
    }
    reset(S(0));
  }

  // ok, or current.delay_s out_of_range when tau/h does not fit in Capacity - 1 samples.
  [[nodiscard]] constexpr Validation validation() const noexcept { return validation_; }
  [[nodiscard]] constexpr std::size_t delay_samples() const noexcept { return delay_samples_; }

  // A new jitter value for the tick that starts now.
  void draw_jitter() noexcept { jitter_a_ = noise_.uniform(-jitter_bound_a_, jitter_bound_a_); }

  // One plant step with the current reference `reference_a`; returns the coil current I.
  constexpr S step(S reference_a) noexcept {
    line_[head_] = reference_a;
    const S delayed =
        line_[head_ >= delay_samples_ ? head_ - delay_samples_ : head_ + Capacity - delay_samples_];
    head_ = head_ + 1 == Capacity ? 0 : head_ + 1;
    S target = std::clamp(delayed + jitter_a_, S(0), max_current_a_);
    if (max_increment_a_ > S(0))
      target = current_a_ + std::clamp(target - current_a_, -max_increment_a_, max_increment_a_);
    current_a_ = target;
    return current_a_;
  }

  // Steady state at `current_a`: the delay line full of it, no jitter until the next draw.
  constexpr void reset(S current_a) noexcept {
    line_.fill(current_a);
    head_ = 0;
    jitter_a_ = S(0);
    current_a_ = current_a;
  }

  [[nodiscard]] constexpr S current_a() const noexcept { return current_a_; }
  [[nodiscard]] constexpr S jitter_a() const noexcept { return jitter_a_; }

 private:
  std::array<S, Capacity> line_{};
  std::size_t head_ = 0;
  std::size_t delay_samples_ = 0;
  S jitter_bound_a_;
  S max_current_a_;
  S max_increment_a_;
  S jitter_a_ = S(0);
  S current_a_ = S(0);
  Validation validation_{};
  Noise<S> noise_;
};

}  // namespace ehvalve
