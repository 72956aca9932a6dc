// Stable, minimum-phase predictor designs for every supported order, shared by the predictor
// tests: complementary eigenvalues spread geometrically from 0.8 to 0.05 (distinct, so the
// state matrix's eigenvalues are well conditioned), and the paper's design at order 4.
#pragma once
#include <array>
#include <concepts>
#include <cstddef>
#include <utility>

namespace ehvalve::test {

template <std::floating_point S, std::size_t Order>
constexpr std::array<S, Order> example_complementary_eigenvalues() {
  if constexpr (Order == 3)
    return {S(0.8), S(0.2), S(0.05)};
  else if constexpr (Order == 4)
    return {S(0.8), S(0.32), S(0.13), S(0.05)};
  else if constexpr (Order == 5)
    return {S(0.8), S(0.4), S(0.2), S(0.1), S(0.05)};
  else if constexpr (Order == 6)
    return {S(0.8), S(0.46), S(0.26), S(0.15), S(0.087), S(0.05)};
  else if constexpr (Order == 7)
    return {S(0.8), S(0.5), S(0.32), S(0.2), S(0.13), S(0.08), S(0.05)};
  else
    return {S(0.8), S(0.54), S(0.36), S(0.24), S(0.16), S(0.11), S(0.074), S(0.05)};
}

// Calls f.template operator()<Order>() for every supported order, 3..8.
template <class F>
void for_each_predictor_order(F&& f) {
  [&]<std::size_t... I>(std::index_sequence<I...>) { (f.template operator()<I + 3>(), ...); }
  (std::make_index_sequence<6>{});
}

}  // namespace ehvalve::test
