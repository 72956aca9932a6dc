// The EMC state predictor's gains from complementary eigenvalues by polynomial matching
// (docs/MODEL.md §4.2, eqs. 18-21), the free gains' admissible intervals, and the paper's Table 2
// design. constexpr and free of Eigen and libm: host and firmware alike may freeze a design at
// compile time.
//
// Polynomial matching for the generic chain (order N, n = N - 3 drift states). With δ = z - 1,
// e = y - x̂ and q = e/(δ + β), each noise input w_k = l_k·e + m_k·q (k = 0 is "a": l_0 = l_a,
// m_0 = m_a; k ≥ 1 are the drifts l_d[k-1], m_d[k-1]) enters the chain δ²x̂ = Σ_k w_k·δ^-k, so
//   δ^(n+2)(δ + β)·x̂ = Nm(δ)·(y - x̂),   Nm(δ) = Σ_k δ^(n-k)·(l_k·(δ + β) + m_k),
// and the characteristic polynomial is δ^N + β·δ^(N-1) + Nm(δ). Matching it with Π(γ + γ_k)
// = γ^N + c_(N-1)γ^(N-1) + ... + c_0 gives β = c_(N-1), l_a = c_(N-2) and, for k = 0..n,
//   c_(n-k) = β·l_k + m_k + l_(k+1)   (l_(n+1) = 0),
// so every m_k follows from the n free gains l_d. Nm(δ) = Σ_(k ≤ N-2) c_k δ^k whatever l_d is:
// V_px = Nm/(δ^N + Σ c_k δ^k) (Theorem 1, eq. 23), and v̂ = δx̂, â = δv̂ give V_pv, V_pa.
#pragma once
#include <array>
#include <concepts>
#include <cstddef>
#include <limits>

#include <ehvalve/control/emc_predictor.hpp>
#include <ehvalve/numeric.hpp>
#include <ehvalve/status.hpp>

namespace ehvalve {

// c[k] multiplies γ^k in the monic Π(γ + γ_k) (eq. 18); c[N-1] is c_3 for the paper's order.
template <std::floating_point S, std::size_t Order>
using PredictorCoefficients = std::array<S, Order>;

// Gains, characteristic coefficients and the verdict of a design from complementary eigenvalues.
template <std::floating_point S, std::size_t Order = 4>
struct PredictorDesign {
  PredictorGains<S, Order> gains{};
  PredictorCoefficients<S, Order> c{};
  Validation validation{};

  [[nodiscard]] constexpr bool ok() const noexcept { return validation.ok(); }
};

// A closed interval; a side may be ±infinity.
template <std::floating_point S>
struct Interval {
  S low;
  S high;
  [[nodiscard]] constexpr bool contains(S v) const noexcept { return v >= low && v <= high; }
};

namespace detail {
inline constexpr const char* eigenvalue_field[] = {
    "complementary_eigenvalues[0]", "complementary_eigenvalues[1]", "complementary_eigenvalues[2]",
    "complementary_eigenvalues[3]", "complementary_eigenvalues[4]", "complementary_eigenvalues[5]",
    "complementary_eigenvalues[6]", "complementary_eigenvalues[7]"};
inline constexpr const char* free_gain_field[] = {"l_d[0]", "l_d[1]", "l_d[2]", "l_d[3]", "l_d[4]"};

// Reached only when a compile-time design is invalid: its name is the compiler's message.
inline void complementary_eigenvalue_outside_0_1_or_free_gain_outside_its_interval() noexcept {}
}  // namespace detail

// c_k of Π(γ + γ_k) = γ^N + c_(N-1)γ^(N-1) + ... + c_0 (eq. 18), c[k] = c_k.
template <std::floating_point S, std::size_t Order>
[[nodiscard]] constexpr PredictorCoefficients<S, Order> predictor_coefficients(
    const std::array<S, Order>& complementary_eigenvalues) noexcept {
  std::array<S, Order + 1> p{};  // p[k] multiplies γ^k; start from the constant 1
  p[0] = S(1);
  for (std::size_t i = 0; i < Order; ++i) {
    for (std::size_t k = i + 1; k > 0; --k) p[k] = p[k - 1] + complementary_eigenvalues[i] * p[k];
    p[0] *= complementary_eigenvalues[i];
  }
  PredictorCoefficients<S, Order> c{};
  for (std::size_t k = 0; k < Order; ++k) c[k] = p[k];
  return c;
}

// The c_k a set of gains realises (the inverse of the matching: c_(n-k) = β·l_k + m_k + l_(k+1)).
template <std::floating_point S, std::size_t Order>
[[nodiscard]] constexpr PredictorCoefficients<S, Order> predictor_coefficients(
    const PredictorGains<S, Order>& g) noexcept {
  constexpr std::size_t n = Order - 3;
  PredictorCoefficients<S, Order> c{};
  c[Order - 1] = g.beta;
  c[Order - 2] = g.l_a;
  for (std::size_t k = 0; k <= n; ++k) {
    const S l = k == 0 ? g.l_a : g.l_d[k - 1];
    const S m = k == 0 ? g.m_a : g.m_d[k - 1];
    const S next = k < n ? g.l_d[k] : S(0);
    c[n - k] = g.beta * l + m + next;
  }
  return c;
}

// Gains for given c_k and free gains l_d (any real values: the transfer functions do not depend
// on them, Theorem 1); no checks.
template <std::floating_point S, std::size_t Order>
[[nodiscard]] constexpr PredictorGains<S, Order> predictor_gains(
    const PredictorCoefficients<S, Order>& c, const std::array<S, Order - 3>& free_gains) noexcept {
  constexpr std::size_t n = Order - 3;
  PredictorGains<S, Order> g{};
  g.beta = c[Order - 1];
  g.l_a = c[Order - 2];
  g.l_d = free_gains;
  for (std::size_t k = 0; k <= n; ++k) {
    const S l = k == 0 ? g.l_a : g.l_d[k - 1];
    const S next = k < n ? g.l_d[k] : S(0);
    const S m = c[n - k] - g.beta * l - next;
    if (k == 0)
      g.m_a = m;
    else
      g.m_d[k - 1] = m;
  }
  return g;
}

// Admissible interval of the free gain l_d[index] given the others. ehvalve keeps the paper's
// convention m_a ≤ 0 ≤ m_d (eq. 21: l_d ∈ [c_1 - β·l_a, c_0/β] at order 4) and generalises it as
// m_a ≤ 0 ≤ m_d[j] for every drift j: then l_d[0] ≥ c_n - β·l_a, each l_d[k] ≤ (c_(n-1-k) -
// l_d[k+1])/β and, for k ≥ 1, l_d[k] ≤ c_(n-k) - β·l_d[k-1]; l_d[k ≥ 1] is unbounded below.
// l_d = 0 is always admissible (c_1 < c_3·c_2 for positive γ_k, eq. 20).
template <std::floating_point S, std::size_t Order>
[[nodiscard]] constexpr Interval<S> free_gain_interval(const PredictorCoefficients<S, Order>& c,
                                                       const std::array<S, Order - 3>& free_gains,
                                                       std::size_t index) noexcept {
  constexpr std::size_t n = Order - 3;
  const S beta = c[Order - 1];
  const S l_a = c[Order - 2];
  const S next = index + 1 < n ? free_gains[index + 1] : S(0);
  Interval<S> r{-std::numeric_limits<S>::infinity(), (c[n - 1 - index] - next) / beta};
  if (index == 0) {
    r.low = c[n] - beta * l_a;
  } else {
    const S from_previous = c[n - index] - beta * free_gains[index - 1];
    if (from_previous < r.high) r.high = from_previous;
  }
  return r;
}

// Gains from complementary eigenvalues γ_k = 1 - λ_k (eqs. 18-21), with the free gains l_d
// (default 0). The validation names the first γ_k outside (0, 1] (`unstable` for γ_k ≤ 0) or
// the first l_d outside its admissible interval given the others (free_gain_interval; the
// constraints couple neighbours, so a gain can be named because of its neighbour); never throws.
template <std::floating_point S, std::size_t Order>
[[nodiscard]] constexpr PredictorDesign<S, Order> design_predictor(
    const std::array<S, Order>& complementary_eigenvalues,
    const std::array<S, Order - 3>& free_gains = {}) noexcept {
  PredictorDesign<S, Order> d{};
  for (std::size_t k = 0; k < Order; ++k) {
    const S gamma = complementary_eigenvalues[k];
    if (!is_finite(gamma)) {
      d.validation = reject(Status::not_finite, detail::eigenvalue_field[k]);
      return d;
    }
    if (!(gamma > S(0) && gamma <= S(1))) {
      d.validation = reject(gamma > S(0) ? Status::out_of_range : Status::unstable,
                            detail::eigenvalue_field[k]);
      return d;
    }
  }
  d.c = predictor_coefficients(complementary_eigenvalues);
  if constexpr (Order > 3) {
    S scale = S(0);  // a gain a few ulps past an end (rounding) is still accepted
    for (S c : d.c) scale = c > scale ? c : scale;
    const S slack = S(16) * std::numeric_limits<S>::epsilon() * scale;
    for (std::size_t k = 0; k < Order - 3; ++k) {
      if (!is_finite(free_gains[k])) {
        d.validation = reject(Status::not_finite, detail::free_gain_field[k]);
        return d;
      }
      const auto range = free_gain_interval(d.c, free_gains, k);
      if (!(free_gains[k] >= range.low - slack && free_gains[k] <= range.high + slack)) {
        d.validation = reject(Status::out_of_range, detail::free_gain_field[k]);
        return d;
      }
    }
  }
  d.gains = predictor_gains(d.c, free_gains);
  if (const auto v = d.gains.bounded(); !v) d.validation = v;
  return d;
}

// Compile-time design for firmware that freezes its gains: an eigenvalue outside (0, 1] or an
// inadmissible l_d does not compile (the diagnostic names the reason).
template <std::floating_point S, std::size_t Order>
[[nodiscard]] consteval PredictorGains<S, Order> compile_time_predictor_gains(
    const std::array<S, Order>& complementary_eigenvalues,
    const std::array<S, Order - 3>& free_gains = {}) noexcept {
  const auto d = design_predictor(complementary_eigenvalues, free_gains);
  if (!d.ok()) detail::complementary_eigenvalue_outside_0_1_or_free_gain_outside_its_interval();
  return d.gains;
}

// The paper's choice (Table 2, docs/MODEL.md §8): γ = {0.4, 0.4, 0.04, 0.04}, l_d = 0.
template <std::floating_point S>
[[nodiscard]] constexpr std::array<S, 4> paper_complementary_eigenvalues() noexcept {
  return {S(0.4), S(0.4), S(0.04), S(0.04)};
}
template <std::floating_point S>
[[nodiscard]] constexpr PredictorGains<S, 4> paper_predictor_gains() noexcept {
  return compile_time_predictor_gains(paper_complementary_eigenvalues<S>());
}

}  // namespace ehvalve
