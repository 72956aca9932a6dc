// The analogue controller's nonlinear proportional gain K_p(·) (eq. 12, Fig. 5): odd, monotone,
// piecewise linear, a steep inner slope up to a knee and a flatter outer slope beyond it.
// Firmware block: no libm, no heap, bounded work.
#pragma once
#include <concepts>

#include <ehvalve/control/two_slope_gain.hpp>

namespace ehvalve {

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
    const S magnitude = error_v < S(0) ? -error_v : error_v;
    return magnitude > p_.knee_v ? p_.outer_slope : p_.inner_slope;
  }

  [[nodiscard]] constexpr const TwoSlopeGainParams<S>& params() const noexcept { return p_; }

 private:
  TwoSlopeGainParams<S> p_;
};

}  // namespace ehvalve
