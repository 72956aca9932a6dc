// Design maths of the EMC state predictor (docs/MODEL.md §4.2, eqs. 18-30): gains from
// complementary eigenvalues by polynomial matching, the transfer functions of eq. 23 (from the
// coefficients and from the state space), the eq. 24 checks, the discrete Bode integral of eq. 25
// and the bounds it implies. Host and firmware alike may freeze a design at compile time.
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
#include <cmath>
#include <complex>
#include <concepts>
#include <cstddef>
#include <limits>
#include <numbers>
#include <optional>

#include <Eigen/Core>

#include <ehvalve/control/emc_predictor.hpp>
#include <ehvalve/design/small_matrix.hpp>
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

// ---------------------------------------------------------------------------------------------
// Transfer functions (eq. 23).

// V_px, V_pv, V_pa: from y_x to x̂ (1), v̂ (m/tick per m) and â (m/tick² per m).
template <std::floating_point S>
struct PredictorResponse {
  std::complex<S> position;
  std::complex<S> rate;
  std::complex<S> acceleration;
};

// δ = e^(j2πfT) - 1, written so that it keeps its precision as f → 0.
template <std::floating_point S>
[[nodiscard]] inline std::complex<S> delta_at(S frequency_hz, S tick_s) noexcept {
  const S half = std::numbers::pi_v<S> * frequency_hz * tick_s;
  const S s = std::sin(half);
  return {S(-2) * s * s, std::sin(S(2) * half)};
}

// Eq. 23 from the coefficients: V_px = Σ_(k ≤ N-2) c_k δ^k / (δ^N + Σ c_k δ^k), V_pv = δ·V_px,
// V_pa = δ²·V_px (exact for the outputs of EmcPredictor::update).
template <std::floating_point S, std::size_t Order>
[[nodiscard]] inline PredictorResponse<S> predictor_response(
    const PredictorCoefficients<S, Order>& c, S frequency_hz, S tick_s) noexcept {
  const std::complex<S> d = delta_at(frequency_hz, tick_s);
  std::complex<S> numerator = c[Order - 2];
  for (std::size_t k = Order - 2; k-- > 0;) numerator = numerator * d + c[k];
  std::complex<S> leading = d + c[Order - 1];  // δ^(N-1)·(δ + β)
  for (std::size_t k = 0; k + 1 < Order; ++k) leading *= d;
  const std::complex<S> denominator = leading + numerator;
  const std::complex<S> vx = numerator / denominator;
  return {vx, d * vx, d * d * vx};
}

// Eq. 23 from the gains (through their c_k): what the controller's feedback design uses.
template <std::floating_point S, std::size_t Order>
[[nodiscard]] inline PredictorResponse<S> predictor_response(const PredictorGains<S, Order>& g,
                                                             S frequency_hz, S tick_s) noexcept {
  return predictor_response(predictor_coefficients(g), frequency_hz, tick_s);
}

// Eq. 15-16 generalised: x(i+1) = A x + L y_x, [x̂ v̂ â]ᵀ = C x + D y_x, state (x̂, v̂, d̂..., q).
template <std::floating_point S, std::size_t Order>
struct PredictorStateSpace {
  Eigen::Matrix<S, int(Order), int(Order)> A;
  Eigen::Matrix<S, int(Order), 1> L;
  Eigen::Matrix<S, 3, int(Order)> C;
  Eigen::Matrix<S, 3, 1> D;
};

template <std::floating_point S, std::size_t Order>
[[nodiscard]] PredictorStateSpace<S, Order> predictor_state_space(
    const PredictorGains<S, Order>& g) noexcept {
  constexpr int N = int(Order);
  constexpr int q = N - 1;
  PredictorStateSpace<S, Order> ss;
  ss.A.setZero();
  ss.L.setZero();
  ss.C.setZero();
  ss.D.setZero();
  ss.A(0, 0) = S(1);
  ss.A(0, 1) = S(1);
  for (int row = 1; row < q; ++row) {  // v̂, then the drifts: each integrates the next state
    const bool is_rate = row == 1;
    const S l = is_rate ? g.l_a : g.l_d[std::size_t(row - 2)];
    const S m = is_rate ? g.m_a : g.m_d[std::size_t(row - 2)];
    ss.A(row, 0) = -l;
    ss.A(row, row) = S(1);
    if (row + 1 < q) ss.A(row, row + 1) = S(1);
    ss.A(row, q) += m;
    ss.L(row) = l;
  }
  ss.A(q, 0) = S(-1);
  ss.A(q, q) = S(1) - g.beta;
  ss.L(q) = S(1);
  ss.C(0, 0) = S(1);
  ss.C(1, 1) = S(1);
  ss.C(2, 0) = -g.l_a;  // â = d̂_1 + l_a·(y_x - x̂) + m_a·q
  if constexpr (Order > 3) ss.C(2, 2) = S(1);
  ss.C(2, q) += g.m_a;
  ss.D(2) = g.l_a;
  return ss;
}

// Eq. 23 from the state space: C (zI - A)⁻¹ L + D. Solved for the deviation from the
// constant-input solution, s' = s - y·e_0, for which (zI - A)s' = -δ·e_0·y (since L + A·e_0 =
// e_0) and y = C s' + (1, 0, 0)y: no cancellation of l_a·y against l_a·x̂ as f → 0.
template <std::floating_point S, std::size_t Order>
[[nodiscard]] PredictorResponse<S> predictor_response_state_space(const PredictorGains<S, Order>& g,
                                                                  S frequency_hz,
                                                                  S tick_s) noexcept {
  using C = std::complex<S>;
  const auto ss = predictor_state_space(g);
  const C delta = delta_at(frequency_hz, tick_s);
  DesignVector<C> rhs = DesignVector<C>::Zero(int(Order));
  rhs(0) = -delta;
  // zI - A = δI - (A - I), precise as z → 1.
  const DesignVector<C> deviation =
      solve_resolvent<S>(ss.A - Eigen::Matrix<S, int(Order), int(Order)>::Identity(), delta, rhs);
  const Eigen::Matrix<C, 3, 1> y = ss.C.template cast<C>() * deviation;
  return {C(S(1)) + y(0), y(1), y(2)};
}

// Eigenvalues of the state matrix A (1 - γ_k for a design; a double root splits by ~√ε).
template <std::floating_point S, std::size_t Order>
[[nodiscard]] std::array<std::complex<S>, Order> predictor_eigenvalues(
    const PredictorGains<S, Order>& g) noexcept {
  const auto solved = eigenvalues(predictor_state_space(g).A);
  std::array<std::complex<S>, Order> out{};
  for (std::size_t k = 0; k < Order; ++k) out[k] = solved.values(int(k));
  return out;
}

// ---------------------------------------------------------------------------------------------
// Design checks (eqs. 24-25) and bounds (docs/MODEL.md §4.2).

// The Nyquist frequency of the control tick, f_max = 1/(2T).
template <std::floating_point S>
[[nodiscard]] constexpr S nyquist_frequency_hz(S tick_s) noexcept {
  return S(0.5) / tick_s;
}

namespace detail {
inline constexpr std::size_t response_grid = 8192;  // uniform in [0, f_max] for scans

template <std::floating_point S, std::size_t Order>
S position_gain(const PredictorCoefficients<S, Order>& c, S f, S tick_s) noexcept {
  return std::abs(predictor_response(c, f, tick_s).position);
}

// The crossing of |V_px| = level between grid frequencies lo and hi, by bisection.
template <std::floating_point S, std::size_t Order>
S crossing_hz(const PredictorCoefficients<S, Order>& c, S tick_s, S level, S lo, S hi) noexcept {
  const bool lo_above = position_gain(c, lo, tick_s) > level;
  for (int i = 0; i < 100 && hi - lo > S(1e-9) * hi; ++i) {
    const S mid = S(0.5) * (lo + hi);
    ((position_gain(c, mid, tick_s) > level) == lo_above ? lo : hi) = mid;
  }
  return S(0.5) * (lo + hi);
}
}  // namespace detail

// The maximum of |V_px| over [0, f_max] and where it is (eq. 24's overshoot).
template <std::floating_point S>
struct GainPeak {
  S gain;
  S frequency_hz;
};

template <std::floating_point S, std::size_t Order>
[[nodiscard]] GainPeak<S> predictor_gain_peak(const PredictorCoefficients<S, Order>& c,
                                              S tick_s) noexcept {
  const S f_max = nyquist_frequency_hz(tick_s);
  const S step = f_max / S(detail::response_grid);
  std::size_t best = 0;
  S best_gain = S(0);
  for (std::size_t i = 0; i <= detail::response_grid; ++i) {
    const S g = detail::position_gain(c, step * S(i), tick_s);
    if (g > best_gain) {
      best_gain = g;
      best = i;
    }
  }
  // Golden-section refinement inside the neighbouring grid cells.
  S lo = best == 0 ? S(0) : step * S(best - 1);
  S hi = best == detail::response_grid ? f_max : step * S(best + 1);
  const S r = (std::sqrt(S(5)) - S(1)) / S(2);
  for (int i = 0; i < 200 && hi - lo > S(1e-9) * f_max; ++i) {
    const S a = hi - r * (hi - lo);
    const S b = lo + r * (hi - lo);
    if (detail::position_gain(c, a, tick_s) < detail::position_gain(c, b, tick_s))
      lo = a;
    else
      hi = b;
  }
  const S f = S(0.5) * (lo + hi);
  const S g = detail::position_gain(c, f, tick_s);
  return g >= best_gain ? GainPeak<S>{g, f} : GainPeak<S>{best_gain, step * S(best)};
}

// The -3 dB frequency: the first where |V_px| falls to 1/√2 (none if it never does below f_max).
template <std::floating_point S, std::size_t Order>
[[nodiscard]] std::optional<S> predictor_bandwidth_3db_hz(const PredictorCoefficients<S, Order>& c,
                                                          S tick_s) noexcept {
  const S level = S(1) / std::sqrt(S(2));
  const S step = nyquist_frequency_hz(tick_s) / S(detail::response_grid);
  for (std::size_t i = 1; i <= detail::response_grid; ++i) {
    if (detail::position_gain(c, step * S(i), tick_s) < level)
      return detail::crossing_hz(c, tick_s, level, step * S(i - 1), step * S(i));
  }
  return std::nullopt;
}

// f_v of eq. 24: the lowest frequency above which |V_px| ≤ attenuation up to f_max (none when
// |V_px(f_max)| > attenuation).
template <std::floating_point S, std::size_t Order>
[[nodiscard]] std::optional<S> predictor_attenuation_frequency_hz(
    const PredictorCoefficients<S, Order>& c, S tick_s, S attenuation) noexcept {
  const S step = nyquist_frequency_hz(tick_s) / S(detail::response_grid);
  if (detail::position_gain(c, step * S(detail::response_grid), tick_s) > attenuation)
    return std::nullopt;
  for (std::size_t i = detail::response_grid; i-- > 0;) {
    if (detail::position_gain(c, step * S(i), tick_s) > attenuation)
      return detail::crossing_hz(c, tick_s, attenuation, step * S(i), step * S(i + 1));
  }
  return S(0);
}

// The eq. 24 requirements: overshoot bound V_p,max, attenuation α, and the largest admissible
// ν = f_v/f_max (1 by default: |V_px| ≤ α must at least hold at the Nyquist frequency).
template <std::floating_point S>
struct PredictorRequirements {
  S peak_gain_max = S(1.25);     // V_p,max
  S attenuation = S(0.1);        // α
  S bandwidth_ratio_max = S(1);  // largest acceptable f_v/f_max

  [[nodiscard]] constexpr Validation validate() const noexcept {
    if (!is_finite(peak_gain_max)) return reject(Status::not_finite, "peak_gain_max");
    if (!is_finite(attenuation)) return reject(Status::not_finite, "attenuation");
    if (!is_finite(bandwidth_ratio_max)) return reject(Status::not_finite, "bandwidth_ratio_max");
    if (!(attenuation > S(0) && attenuation < S(1)))
      return reject(Status::out_of_range, "attenuation");
    if (!(peak_gain_max > S(1))) return reject(Status::out_of_range, "peak_gain_max");
    if (!(bandwidth_ratio_max > S(0) && bandwidth_ratio_max <= S(1)))
      return reject(Status::out_of_range, "bandwidth_ratio_max");
    return {};
  }
};

// The pass/fail of eq. 24 for a design, with the numbers behind it.
template <std::floating_point S>
struct Eq24Check {
  GainPeak<S> peak;
  std::optional<S> attenuation_frequency_hz;  // f_v
  bool peak_ok;                               // max |V_px| ≤ V_p,max
  bool attenuation_ok;                        // f_v exists and f_v/f_max ≤ bandwidth_ratio_max
  [[nodiscard]] constexpr bool passes() const noexcept { return peak_ok && attenuation_ok; }
};

template <std::floating_point S, std::size_t Order>
[[nodiscard]] Eq24Check<S> check_eq24(const PredictorCoefficients<S, Order>& c, S tick_s,
                                      const PredictorRequirements<S>& req = {}) noexcept {
  Eq24Check<S> r{predictor_gain_peak(c, tick_s),
                 predictor_attenuation_frequency_hz(c, tick_s, req.attenuation), false, false};
  r.peak_ok = r.peak.gain <= req.peak_gain_max;
  r.attenuation_ok =
      r.attenuation_frequency_hz.has_value() &&
      *r.attenuation_frequency_hz <= req.bandwidth_ratio_max * nyquist_frequency_hz(tick_s);
  return r;
}

// Both sides of the discrete Bode integral (eq. 25): the mean of ln|V_px| over [0, f_max] and
// ln K_∞ = ln c_(N-2) (the numerator's leading coefficient, eq. 26). They are equal when the
// numerator's zeros lie inside the unit circle (minimum_phase; the poles are, for any design).
template <std::floating_point S>
struct BodeIntegral {
  S mean_ln_gain;
  S ln_k_infinity;
  bool minimum_phase;
};

// The trapezoidal rule over a whole period of a smooth periodic integrand converges
// geometrically, at a rate set by the distance of the poles from the circle (~γ_min).
template <std::floating_point S, std::size_t Order>
[[nodiscard]] BodeIntegral<S> predictor_bode_integral(const PredictorCoefficients<S, Order>& c,
                                                      std::size_t samples = 1u << 15) noexcept {
  const S tick_s = S(1);  // the normalised integral does not depend on T
  const S f_max = nyquist_frequency_hz(tick_s);
  S sum = S(0);
  for (std::size_t i = 0; i <= samples; ++i) {
    const S w = i == 0 || i == samples ? S(0.5) : S(1);
    sum += w * std::log(detail::position_gain(c, f_max * S(i) / S(samples), tick_s));
  }
  // Zeros of Σ c_k δ^k (degree N-2) from its companion matrix, then |z| = |1 + δ| < 1.
  bool inside = true;
  if constexpr (Order > 3) {
    constexpr int m = int(Order) - 2;
    DesignMatrix<S> companion = DesignMatrix<S>::Zero(m, m);
    for (int k = 0; k < m; ++k) companion(0, k) = -c[std::size_t(m - 1 - k)] / c[Order - 2];
    for (int k = 1; k < m; ++k) companion(k, k - 1) = S(1);
    const auto zeros = eigenvalues(companion);
    for (int k = 0; k < m; ++k) inside = inside && std::abs(S(1) + zeros.values(k)) < S(1);
  } else {
    inside = std::abs(S(1) - c[0] / c[1]) < S(1);  // the single zero δ = -c_0/c_1
  }
  return {sum / S(samples), std::log(c[Order - 2]), inside};
}

// The exact bound that eqs. 24-25 imply (docs/MODEL.md §4.2): ν = f_v/f_max ≥ (ln K_∞ - ln α)/
// (ln V_p,max - ln α), with K_∞ = c_(N-2) for a minimum-phase design (0.322 for the paper's).
template <std::floating_point S>
[[nodiscard]] inline S bandwidth_ratio_lower_bound(S k_infinity, S peak_gain_max,
                                                   S attenuation) noexcept {
  using std::log;
  return (log(k_infinity) - log(attenuation)) / (log(peak_gain_max) - log(attenuation));
}

// THE PAPER'S HEURISTIC, eq. 29: ρ(ν) = (2 ln ν - (ln V_p,max - ln α)·ν)/(ln α - 2 ln π) ≤ 1.
// It rests on eq. 27's K_∞ ≈ (π·ν)², far from the true c_2 (5.9 against 0.2256 for the paper's
// design); offered for comparison only. Prefer bandwidth_ratio_lower_bound.
template <std::floating_point S>
[[nodiscard]] inline S paper_rho_heuristic(S bandwidth_ratio, S peak_gain_max,
                                           S attenuation) noexcept {
  using std::log;
  const S pi = std::numbers::pi_v<S>;
  return (S(2) * log(bandwidth_ratio) - (log(peak_gain_max) - log(attenuation)) * bandwidth_ratio) /
         (log(attenuation) - S(2) * log(pi));
}

// The paper's heuristic K_∞ ≈ (π·ν)² (eq. 27), for comparison with the true c_(N-2).
template <std::floating_point S>
[[nodiscard]] constexpr S paper_heuristic_k_infinity(S bandwidth_ratio) noexcept {
  const S x = std::numbers::pi_v<S> * bandwidth_ratio;
  return x * x;
}

// The smallest ν in (0, 1] with ρ(ν) ≤ 1 (the paper's heuristic, eq. 29); none if there is none.
// ρ falls with ν up to 2/(ln V_p,max - ln α), so the set starts at a single crossing.
template <std::floating_point S>
[[nodiscard]] std::optional<S> paper_heuristic_bandwidth_ratio(S peak_gain_max,
                                                               S attenuation) noexcept {
  const S spread = std::log(peak_gain_max) - std::log(attenuation);
  const S turn = spread > S(2) ? S(2) / spread : S(1);
  if (paper_rho_heuristic(turn, peak_gain_max, attenuation) > S(1)) return std::nullopt;
  S lo = S(0);
  S hi = turn;
  for (int i = 0; i < 200 && hi - lo > S(1e-12); ++i) {
    const S mid = S(0.5) * (lo + hi);
    (paper_rho_heuristic(mid, peak_gain_max, attenuation) > S(1) ? lo : hi) = mid;
  }
  return hi;
}

}  // namespace ehvalve
