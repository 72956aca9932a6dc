// The digital controller's linearised feedback transfer function K(z) (Fig. 6, SPEC §4.4): from
// the measured position in volts to the current reference, built from the predictor's responses
// V_px, V_pv, V_pa (eq. 23) and the law's gains (eq. 31). Host-side design maths.
#pragma once
#include <complex>
#include <concepts>
#include <cstddef>
#include <cstdint>

#include <ehvalve/control/position_controller.hpp>
#include <ehvalve/design/predictor_design.hpp>

namespace ehvalve {

// Where K_dp is linearised: its outer slope (SPEC §4.4's default) or its inner one at e = 0.
enum class ProportionalSlope : std::uint8_t { outer, inner };

// The slope of the law's K_dp (after the dead-band policy's reshaping), V/V.
template <std::floating_point S>
[[nodiscard]] constexpr S proportional_slope(const Pidd2Params<S>& law,
                                             ProportionalSlope at = ProportionalSlope::outer) noexcept {
  const auto kp = proportional_gain_under(law.dead_band, law.proportional,
                                          law.length_to_current_a_per_m, law.sensor_gain_v_per_m);
  return at == ProportionalSlope::outer ? kp.outer_slope : kp.inner_slope;
}

// K(z) = -dI_ref/dV_m, A/V, at z = e^(j2πfT) with δ = z - 1 (the minus sign makes the loop
// I_ref = -K·V_m a negative feedback):
//   K = (b/K_s_in)·[(k_p + K_di/δ)·V_px + K_dv·V_pv + K_da·V_pa]
// K_s_in the input stage's gain, k_p the K_dp slope (outer by default). The dead-band and
// friction compensation and the clamp are left out (a linearisation about a sliding motion).
template <std::floating_point S, std::size_t Order>
[[nodiscard]] std::complex<S> digital_feedback_response(
    const PositionControllerParams<S, Order>& p, S frequency_hz,
    ProportionalSlope at = ProportionalSlope::outer) noexcept {
  const auto v = predictor_response(p.predictor, frequency_hz, p.law.tick_s);
  const std::complex<S> delta = delta_at(frequency_hz, p.law.tick_s);
  const S kp = proportional_slope(p.law, at);
  const std::complex<S> k = (kp + p.law.integral / delta) * v.position + p.law.rate * v.rate +
                            p.law.acceleration * v.acceleration;
  return p.law.length_to_current_a_per_m / p.input.sensor_gain_v_per_m * k;
}

}  // namespace ehvalve
