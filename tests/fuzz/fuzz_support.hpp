// Shared by the libFuzzer harnesses: the invariant check and the ways fuzz bytes become numbers.
#pragma once
#include <bit>
#include <cmath>
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <fuzzer/FuzzedDataProvider.h>
#include <iterator>
#include <limits>
#include <type_traits>

#include <ehvalve/status.hpp>

namespace ehvalve::fuzz {

// A violated invariant: abort at once, so libFuzzer keeps the input (no output, no exceptions).
inline void check(bool invariant) {
  if (!invariant) __builtin_trap();
}

// Independent of the library's own is_finite (numeric.hpp), which the harnesses test.
template <std::floating_point S>
[[nodiscard]] bool finite(S v) {
  return std::isfinite(v);
}

// Any bit pattern: NaNs with payloads, infinities, denormals, the largest magnitudes.
template <std::floating_point S>
[[nodiscard]] S any_bits(FuzzedDataProvider& in) {
  using Bits = std::conditional_t<sizeof(S) == 4, std::uint32_t, std::uint64_t>;
  return std::bit_cast<S>(in.ConsumeIntegral<Bits>());
}

// The values at which validators and arithmetic break, picked by a byte.
template <std::floating_point S>
[[nodiscard]] S special(FuzzedDataProvider& in) {
  using L = std::numeric_limits<S>;
  constexpr S values[] = {S(0),
                          -S(0),
                          S(1),
                          -S(1),
                          L::quiet_NaN(),
                          L::infinity(),
                          -L::infinity(),
                          L::denorm_min(),
                          -L::denorm_min(),
                          L::min(),
                          L::max(),
                          L::lowest(),
                          L::epsilon(),
                          S(1) + L::epsilon(),
                          S(1) - L::epsilon() / S(2),
                          S(0.5)};
  return values[in.ConsumeIntegralInRange<std::size_t>(0, std::size(values) - 1)];
}

// A parameter near its nominal value most of the time (so validation passes and the code behind
// it runs), else scaled by a power of two up to 2^±64, negated, a special value or any bits.
template <std::floating_point S>
[[nodiscard]] S around(FuzzedDataProvider& in, S nominal) {
  switch (in.ConsumeIntegralInRange<int>(0, 7)) {
    case 0:
    case 1:
    case 2:
      return nominal;
    case 3:
      return std::ldexp(nominal, in.ConsumeIntegralInRange<int>(-64, 64));
    case 4:
      return nominal * (S(0.5) + S(in.ConsumeIntegral<std::uint8_t>()) / S(128));
    case 5:
      return -nominal;
    case 6:
      return special<S>(in);
    default:
      return any_bits<S>(in);
  }
}

// A value uniform in [low, high] at 16-bit resolution.
template <std::floating_point S>
[[nodiscard]] S in_range(FuzzedDataProvider& in, S low, S high) {
  return low + (high - low) * S(in.ConsumeIntegral<std::uint16_t>()) / S(65535);
}

// What every validate() promises: ok exactly when no field is named, and a known status.
inline void check_verdict(const Validation& v) {
  check(v.ok() == (v.field == nullptr));
  check(static_cast<unsigned>(v.status) <= static_cast<unsigned>(Status::not_supported));
}

}  // namespace ehvalve::fuzz
