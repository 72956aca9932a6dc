// First-order lag tau*dy/dt = u - y, discretised exactly for an input held over each step
// (zero-order hold): y+ = y + (1 - e^{-h/tau})*(u - y). The magnetic lag of eq. 6 and the
// LVDT's output filter of eq. 7.
#pragma once
#include <cmath>
#include <concepts>

namespace ehvalve {

template <std::floating_point S>
class FirstOrderLag {
 public:
  // tau > 0 and h > 0, in seconds; 1 - e^{-h/tau} is formed with expm1 to keep float accurate.
  FirstOrderLag(S time_constant_s, S step_s, S initial_output = S(0)) noexcept
      : gain_(-std::expm1(-step_s / time_constant_s)), output_(initial_output) {}

  // One step with the input held at `input`; returns y at the end of the step.
  constexpr S step(S input) noexcept {
    output_ += gain_ * (input - output_);
    return output_;
  }

  // Steady state at `output` (the input that holds it is the same value).
  constexpr void reset(S output = S(0)) noexcept { output_ = output; }
  [[nodiscard]] constexpr S output() const noexcept { return output_; }
  // 1 - e^{-h/tau}: the discrete pole is 1 - gain.
  [[nodiscard]] constexpr S gain() const noexcept { return gain_; }

 private:
  S gain_;
  S output_;
};

}  // namespace ehvalve
