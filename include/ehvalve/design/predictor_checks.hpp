// The EMC state predictor's design checks and bounds (docs/MODEL.md §4.2): eq. 24's overshoot and
// attenuation, the -3 dB frequency, the discrete Bode integral of eqs. 25-26, the exact bandwidth
// bound they imply, and the paper's eqs. 27-29 heuristic for comparison. Host-side design maths
// (libm, Eigen fixed-size).
#pragma once
#include <array>
#include <cmath>
#include <complex>
#include <concepts>
#include <cstddef>
#include <numbers>
#include <optional>

#include <ehvalve/design/predictor_matching.hpp>
#include <ehvalve/design/predictor_response.hpp>
#include <ehvalve/design/small_matrix.hpp>
#include <ehvalve/numeric.hpp>
#include <ehvalve/status.hpp>

namespace ehvalve {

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
