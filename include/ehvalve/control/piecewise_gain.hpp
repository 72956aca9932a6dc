// The analogue controller's nonlinear proportional gain K_p(·) (eq. 12, Fig. 5): odd, monotone,
// piecewise linear, a steep inner slope up to a knee and a flatter outer slope beyond it.
// Firmware block: no libm, no heap, bounded work.
#pragma once
#include <concepts>

#include <ehvalve/numeric.hpp>
#include <ehvalve/status.hpp>

namespace ehvalve {

// The knee at which the steep part has supplied exactly the dead band's half width (SPEC §3):
// (inner - outer)·V_knee = R·w/2, so V_knee = R·w / (2·(inner - outer)), V.
template <std::floating_point S>
[[nodiscard]] constexpr S dead_band_knee_v(S inner_slope, S outer_slope, S resistance_ohm,
                                           S dead_band_width_a) noexcept {
  return resistance_ohm * dead_band_width_a / (S(2) * (inner_slope - outer_slope));
}

// Breakpoints of K_p, volts to volts (Table 1: k_p = 4…40; the knee 16.7 mV for R = 4 Ω and
// w = 0.3 A, see dead_band_knee_v).
template <std::floating_point S>
struct PiecewiseGainParams {
  S inner_slope = S(40);     // K_p'(e) for |e| < knee_v, V/V
  S outer_slope = S(4);      // K_p'(e) for |e| > knee_v, V/V
  S knee_v = S(16.7e-3);     // the breakpoint, V

  // The offset the steep part adds beyond the knee: (inner - outer)·knee, V.
  [[nodiscard]] constexpr S step_v() const noexcept { return (inner_slope - outer_slope) * knee_v; }

  // Positive slopes (so K_p is monotone) and a positive knee.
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

// K_p(e) = outer·e + (inner - outer)·clamp(e, -knee, knee) (eq. 12): odd and monotone.
template <std::floating_point S>
class PiecewiseGain {
 public:
  constexpr explicit PiecewiseGain(const PiecewiseGainParams<S>& p = {}) noexcept : p_(p) {}

  [[nodiscard]] constexpr S operator()(S error_v) const noexcept {
    const S inner = error_v > p_.knee_v ? p_.knee_v : (error_v < -p_.knee_v ? -p_.knee_v : error_v);
    return p_.outer_slope * error_v + (p_.inner_slope - p_.outer_slope) * inner;
  }

  // The local slope k_p(e) of eq. 12 (the inner one at the knee itself).
  [[nodiscard]] constexpr S slope(S error_v) const noexcept {
    const S magnitude = error_v < S(0) ? -error_v : error_v;
    return magnitude > p_.knee_v ? p_.outer_slope : p_.inner_slope;
  }

  [[nodiscard]] constexpr const PiecewiseGainParams<S>& params() const noexcept { return p_; }

 private:
  PiecewiseGainParams<S> p_;
};

}  // namespace ehvalve
