// Tolerances that fit the scalar type (docs/ARCHITECTURE.md, Conventions): relative 1e-12 for
// double algebra, 1e-5 for float.
#pragma once
#include <concepts>

namespace ehvalve::test {
template <std::floating_point S>
constexpr S relative_tolerance() {
  if constexpr (sizeof(S) >= sizeof(double))
    return S(1e-12);
  else
    return S(1e-5);
}
}  // namespace ehvalve::test
