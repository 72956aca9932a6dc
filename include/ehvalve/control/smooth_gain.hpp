// The smooth nonlinear proportional gain K_dp(·) of the digital law (eq. 31, SPEC §4.3): odd,
// monotone, continuously differentiable, a steep inner slope around zero and an outer slope beyond
// a knee. Firmware block: no libm, no heap, bounded work.
#pragma once
#include <concepts>

#include <ehvalve/control/two_slope_gain.hpp>

namespace ehvalve {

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

// K_dp in volts to volts on TwoSlopeGainParams: the inner line meets the outer asymptote
// (intercept step_v()) at e = knee_v, as in the piecewise-linear K_p of eq. 12; the transition is
// complete at 3·knee_v.
// K_dp(e) = outer·e + (inner - outer)·knee·sat(e/knee): odd, monotone, C² (eq. 31's K_dp).
template <std::floating_point S>
class SmoothGain {
 public:
  constexpr explicit SmoothGain(const TwoSlopeGainParams<S>& p) noexcept
      : outer_(p.outer_slope),
        step_(p.step_v()),
        inverse_knee_(S(1) / p.knee_v),
        // From the slopes, not step_: a fused multiply-add can leave step_ a rounding error off 0.
        linear_(!(p.inner_slope > p.outer_slope || p.inner_slope < p.outer_slope)) {}

  // The same function in other units: K'(e) = gain·K(scale·e)/scale, e.g. volts to a current.
  constexpr SmoothGain(const TwoSlopeGainParams<S>& p, S gain, S scale) noexcept
      : SmoothGain(
            TwoSlopeGainParams<S>{gain * p.inner_slope, gain * p.outer_slope, p.knee_v / scale}) {}

  [[nodiscard]] constexpr S operator()(S error_v) const noexcept {
    // inner == outer (the default design): the step term is exactly 0, skip sat().
    if (linear_) [[likely]]
      return outer_ * error_v;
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
