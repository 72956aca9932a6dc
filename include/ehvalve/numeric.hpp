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

// |v| without libm (NaN stays NaN).
template <std::floating_point S>
[[nodiscard]] constexpr S abs_of(S v) noexcept {
  return v < S(0) ? -v : v;
}

// A tanh-like smooth saturation without libm: sat(u) = u·(27 + u²)/(27 + 9u²) for |u| < 3, ±1
// beyond. sat(0) = 0, sat'(0) = 1, sat'(u) = 9(u² - 9)²/(27 + 9u²)² ≥ 0, so it is odd, monotone
// and C² (sat' and sat'' vanish at |u| = 3); |sat(u) - tanh(u)| ≤ 0.025 for every u (tested).
template <std::floating_point S>
[[nodiscard]] constexpr S smooth_saturation(S u) noexcept {
  const S u2 = u * u;
  if (u2 >= S(9))
    return u > S(0) ? S(1) : S(-1);  // |u| ≥ 3 in one comparison (u² is needed anyway)
  return u * (S(27) + u2) / (S(27) + S(9) * u2);
}

// Its derivative, for linearisation and tests.
template <std::floating_point S>
[[nodiscard]] constexpr S smooth_saturation_slope(S u) noexcept {
  if (u >= S(3) || u <= S(-3)) return S(0);
  const S u2 = u * u;
  const S n = u2 - S(9);
  const S d = S(27) + S(9) * u2;
  return S(9) * n * n / (d * d);
}

}  // namespace ehvalve
