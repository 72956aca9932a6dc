// The breakpoints shared by both nonlinear proportional gains: the analogue K_p(·) (eq. 12,
// piecewise_gain.hpp) and the digital K_dp(·) (eq. 31, smooth_gain.hpp), an odd gain with a steep
// inner slope around zero and an outer slope beyond a knee. Firmware header: no libm, no heap.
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

// The knee at which the steep part has supplied exactly the dead band's half width (SPEC §3):
// (inner - outer)·V_knee = R·w/2, so V_knee = R·w / (2·(inner - outer)), V.
template <std::floating_point S>
[[nodiscard]] constexpr S dead_band_knee_v(S inner_slope, S outer_slope, S resistance_ohm,
                                           S dead_band_width_a) noexcept {
  return resistance_ohm * dead_band_width_a / (S(2) * (inner_slope - outer_slope));
}

}  // namespace ehvalve
