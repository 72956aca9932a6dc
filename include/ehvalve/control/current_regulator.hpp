// The inner loop as a firmware block: a digital coil-current regulator at the PWM rate, designed
// from the drive's own coil values R̂, L̂ (datasheet or identified, never the simulated coil's),
// with voltage saturation and explicit anti-windup. Firmware header: no libm, no heap.
#pragma once
#include <array>
#include <concepts>

#include <ehvalve/field_range.hpp>
#include <ehvalve/numeric.hpp>
#include <ehvalve/status.hpp>

namespace ehvalve {

namespace detail {
// Power series for the constexpr design (|x| <= 1 here, validated): 20 terms are exact in double.
template <std::floating_point S>
[[nodiscard]] constexpr S series_exp(S x) noexcept {
  S term = S(1), sum = S(1);
  for (int n = 1; n < 20; ++n) {
    term *= x / static_cast<S>(n);
    sum += term;
  }
  return sum;
}
// cos and sin of |x| <= 1 together.
template <std::floating_point S>
constexpr void series_cos_sin(S x, S& c, S& s) noexcept {
  S term = S(1);
  c = S(1);
  s = S(0);
  for (int n = 1; n < 24; ++n) {
    term *= x / static_cast<S>(n);
    switch (n % 4) {
      case 1:
        s += term;
        break;
      case 2:
        c -= term;
        break;
      case 3:
        s -= term;
        break;
      default:
        c += term;
        break;
    }
  }
}
// Newton's square root of v >= 0.
template <std::floating_point S>
[[nodiscard]] constexpr S newton_sqrt(S v) noexcept {
  if (!(v > S(0))) return S(0);
  S r = v > S(1) ? v : S(1);
  for (int n = 0; n < 80; ++n) {
    const S next = S(0.5) * (r + v / r);
    if (!(next < r)) break;
    r = next;
  }
  return r;
}
}  // namespace detail

// The regulator's law; both are designed from R̂, L̂ for the same closed-loop bandwidth.
enum class CurrentRegulatorLaw : unsigned char {
  pi,  // PI whose zero cancels the electrical pole: K_p = L̂·ω_c, K_i = R̂·ω_c (discretised)
  embedded_model,  // u = R̂·i_ref + K_p·e + d̂, d̂ the voltage the nominal coil model misses
};

// The drive's settings. Defaults: the nominal 24 V proportional solenoid (3.5 Ω at 20 °C, 20 mH)
// on a 20 kHz bridge, 1 kHz of closed-loop bandwidth (the paper's inner loop).
template <std::floating_point S>
struct CurrentRegulatorParams {
  S resistance_ohm = S(3.5);     // R̂, the datasheet value at 20 °C (the hot coil is ~25 % more)
  S inductance_h = S(20e-3);     // L̂
  S supply_v = S(24);            // U_s as the drive measures it: the output is clamped to ±U_s
  S pwm_frequency_hz = S(20e3);  // the regulator runs once per PWM period
  S bandwidth_hz = S(1000);      // the closed loop's -3 dB frequency for the nominal coil
  S max_current_a = S(3);        // the reference is clamped to [0, I_max]
  // The control law (see CurrentRegulator): embedded_model (R̂·i_ref feedforward, proportional
  // feedback, a disturbance-voltage estimate from the nominal coil model) or the classic pi.
  CurrentRegulatorLaw law = CurrentRegulatorLaw::embedded_model;
  // embedded_model: the disturbance estimate's bandwidth, Hz (d̂ converges as (1 - ℓ)^k,
  // ℓ = 1 - e^{-2π·f_d·T}): it removes the R̂ error, the sense offset's voltage and most of the
  // back-EMF below f_d; higher passes more sense noise into d̂ (≈ √ℓ/b volts RMS per ampere RMS:
  // 0.1 V for 1 mA at 200 Hz).
  S disturbance_bandwidth_hz = S(200);
  // φ̂ for the optional back-EMF feedforward φ̂·v of step()'s velocity input, V/(m/s); 0: off.
  S back_emf_v_per_m_per_s = S(0);
  // The bridge can drive -U_s (fast decay); false: freewheeling only, the output stays >= 0.
  bool fast_decay = true;

  [[nodiscard]] constexpr S period_s() const noexcept { return S(1) / pwm_frequency_hz; }

  // Each field's admissible interval (the bandwidth's and the disturbance bandwidth's upper ends
  // are other fields), checked in this order by validate().
  [[nodiscard]] constexpr std::array<FieldRange<S>, 8> ranges() const noexcept {
    return {{
        {"resistance_ohm", resistance_ohm, S(0), S(1e3), true, true},
        {"inductance_h", inductance_h, S(0), S(10), true, true},
        {"supply_v", supply_v, S(0), S(1e4), true, true},
        {"pwm_frequency_hz", pwm_frequency_hz, S(100), S(1e6)},
        {"bandwidth_hz", bandwidth_hz, S(0), pwm_frequency_hz / S(10), true},
        {"max_current_a", max_current_a, S(0), S(1e3), true, true},
        {"disturbance_bandwidth_hz", disturbance_bandwidth_hz, S(0), bandwidth_hz},
        {"back_emf_v_per_m_per_s", back_emf_v_per_m_per_s, S(0), S(1e4), false, true},
    }};
  }

  // Names the first bad field: ranges() in order, then T·R̂/L̂ <= 1 (the design's series) and
  // the law.
  [[nodiscard]] constexpr Validation validate() const noexcept {
    if (const Validation v = check_ranges(ranges()); !v) return v;
    if (!(resistance_ohm <= inductance_h * pwm_frequency_hz))
      return reject(Status::out_of_range, "resistance_ohm");
    if (law != CurrentRegulatorLaw::pi && law != CurrentRegulatorLaw::embedded_model)
      return reject(Status::out_of_range, "law");
    return {};
  }
};

// The regulator's gains and the discrete model they come from, per PWM period T:
//   coil, zero-order hold, one period of computation delay: i[k+1] = a·i[k] + b·u[k-1],
//   a = e^{-T·R̂/L̂}, b = (1 - a)/R̂;
//   pi: K_p = g/b, K_I = g·R̂ (the PI zero cancels the pole a exactly: the continuous
//     K_p = L̂·ω_c, K_i = R̂·ω_c with ω_c ≈ g/T), closed loop g/(z² - z + g);
//   embedded_model: K_p = g/b (with R̂·i_ref the proportional loop is exact at DC on the model),
//     closed loop (1 - a + g)/(z² - a·z + g) on the nominal coil, whatever d̂ does (it sees only
//     model error); the estimator gain ℓ = 1 - e^{-2π·f_d·T};
//   g is solved so that |closed loop| = 1/√2 at the stated bandwidth (the delay included).
template <std::floating_point S>
struct CurrentRegulatorDesign {
  S period_s{};
  S pole{};                  // a
  S input_gain_a_per_v{};    // b
  S loop_gain{};             // g: z² - α·z + g is the closed loop's denominator
  S denominator_linear{};    // α: 1 without feedforward, a with it
  S proportional_v_per_a{};  // K_p
  S integral_v_per_a{};      // pi: K_I, added to the integrator per period per ampere of error
  S feedforward_ohm{};       // embedded_model: R̂; pi: 0
  S estimator_gain{};  // embedded_model: ℓ, the share of the inferred d error taken per period
  S resistance_ohm{};  // R̂
};

template <std::floating_point S>
[[nodiscard]] constexpr CurrentRegulatorDesign<S> design_current_regulator(
    const CurrentRegulatorParams<S>& p) noexcept {
  CurrentRegulatorDesign<S> d{};
  d.period_s = p.period_s();
  d.pole = detail::series_exp(-d.period_s * p.resistance_ohm / p.inductance_h);
  d.input_gain_a_per_v = (S(1) - d.pole) / p.resistance_ohm;
  const bool model = p.law == CurrentRegulatorLaw::embedded_model;
  d.resistance_ohm = p.resistance_ohm;
  d.denominator_linear = model ? d.pole : S(1);
  // z = e^{jθ} at the bandwidth: z² - α·z = p + jq; (p + g)² + q² = 2·(c + g)² with c = 1 - α.
  const S theta = S(6.283185307179586) * p.bandwidth_hz * d.period_s;
  S c1{}, s1{};
  detail::series_cos_sin(theta, c1, s1);
  const S c2 = c1 * c1 - s1 * s1, s2 = S(2) * s1 * c1;
  const S alpha = d.denominator_linear;
  const S pr = c2 - alpha * c1, qi = s2 - alpha * s1, c = S(1) - alpha;
  const S half_linear = pr - S(2) * c;
  d.loop_gain = half_linear +
                detail::newton_sqrt(half_linear * half_linear - S(2) * c * c + pr * pr + qi * qi);
  d.proportional_v_per_a = d.loop_gain / d.input_gain_a_per_v;
  d.integral_v_per_a = model ? S(0) : d.loop_gain * p.resistance_ohm;
  d.feedforward_ohm = model ? p.resistance_ohm : S(0);
  d.estimator_gain = model ? S(1) - detail::series_exp(-S(6.283185307179586) *
                                                       p.disturbance_bandwidth_hz * d.period_s)
                           : S(0);
  return d;
}

// The small-signal model of the whole inner loop as the position loop sees it (for the gain
// design's linear model): I(s)/I_ref(s) ≈ e^{-s·D}/(1 + s·τ_c), I_ref the tick-held reference.
// From the closed loop k/(z² - α·z + g), k = 1 - α + g, at the PWM samples, which lead the
// tick-held reference by T/2: matching 1 + m1·s + m2·s² gives τ_c + D = m1 = T·((2 - α)/k - 1/2),
// τ_c·D + D²/2 = m2 = T²·(1/k + 1/8). The nominal τ_c and D: docs/MODEL.md §2.1.
template <std::floating_point S>
struct InnerLoopModel {
  S time_constant_s{};  // τ_c
  S delay_s{};          // D: the computation delay and the PWM hold, seen as a pure delay
};

template <std::floating_point S>
[[nodiscard]] constexpr InnerLoopModel<S> inner_loop_model(
    const CurrentRegulatorDesign<S>& d) noexcept {
  const S T = d.period_s, alpha = d.denominator_linear;
  const S k = S(1) - alpha + d.loop_gain;
  const S m1 = T * ((S(2) - alpha) / k - S(0.5));
  const S m2 = T * T * (S(1) / k + S(0.125));
  const S root = detail::newton_sqrt(m1 * m1 - S(2) * m2);
  return InnerLoopModel<S>{root, m1 - root};
}

template <std::floating_point S>
[[nodiscard]] constexpr InnerLoopModel<S> inner_loop_model(
    const CurrentRegulatorParams<S>& p) noexcept {
  return inner_loop_model(design_current_regulator(p));
}

// The tick, once per PWM period with the current sampled at its start; the voltage it returns is
// applied (as the period's mean bridge voltage) over the NEXT period: one period of computation
// delay, which the design includes. With e = clamp(i_ref, 0, I_max) - i_meas:
//   embedded_model: u* = R̂·i_ref + K_p·e + d̂ + φ̂·v, where the nominal coil model predicts this
//     period's measurement from the last one and the voltage actually applied since,
//     î = a·i_meas⁻ + b·(u⁻⁻ - d̂ - φ̂·(v + v⁻)/2), and d̂⁺ = clamp(d̂ - ℓ·(i_meas - î)/b, -U_s, U_s)
//     (d̂ is the voltage the model misses: R error·I, sense offset·R̂, back-EMF beyond φ̂·v).
//     Anti-windup by construction: d̂ sees the clamped voltage the bridge applied, so a saturation
//     is no model error and cannot wind it up.
//   pi: u* = K_p·e + x + φ̂·v; anti-windup by conditional integration:
//     x⁺ = clamp(x + K_I·e, -U_s, U_s), except that x is held while u* is beyond a limit and e
//     pushes further beyond it (the clamp releases as soon as the error turns).
//   Both: u = clamp(u*, u_min, U_s), u_min = -U_s (fast decay) or 0 (freewheeling).
// A non-finite measurement is replaced by the model's prediction î, a non-finite velocity by 0:
// the output stays bounded and NaN never enters the state.
template <std::floating_point S>
class CurrentRegulator {
 public:
  explicit constexpr CurrentRegulator(const CurrentRegulatorParams<S>& params = {}) noexcept
      : validation_(params.validate()),
        params_(validation_.ok() ? params : CurrentRegulatorParams<S>{}),
        design_(design_current_regulator(params_)),
        low_v_(params_.fast_decay ? -params_.supply_v : S(0)),
        estimator_scale_v_per_a_(design_.estimator_gain / design_.input_gain_a_per_v) {}

  [[nodiscard]] constexpr Validation validation() const noexcept { return validation_; }
  [[nodiscard]] constexpr const CurrentRegulatorParams<S>& params() const noexcept {
    return params_;
  }
  [[nodiscard]] constexpr const CurrentRegulatorDesign<S>& design() const noexcept {
    return design_;
  }

  // One PWM period: reference and measured current in A, velocity estimate in m/s (used only
  // with back_emf_v_per_m_per_s > 0); returns the bridge voltage for the next period, V.
  constexpr S step(S reference_a, S measured_a, S velocity_m_per_s = S(0)) noexcept {
    const S reference = clamp_or_low(reference_a, S(0), params_.max_current_a);
    const S velocity = is_finite(velocity_m_per_s) ? velocity_m_per_s : S(0);
    const S back_emf_v = params_.back_emf_v_per_m_per_s * velocity;
    // The model's back-EMF over the last period: the mean of the estimates at its two ends.
    const S predicted = design_.pole * previous_measured_a_ +
                        design_.input_gain_a_per_v * (applied_v_ - disturbance_v_ -
                                                      S(0.5) * (back_emf_v + previous_back_emf_v_));
    const S measured = is_finite(measured_a) ? measured_a : predicted;
    if (params_.law == CurrentRegulatorLaw::embedded_model)
      disturbance_v_ =
          clamp_or_low(disturbance_v_ - estimator_scale_v_per_a_ * (measured - predicted),
                       -params_.supply_v, params_.supply_v);
    const S error = reference - measured;
    const S unclamped = design_.feedforward_ohm * reference + design_.proportional_v_per_a * error +
                        integrator_v_ + disturbance_v_ + back_emf_v;
    S out = unclamped;
    const bool high = !(unclamped <= params_.supply_v), low = !(unclamped >= low_v_);
    if (high) out = params_.supply_v;
    if (low) out = low_v_;  // also a NaN from an overflowing sum
    saturated_ = high || low;
    const bool winding = (high && error > S(0)) || (low && error < S(0));
    if (!winding && params_.law == CurrentRegulatorLaw::pi)
      integrator_v_ = clamp_or_low(integrator_v_ + design_.integral_v_per_a * error,
                                   -params_.supply_v, params_.supply_v);
    previous_measured_a_ =
        clamp_or_low(measured, -params_.max_current_a, S(2) * params_.max_current_a);
    applied_v_ = voltage_v_;  // the last output is what the bridge applies from now on
    previous_back_emf_v_ = back_emf_v;
    voltage_v_ = out;
    return out;
  }

  // Powered off: no integral, no output.
  constexpr void reset() noexcept { reset(S(0), S(0)); }
  // Steady state holding `current_a` with the voltage `voltage_v` (R·I at rest, as the regulator
  // would settle): the next step with i_meas = i_ref = current_a returns voltage_v.
  constexpr void reset(S current_a, S voltage_v) noexcept {
    const S reference = clamp_or_low(current_a, S(0), params_.max_current_a);
    const S voltage = clamp_or_low(voltage_v, low_v_, params_.supply_v);
    const S held = clamp_or_low(voltage - design_.feedforward_ohm * reference, -params_.supply_v,
                                params_.supply_v);
    const bool model = params_.law == CurrentRegulatorLaw::embedded_model;
    integrator_v_ = model ? S(0) : held;
    disturbance_v_ = model ? held : S(0);
    previous_measured_a_ = reference;
    previous_back_emf_v_ = S(0);
    applied_v_ = voltage;
    voltage_v_ = voltage;
    saturated_ = false;
  }
  // Steady state at `current_a` on the nominal coil (voltage R̂·I).
  constexpr void reset(S current_a) noexcept {
    reset(current_a, params_.resistance_ohm * current_a);
  }

  [[nodiscard]] constexpr S voltage_v() const noexcept { return voltage_v_; }
  // pi: the integral x; embedded_model: 0.
  [[nodiscard]] constexpr S integrator_v() const noexcept { return integrator_v_; }
  // embedded_model: the disturbance-voltage estimate d̂ (R error·I, offset, back-EMF); pi: 0.
  [[nodiscard]] constexpr S disturbance_v() const noexcept { return disturbance_v_; }
  // Whether the last step's output was clamped to a supply limit.
  [[nodiscard]] constexpr bool saturated() const noexcept { return saturated_; }

 private:
  Validation validation_;
  CurrentRegulatorParams<S> params_;
  CurrentRegulatorDesign<S> design_;
  S low_v_;
  S estimator_scale_v_per_a_;  // ℓ/b
  S integrator_v_ = S(0);
  S disturbance_v_ = S(0);
  S previous_measured_a_ = S(0);
  S previous_back_emf_v_ = S(0);  // φ̂·v at the last step
  S applied_v_ = S(0);            // the output of two steps ago: applied over the last period
  S voltage_v_ = S(0);
  bool saturated_ = false;
};

// What a plant needs of a regulator (so a firmware build can substitute its noinline tick).
template <class R, class S>
concept CurrentRegulatorBlock = std::floating_point<S> && requires(R r, const R cr, S x) {
  { r.step(x, x, x) } -> std::convertible_to<S>;
  r.reset(x, x);
  { cr.saturated() } -> std::convertible_to<bool>;
};

}  // namespace ehvalve
