// Small constexpr numeric helpers shared by the blocks (no libm, no double in a float build).
#pragma once
#include <concepts>
#include <limits>

namespace ehvalve {

// False for NaN and ±inf; usable in constexpr and under -ffast-math-free strict builds.
template <std::floating_point S>
[[nodiscard]] constexpr bool is_finite(S v) noexcept {
  return v >= -std::numeric_limits<S>::max() && v <= std::numeric_limits<S>::max();
}

// Clamp that maps NaN to `low` so that a bad value can never pass through a limit.
template <std::floating_point S>
[[nodiscard]] constexpr S clamp_or_low(S v, S low, S high) noexcept {
  if (!(v >= low)) return low;  // also catches NaN
  return v > high ? high : v;
}

}  // namespace ehvalve
