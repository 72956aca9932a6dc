// Design maths of the analogue PIDD² and its Tustin conversion (docs/MODEL.md §3, §4.4, Fig. 6):
// the feedback transfer functions K(s), K(z) from the measured position (volts) to I_ref, the loop
// margins with the linearised valve, the Tustin loop's closed-loop poles with the sampled valve,
// and the current noise that the sensor noise causes. Host-side (std::complex, fixed-capacity
// Eigen).
//
// The time constants the paper omits (AnalogPidd2Params defaults), chosen by a numerical search
// that maximised the margins and then lowered the noise, then rounded: τ_i = 20 ms,
// τ_d = τ_d1 = τ_d2 = τ_m = 50 µs (3.2 kHz), τ_z1 = 0.75 ms, τ_z2 = 2.65 ms, for PM ≥ 35° and
// GM ≥ 6 dB with the nominal valve at the outer slope k_p = 4 (docs/MODEL.md §3 gives the margins,
// the Tustin loop's and the current noise these functions compute). Near the 50 Hz resonance the
// phase crosses -180° with |L| > 1 (conditionally stable), so the gain margin is the smaller of
// the down- and up-side ones. The Tustin loop with the sampled valve has less gain margin: the
// hold and the tick mean add a tick of delay. The sensor noise's current lies nearly all above
// the crossover, where the loop cannot act; the derivative filters set it.
// tests/test_analog_design.cpp holds the margins to their requirements.
#pragma once
#include <algorithm>
#include <cmath>
#include <complex>
#include <concepts>
#include <cstddef>
#include <numbers>

#include <Eigen/Core>
#include <Eigen/LU>

#include <ehvalve/baseline/analog_pidd2.hpp>
#include <ehvalve/baseline/tustin_pidd2.hpp>
#include <ehvalve/design/linear_valve.hpp>
#include <ehvalve/design/small_matrix.hpp>

namespace ehvalve {

namespace detail {
// [k_p + K_i·K_m/(s·τ_i·(1 + s·τ_m)) + K_d·K_m·s·τ_z1·(1 + s·τ_z2)/((1 + s·τ_d)(1 + s·τ_d1)
// (1 + s·τ_d2)(1 + s·τ_m))] / R: -dI_ref/dV_m of docs/MODEL.md §3 at the complex frequency s, A/V.
template <std::floating_point S>
std::complex<S> pidd2_feedback(const AnalogPidd2Params<S>& p, std::complex<S> s, S slope) {
  const S one = S(1);
  const std::complex<S> m = p.measurement_gain / (one + s * p.measurement_lag_s);
  const std::complex<S> d = s * p.derivative_lead1_s * (one + s * p.derivative_lead2_s) /
                            ((one + s * p.derivative_lag_s) * (one + s * p.derivative_lag1_s) *
                             (one + s * p.derivative_lag2_s));
  return (slope + p.integral_gain / (s * p.integral_time_s) * m + p.derivative_gain * d * m) /
         p.resistance_ohm;
}
}  // namespace detail

// The analogue feedback K(s) = -dI_ref/dV_m at s = j2πf, A/V, with K_p linearised at
// proportional_slope (the minus sign makes I_ref = -K·V_m a negative feedback).
template <std::floating_point S>
[[nodiscard]] std::complex<S> analog_feedback_response(const AnalogPidd2Params<S>& p,
                                                       S frequency_hz, S proportional_slope) {
  return detail::pidd2_feedback(
      p, std::complex<S>(S(0), S(2) * std::numbers::pi_v<S> * frequency_hz), proportional_slope);
}
// ... at the outer slope (docs/MODEL.md §4.4's default).
template <std::floating_point S>
[[nodiscard]] std::complex<S> analog_feedback_response(const AnalogPidd2Params<S>& p,
                                                       S frequency_hz) {
  return analog_feedback_response(p, frequency_hz, p.proportional.outer_slope);
}

// The Tustin feedback K(z) = K(s) at s = (z - 1)/(α·(z + 1)), z = e^{j2πfT}, A/V: exactly the
// linear response of TustinPidd2.
template <std::floating_point S>
[[nodiscard]] std::complex<S> tustin_feedback_response(const TustinPidd2Params<S>& p,
                                                       S frequency_hz, S proportional_slope) {
  const std::complex<S> z =
      std::polar(S(1), S(2) * std::numbers::pi_v<S> * frequency_hz * p.tick_s);
  return detail::pidd2_feedback(p.analog, (z - S(1)) / (p.tustin_step_s() * (z + S(1))),
                                proportional_slope);
}
template <std::floating_point S>
[[nodiscard]] std::complex<S> tustin_feedback_response(const TustinPidd2Params<S>& p,
                                                       S frequency_hz) {
  return tustin_feedback_response(p, frequency_hz, p.analog.proportional.outer_slope);
}

// Stability margins of a loop L(f) (negative feedback). phase margin: the smallest 180° + ∠L over
// the gain crossovers |L| = 1; gain margin: the smallest |20·log10|L|| over the crossings of
// ∠L = -180° (mod 360°), so a conditionally stable loop reports its down-side margin too.
template <std::floating_point S>
struct LoopMargins {
  S phase_margin_deg = S(0);
  S crossover_hz = S(0);  // the crossover of the smallest phase margin
  S gain_margin_db = S(0);
  S phase_crossover_hz = S(0);  // the -180° crossing of the smallest gain margin
  std::size_t gain_crossovers = 0;
  std::size_t phase_crossovers = 0;
};

// Margins of `loop` (f -> complex L) on a log grid of `points` from f_low to f_high, crossings
// interpolated linearly in log f; the phase is unwrapped from f_low.
template <std::floating_point S, class Loop>
[[nodiscard]] LoopMargins<S> loop_margins(Loop&& loop, S f_low, S f_high,
                                          std::size_t points = 20000) {
  LoopMargins<S> out;
  out.phase_margin_deg = S(360);
  out.gain_margin_db = S(1e9);
  const S ratio = std::log(f_high / f_low) / static_cast<S>(points - 1);
  const S deg = S(180) / std::numbers::pi_v<S>;
  S f0 = f_low, mag0 = S(0), ph0 = S(0);
  for (std::size_t n = 0; n < points; ++n) {
    const S f = f_low * std::exp(ratio * static_cast<S>(n));
    const std::complex<S> l = loop(f);
    const S mag = S(20) * std::log10(std::abs(l));
    S ph = std::arg(l) * deg;
    if (n > 0) {
      while (ph - ph0 > S(180)) ph -= S(360);
      while (ph - ph0 < S(-180)) ph += S(360);
      if ((mag0 > S(0)) != (mag > S(0))) {
        const S t = mag0 / (mag0 - mag);
        const S pm = S(180) + ph0 + t * (ph - ph0);
        const S margin = pm - S(360) * std::floor((pm + S(180)) / S(360));  // to (-180, 180]
        ++out.gain_crossovers;
        if (margin < out.phase_margin_deg) {
          out.phase_margin_deg = margin;
          out.crossover_hz = f0 * std::pow(f / f0, t);
        }
      }
      const auto k0 = static_cast<long>(std::floor((ph0 + S(180)) / S(360)));
      const auto k1 = static_cast<long>(std::floor((ph + S(180)) / S(360)));
      if (k0 != k1) {  // crossed -180° + 360°·k
        const S target = S(360) * static_cast<S>(std::max(k0, k1)) - S(180);
        const S t = (target - ph0) / (ph - ph0);
        const S gm = std::abs(mag0 + t * (mag - mag0));
        ++out.phase_crossovers;
        if (gm < out.gain_margin_db) {
          out.gain_margin_db = gm;
          out.phase_crossover_hz = f0 * std::pow(f / f0, t);
        }
      }
    }
    f0 = f;
    mag0 = mag;
    ph0 = ph;
  }
  return out;
}

// The analogue loop L = K(s)·P(s), P the linear valve from I_ref to the sensor voltage.
template <std::floating_point S>
[[nodiscard]] LoopMargins<S> analog_loop_margins(const AnalogPidd2Params<S>& p,
                                                 const LinearValve<S>& valve,
                                                 S proportional_slope) {
  return loop_margins<S>(
      [&](S f) {
        return analog_feedback_response(p, f, proportional_slope) *
               current_to_sensor_voltage(valve, f);
      },
      S(0.1), S(1e5));
}

// The Tustin loop L = K(z)·P(z), P the exactly sampled valve (ZOH current, tick-mean measurement),
// up to the Nyquist frequency.
template <std::floating_point S>
[[nodiscard]] LoopMargins<S> tustin_loop_margins(const TustinPidd2Params<S>& p,
                                                 const LinearValve<S>& valve,
                                                 S proportional_slope) {
  const SampledValve<S> plant = sample(valve);
  return loop_margins<S>(
      [&](S f) {
        return tustin_feedback_response(p, f, proportional_slope) *
               sampled_response(plant, f, valve.tick_s);
      },
      S(0.1), S(0.4999) / valve.tick_s);
}

// Eigenvalues of the linearised Tustin loop with the sampled valve: the controller in the form
// w_k = P·w_{k-1} + (P + I)·Q·u_{k-1}, y_k = C·w_k + (C·Q + D)·u_k (w = x - Q·u), only its V_m
// input, I_ref = y_c/R + I_0 unclamped, and the valve's I_ref(k) -> y(k). No heap.
template <std::floating_point S>
[[nodiscard]] DesignVector<std::complex<S>> tustin_closed_loop_poles(const TustinPidd2Params<S>& p,
                                                                     const LinearValve<S>& valve,
                                                                     S proportional_slope) {
  static_assert(SampledValve<S>::max_states + 5 <= design_capacity);
  using Matrix = DesignMatrix<S>;
  const SampledValve<S> plant = sample(valve);
  const Pidd2StateSpace<S> m = pidd2_state_space(p.analog);
  const S alpha = p.tustin_step_s();
  const Eigen::Matrix<S, 5, 5> I = Eigen::Matrix<S, 5, 5>::Identity();
  const Eigen::Matrix<S, 5, 5> inverse = (I - alpha * m.A).inverse();
  const Eigen::Matrix<S, 5, 5> Pc = inverse * (I + alpha * m.A);
  const Eigen::Matrix<S, 5, 1> Qc = alpha * inverse * m.B.col(1);
  const Eigen::Matrix<S, 5, 1> Bc = (Pc + I) * Qc;
  // The V_m column of the output: C·Q - k_p (K_p acts on V_r - V_m), then 1/R; I_ref = -K·y.
  const S Dc = ((m.C * Qc)(0, 0) - proportional_slope) / p.analog.resistance_ohm;
  const Eigen::Matrix<S, 1, 5> Cc = m.C / p.analog.resistance_ohm;
  const int n = plant.states();
  Matrix A = Matrix::Zero(n + 5, n + 5);
  A.topLeftCorner(n, n) = plant.A + plant.B * Dc * plant.C;
  A.topRightCorner(n, 5) = plant.B * Cc;
  A.bottomLeftCorner(5, n) = Bc * plant.C;
  A.bottomRightCorner(5, 5) = Pc;
  return eigenvalues(A).values;
}

// Which current noise to integrate: |K|²·S_v over [f_low, ∞) (the controller alone: the integral
// makes it diverge at DC), or |K/(1 + L)|²·S_v over all frequencies (what the analogue loop
// actually feeds the coil).
enum class NoisePath { controller, closed_loop };

// RMS current, A, that the sensor's white noise (one-sided density noise_density_m_per_sqrt_hz,
// input-referred, through the valve's sensor gain and low-pass) causes through the analogue K(s).
template <std::floating_point S>
[[nodiscard]] S analog_current_noise_rms(const AnalogPidd2Params<S>& p, const LinearValve<S>& valve,
                                         S noise_density_m_per_sqrt_hz, S proportional_slope,
                                         NoisePath path, S f_low = S(1)) {
  const std::size_t points = 40000;
  const S f_lo = path == NoisePath::controller ? f_low : S(1e-3);
  const S f_hi = S(1e7);
  const S ratio = std::log(f_hi / f_lo) / static_cast<S>(points - 1);
  const S density_v = noise_density_m_per_sqrt_hz * valve.sensor_gain_v_per_m;
  S sum = S(0), prev_f = S(0), prev_g = S(0);
  for (std::size_t n = 0; n < points; ++n) {
    const S f = f_lo * std::exp(ratio * static_cast<S>(n));
    const std::complex<S> k = analog_feedback_response(p, f, proportional_slope);
    const std::complex<S> s(S(0), S(2) * std::numbers::pi_v<S> * f);
    const std::complex<S> to_current =
        path == NoisePath::controller ? k : k / (S(1) + k * current_to_sensor_voltage(valve, f));
    const S g = std::norm(to_current * density_v / (S(1) + s * valve.sensor_time_constant_s));
    if (n > 0) sum += S(0.5) * (g + prev_g) * (f - prev_f);
    prev_f = f;
    prev_g = g;
  }
  return std::sqrt(sum);
}

}  // namespace ehvalve
