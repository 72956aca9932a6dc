// The odd two-slope proportional gains: the analogue K_p(·) (eq. 12, Fig. 5), piecewise linear,
// and the digital K_dp(·) (eq. 31), continuously differentiable; both a steep inner slope around
// zero and an outer slope beyond a knee, on the same breakpoints. Firmware header: no libm, no
// heap, bounded work.
#pragma once
#include <concepts>

#include <ehvalve/numeric.hpp>
#include <ehvalve/status.hpp>

namespace ehvalve {

// Volts to volts; the defaults are the paper's K_p (Table 1: 40 up to 16.7 mV, 4 beyond; the knee
// supplies the dead band's half width for R = 4 Ω and w = 0.3 A, see dead_band_knee_v).
template <std::floating_point S>
struct TwoSlopeGainParams {
  S inner_slope = S(40);  // the slope around zero, V/V
  S outer_slope = S(4);   // the slope beyond the knee, V/V
  S knee_v = S(16.7e-3);  // where the inner line meets the outer one, V

  // The offset the steep part adds beyond the knee: (inner - outer)·knee, V.
  [[nodiscard]] constexpr S step_v() const noexcept { return (inner_slope - outer_slope) * knee_v; }

  // Positive slopes (so the gain is monotone) and a positive knee.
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

// The knee at which the steep part has supplied exactly the dead band's half width (docs/MODEL.md
// §3): (inner - outer)·V_knee = R·w/2, so V_knee = R·w / (2·(inner - outer)), V.
template <std::floating_point S>
[[nodiscard]] constexpr S dead_band_knee_v(S inner_slope, S outer_slope, S resistance_ohm,
                                           S dead_band_width_a) noexcept {
  return resistance_ohm * dead_band_width_a / (S(2) * (inner_slope - outer_slope));
}

// K_p(e) = outer·e + (inner - outer)·clamp(e, -knee, knee) (eq. 12): odd and monotone.
template <std::floating_point S>
class PiecewiseGain {
 public:
  constexpr explicit PiecewiseGain(const TwoSlopeGainParams<S>& p = {}) noexcept : p_(p) {}

  [[nodiscard]] constexpr S operator()(S error_v) const noexcept {
    const S inner = error_v > p_.knee_v ? p_.knee_v : (error_v < -p_.knee_v ? -p_.knee_v : error_v);
    return p_.outer_slope * error_v + (p_.inner_slope - p_.outer_slope) * inner;
  }

  // The local slope k_p(e) of eq. 12 (the inner one at the knee itself).
  [[nodiscard]] constexpr S slope(S error_v) const noexcept {
    return abs_of(error_v) > p_.knee_v ? p_.outer_slope : p_.inner_slope;
  }

  [[nodiscard]] constexpr const TwoSlopeGainParams<S>& params() const noexcept { return p_; }

 private:
  TwoSlopeGainParams<S> p_;
};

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
