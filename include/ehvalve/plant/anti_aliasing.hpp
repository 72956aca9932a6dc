// Anti-aliasing by integrate-and-dump (docs/MODEL.md §2.5): y_x(i) is the mean of V_m over the tick
// [t_{i-1}, t_i), formed from the sensor samples of the plant steps.
#pragma once
#include <concepts>

namespace ehvalve {

// The mean is trapezoidal: each step contributes the average of its two end samples (the last
// sample of the previous tick starts this one), which is exact for a V_m linear over each step
// and does not lead the signal by half a step as a plain sample mean would.
template <std::floating_point S>
class IntegrateAndDump {
 public:
  constexpr explicit IntegrateAndDump(S initial_sample_v = S(0)) noexcept {
    reset(initial_sample_v);
  }

  // The sample at the end of one plant step.
  constexpr void accumulate(S sample_v) noexcept {
    sum_v_ += S(0.5) * (previous_v_ + sample_v);
    previous_v_ = sample_v;
    ++count_;
  }

  // The mean since the last dump (the last mean again if nothing was accumulated); restarts.
  constexpr S dump() noexcept {
    if (count_ > 0) mean_v_ = sum_v_ / static_cast<S>(count_);
    sum_v_ = S(0);
    count_ = 0;
    return mean_v_;
  }

  // Starts with `sample_v` as the sample at the tick boundary and as the last mean.
  constexpr void reset(S sample_v) noexcept {
    previous_v_ = sample_v;
    mean_v_ = sample_v;
    sum_v_ = S(0);
    count_ = 0;
  }

  [[nodiscard]] constexpr unsigned count() const noexcept { return count_; }

 private:
  S previous_v_ = S(0);
  S mean_v_ = S(0);
  S sum_v_ = S(0);
  unsigned count_ = 0;
};

}  // namespace ehvalve
