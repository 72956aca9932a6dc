// A deliberate dither of the current reference: a triangle wave of a whole number of ticks per
// period that keeps the solenoid's play operator (eq. 6) open, so that its output follows the
// centre of the current instead of sticking in the dead band. Firmware block: no libm, no heap,
// bounded work (one integer step and one multiplication a tick).
#pragma once
#include <concepts>

#include <ehvalve/numeric.hpp>
#include <ehvalve/status.hpp>

namespace ehvalve {

// Why a dither and why these defaults (docs/MODEL.md, "dead band"): a play of width w driven by
// c + a·tri(t) with a ≥ w/2 has its output at c ± (a - w/2), i.e. it follows the centre c; the
// excess a - w/2 lets it follow in both half-periods (no staircase at the dither's rate) and is
// seen by the spool as a ripple at f_d that the lag τ_a and the mass filter. A triangle needs
// |dI/dt| = 4·a·f_d, 2/π of a sine's peak: the coil's voltage reserve is what bounds a·f_d.
template <std::floating_point S>
struct TriangleDitherParams {
  unsigned period_ticks = 20;  // N, a multiple of 4 (20 at 10 kHz: 500 Hz)
  S amplitude_a = S(0);        // a, peak; 0 turns the dither off

  [[nodiscard]] constexpr Validation validate() const noexcept {
    if (!is_finite(amplitude_a)) return reject(Status::not_finite, "dither.amplitude_a");
    if (!(amplitude_a >= S(0) && amplitude_a <= S(10)))
      return reject(Status::out_of_range, "dither.amplitude_a");
    if (period_ticks < 4 || period_ticks > 4000 || period_ticks % 4 != 0)
      return reject(Status::out_of_range, "dither.period_ticks");
    return {};
  }
  // f_d = 1/(N·T), Hz.
  [[nodiscard]] constexpr S frequency_hz(S tick_s) const noexcept {
    return S(1) / (static_cast<S>(period_ticks) * tick_s);
  }
};

// d(k) = a·tri(k/N): 0 at k = 0 rising, +a at N/4, 0 at N/2, -a at 3N/4; exactly periodic (an
// integer phase, no accumulated rounding), zero mean over each period.
template <std::floating_point S>
class TriangleDither {
 public:
  constexpr explicit TriangleDither(const TriangleDitherParams<S>& p) noexcept
      : period_(p.period_ticks < 4 ? 4U : p.period_ticks),
        quarter_(period_ / 4),
        step_a_(S(4) * p.amplitude_a / static_cast<S>(period_)) {}

  // This tick's dither current, A; then the phase advances.
  constexpr S step() noexcept {
    const unsigned q =
        phase_ + quarter_ < period_ ? phase_ + quarter_ : phase_ + quarter_ - period_;
    const int level = q < 2 * quarter_ ? static_cast<int>(q) - static_cast<int>(quarter_)
                                       : 3 * static_cast<int>(quarter_) - static_cast<int>(q);
    phase_ = phase_ + 1 == period_ ? 0 : phase_ + 1;
    return step_a_ * static_cast<S>(level);
  }

  // Back to phase 0 (the next step() returns 0, rising).
  constexpr void reset() noexcept { phase_ = 0; }

  [[nodiscard]] constexpr unsigned phase() const noexcept { return phase_; }

 private:
  unsigned period_;
  unsigned quarter_;
  S step_a_;
  unsigned phase_ = 0;
};

}  // namespace ehvalve
