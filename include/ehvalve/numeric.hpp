// Small constexpr numeric helpers shared by the blocks (no libm, no double in a float build).
#pragma once
#include <concepts>
#include <limits>
#include <type_traits>

namespace ehvalve {

// False for NaN and ±inf. At run time v - v is 0 for a finite v and NaN otherwise: one
// subtraction and one comparison in the tick (IEEE arithmetic; not under -ffast-math). A
// constant expression may not produce that NaN, so it compares against the largest finite value.
template <std::floating_point S>
[[nodiscard]] constexpr bool is_finite(S v) noexcept {
  if (std::is_constant_evaluated())
    return v >= -std::numeric_limits<S>::max() && v <= std::numeric_limits<S>::max();
  return v - v >= S(0);
}

// Clamp that maps NaN to `low` so that a bad value can never pass through a limit.
template <std::floating_point S>
[[nodiscard]] constexpr S clamp_or_low(S v, S low, S high) noexcept {
  if (!(v >= low)) return low;  // also catches NaN
  return v > high ? high : v;
}

}  // namespace ehvalve
