// A parameter's admissible interval, kept in one table per parameter set: its validate() checks
// the table and the tools quote it, so a range is written once.
#pragma once
#include <concepts>

#include <ehvalve/numeric.hpp>
#include <ehvalve/status.hpp>

namespace ehvalve {

// `value` named `name` must be finite and within [low, high] (either end open when flagged).
template <std::floating_point S>
struct FieldRange {
  const char* name;
  S value;
  S low;
  S high;
  bool low_open = false;   // value > low rather than >= low
  bool high_open = false;  // value < high rather than <= high

  // not_finite, out_of_range (NaN-safe) or ok, naming the field.
  [[nodiscard]] constexpr Validation check() const noexcept {
    if (!is_finite(value)) return reject(Status::not_finite, name);
    const bool above = low_open ? value > low : value >= low;
    const bool below = high_open ? value < high : value <= high;
    return above && below ? Validation{} : reject(Status::out_of_range, name);
  }
};

// The first failing check of `ranges`, in order; ok when all pass.
template <typename Ranges>
[[nodiscard]] constexpr Validation check_ranges(const Ranges& ranges) noexcept {
  for (const auto& r : ranges)
    if (const Validation v = r.check(); !v) return v;
  return {};
}

}  // namespace ehvalve
