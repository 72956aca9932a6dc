// The smooth nonlinear proportional gain K_dp(·) of the digital law (eq. 31, SPEC §4.3): odd,
// monotone, continuously differentiable, a steep inner slope around zero and an outer slope beyond
// a knee. Firmware block: no libm, no heap, bounded work.
#pragma once
#include <concepts>

#include <ehvalve/numeric.hpp>
#include <ehvalve/status.hpp>

namespace ehvalve {

// A tanh-like smooth saturation without libm: sat(u) = u·(27 + u²)/(27 + 9u²) for |u| < 3, ±1
// beyond. sat(0) = 0, sat'(0) = 1, sat'(u) = 9(u² - 9)²/(27 + 9u²)² ≥ 0, so it is odd, monotone
// and C² (sat' and sat'' vanish at |u| = 3); |sat(u) - tanh(u)| ≤ 0.025 for every u (tested).
template <std::floating_point S>
[[nodiscard]] constexpr S smooth_saturation(S u) noexcept {
  const S u2 = u * u;
  if (u2 >= S(9)) return u > S(0) ? S(1) : S(-1);  // |u| ≥ 3 in one comparison (u² is needed anyway)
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

// K_dp in volts to volts. The inner line (slope inner_slope) meets the outer asymptote
// (slope outer_slope, intercept (inner - outer)·knee) at e = knee_v, as in the piecewise-linear
// K_p of eq. 12; the transition is complete at 3·knee_v.
template <std::floating_point S>
struct SmoothGainParams {
  S inner_slope = S(1);   // K_dp'(0), V/V
  S outer_slope = S(1);   // K_dp'(e) for |e| ≥ 3·knee_v, V/V
  S knee_v = S(0.01);     // where the two lines meet, V

  // The offset the steep part adds beyond the knee: (inner - outer)·knee, V.
  [[nodiscard]] constexpr S step_v() const noexcept { return (inner_slope - outer_slope) * knee_v; }

  // Both slopes positive (so K_dp is monotone, its slope between them) and a positive knee.
  [[nodiscard]] constexpr Validation validate() const noexcept {
    if (!is_finite(inner_slope)) return reject(Status::not_finite, "inner_slope");
    if (!is_finite(outer_slope)) return reject(Status::not_finite, "outer_slope");
    if (!is_finite(knee_v)) return reject(Status::not_finite, "knee_v");
    if (!(inner_slope > S(0))) return reject(Status::out_of_range, "inner_slope");
    if (!(outer_slope > S(0))) return reject(Status::out_of_range, "outer_slope");
    if (!(knee_v > S(0))) return reject(Status::out_of_range, "knee_v");
    return {};
  }
};

// K_dp(e) = outer·e + (inner - outer)·knee·sat(e/knee): odd, monotone, C² (eq. 31's K_dp).
template <std::floating_point S>
class SmoothGain {
 public:
  constexpr explicit SmoothGain(const SmoothGainParams<S>& p) noexcept
      : outer_(p.outer_slope),
        step_(p.step_v()),
        inverse_knee_(S(1) / p.knee_v),
        // From the slopes, not step_: a fused multiply-add can leave step_ a rounding error off 0.
        linear_(!(p.inner_slope > p.outer_slope || p.inner_slope < p.outer_slope)) {}

  // The same function in other units: K'(e) = gain·K(scale·e)/scale, e.g. volts to a current.
  constexpr SmoothGain(const SmoothGainParams<S>& p, S gain, S scale) noexcept
      : SmoothGain(SmoothGainParams<S>{gain * p.inner_slope, gain * p.outer_slope, p.knee_v / scale}) {}

  [[nodiscard]] constexpr S operator()(S error_v) const noexcept {
    // inner == outer (the default design): the step term is exactly 0, skip sat().
    if (linear_) [[likely]] return outer_ * error_v;
    return outer_ * error_v + step_ * smooth_saturation(error_v * inverse_knee_);
  }

  // dK_dp/de at error_v.
  [[nodiscard]] constexpr S slope(S error_v) const noexcept {
    return outer_ + step_ * inverse_knee_ * smooth_saturation_slope(error_v * inverse_knee_);
  }

 private:
  S outer_;
  S step_;
  S inverse_knee_;
  bool linear_;
};

}  // namespace ehvalve
