// Dead band of the solenoid hysteresis (eq. 6, docs/MODEL.md §2.2): a play (backlash) operator of
// total width w with unit-slope edges.
#pragma once
#include <algorithm>
#include <concepts>

namespace ehvalve {

// c_b+ = min(I + w/2, max(I - w/2, c_b)): the output holds until the input leaves the band of
// half width w/2 around it, then follows the edge. Amperes in, amperes out.
template <std::floating_point S>
class PlayOperator {
 public:
  // `initial_output_a` is c_b(0); docs/MODEL.md §2.2's default is I(0) - w/2, as after a rising
  // current.
  constexpr PlayOperator(S width_a, S initial_output_a) noexcept
      : half_width_a_(S(0.5) * width_a), output_a_(initial_output_a) {}

  constexpr S step(S input_a) noexcept {
    output_a_ = std::min(input_a + half_width_a_, std::max(input_a - half_width_a_, output_a_));
    return output_a_;
  }

  constexpr void reset(S output_a) noexcept { output_a_ = output_a; }
  [[nodiscard]] constexpr S output_a() const noexcept { return output_a_; }
  [[nodiscard]] constexpr S width_a() const noexcept { return S(2) * half_width_a_; }

 private:
  S half_width_a_;
  S output_a_;
};

}  // namespace ehvalve
