// The default digital position controller (docs/MODEL.md §4.3, §4.4): make_digital_controller
// designs it for a valve. The entry point of the gain design, whose parts it includes:
//   design/digital_gains.hpp      b and the eq. 31 gains by pole placement (method there), or by
//                                 emulation of the analogue gains;
//   design/controller_params.hpp  a controller's parameters from a valve and gains: the drive's
//                                 view of the valve, the low-noise predictor, the dither, the
//                                 friction and flow-force feedforward;
//   design/loop_check.hpp         the full sampled linear loop: stability and margins;
//   design/feedforward_fit.hpp    its reference response and the fitted reference feedforward;
//   design/margin_design.hpp      the fastest ω_n that keeps the margins, or the nearest
//                                 (scan_margins, design_for_margins).
// Host-side design maths (libm, Eigen fixed-size).
#pragma once
#include <cmath>
#include <concepts>
#include <cstddef>
#include <numbers>

#include <ehvalve/design/controller_params.hpp>
#include <ehvalve/design/digital_gains.hpp>
#include <ehvalve/design/digital_response.hpp>
#include <ehvalve/design/feedforward_fit.hpp>
#include <ehvalve/design/linear_valve.hpp>
#include <ehvalve/design/loop_check.hpp>
#include <ehvalve/design/margin_design.hpp>
#include <ehvalve/plant/valve_params.hpp>

namespace ehvalve {

// The default design's second stage (docs/MODEL.md §4.3, §9 have what it does to Table 3): after
// the three gains' fit, the reference filter's jerk lead fitted alone over 1-100 Hz (55-100 Hz at
// twice the weight) so that r → x, the filter in it, is a delay there, on the linear loop with the
// coil's back-EMF (back_emf_load); the lead is bounded by bound_ratio times what a sine of
// `stroke`·X_max asks at 100 Hz, so that a triangle's corner or a step sees the three gains of the
// first fit. Returns the fit (p untouched when it failed).
template <std::size_t Order, class... Blocks, std::floating_point S>
FeedforwardFit<S> fit_small_signal_lead(const ValveParams<S>& design_valve,
                                        PositionControllerParams<S, Order, Blocks...>& p,
                                        S stroke = S(0.05), S bound_ratio = S(2)) {
  const ValveParams<S> valve = drive_view(design_valve);
  FeedforwardFitBand<S> band;
  band.full_weight_max_hz = S(55);
  band.upper_weight = S(2);
  band.through_filter = true;
  band.jerk_lead = true;
  band.lead_only = true;
  auto q = p;
  const auto fit = fit_reference_feedforward(linearise(valve, FlowRegion::inside_lap), q, band,
                                             back_emf_load(valve));
  if (!fit.validation) return fit;
  const S w = S(2) * std::numbers::pi_v<S> * band.max_frequency_hz;
  const S lead =
      q.reference.jerk_lead_s < S(0) ? -q.reference.jerk_lead_s : q.reference.jerk_lead_s;
  q.reference.max_jerk_lead_m_per_s3 =
      bound_ratio * lead * stroke * valve.spool.max_position_m * w * w * w * w;
  p = q;
  return fit;
}

// THE DEFAULT DIGITAL CONTROLLER for a valve: gains by pole placement on its linearisation inside
// the lap (the flow stiffness is fed forward, the rest left to the integral) with the default
// target (ω_n = 43.4 Hz for the nominal valve; design_digital_controller_params() below checks it
// on another valve and searches where it misses the margins), the
// fitted reference feedforward, and the blocks of DigitalController<S> (a dither for the dead
// band, friction and flow-force feedforward); Controller designs another composition the same way,
// e.g. DigitalController<S, PlayInverse<S>>.
template <class Controller = void, std::floating_point S>
[[nodiscard]] typename DesignedController<Controller, S>::Params make_digital_controller_params(
    const ValveParams<S>& design_valve, const DigitalGainTarget<S>& target = {}) noexcept {
  const ValveParams<S> valve = drive_view(design_valve);
  const auto inside = linearise(valve, FlowRegion::inside_lap);
  auto p = digital_controller_params<Controller>(valve, design_digital_gains(inside, target),
                                                 coil_shaped_reference(valve));
  // The fit's band is 1-55 Hz, not the whole small-signal band of docs/MODEL.md §5: the first
  // harmonics of a 10 Hz triangle (10, 30, 50 Hz) carry its residual, and a fit up to 100 Hz
  // trades flatness there for flatness at 70-100 Hz, so that the loop rings after each corner
  // (docs/MODEL.md §9 has the figures of both). The bounded jerk lead then takes 55-100 Hz for
  // small signals. A failed fit leaves the model inverse's gains (they are the fit's starting
  // point anyway) and no lead.
  if (target.feedforward == ReferenceFeedforward::fitted) {
    FeedforwardFitBand<S> band;
    band.max_frequency_hz = S(55);
    if (fit_reference_feedforward(inside, p, band).validation)
      (void)fit_small_signal_lead(valve, p);
  }
  return p;
}

template <class Controller = void, std::floating_point S>
[[nodiscard]] DesignedController<Controller, S> make_digital_controller(
    const ValveParams<S>& valve, const DigitalGainTarget<S>& target = {}) noexcept {
  return DesignedController<Controller, S>(
      make_digital_controller_params<Controller>(valve, target));
}

// What a valve must allow before a design for it means anything: a regulator whose supply drives
// more than the bias current through R̂ (U_s > R̂·I_0), else the coil cannot hold the spool at
// its centre and the coil-shaped reference has no voltage to shape. Names the valve's field.
template <std::floating_point S>
[[nodiscard]] constexpr Validation design_valve_validation(const ValveParams<S>& valve) noexcept {
  if (!(valve.regulator.supply_v > valve.regulator.resistance_ohm * valve.spool.bias_current_a))
    return reject(Status::out_of_range, "regulator.supply_v");
  return {};
}

// How design_digital_controller_params went: `validation` is design_valve_validation's, or
// `unstable` at natural_frequency_hz when no ω_n gives valid gains and a stable sampled loop, else
// the parameters' own; the target used (its ω_n and predictor speed) and its loop's margins,
// whether they are the asked ones (MarginTarget), and the chatter the valve's LVDT noise and the
// drive's ADC step alone put on I_ref through the design (noise_to_current).
template <std::floating_point S>
struct DigitalDesignVerdict {
  Validation validation{};
  DigitalGainTarget<S> target{};
  DesignMargins<S> margins{};
  bool margins_kept = false;
  S noise_chatter_a = S(0);
};

// The chatter a coil can follow (docs/MODEL.md §2.1): I_ref less its 1 ms mean, A RMS.
template <std::floating_point S>
inline constexpr S max_noise_chatter_a = S(10e-3);

// THE DESIGN FOR A USER'S VALVE (what the tools run): make_digital_controller_params with the
// default target where its gains are valid and its loop keeps the margins on this valve, as on
// the nominal one; else the fastest ω_n that keeps them; else, on a valve where none does, the
// ω_n with valid gains whose loop comes nearest (scan_margins), which the verdict tells. Where the
// valve's LVDT noise and ADC step alone would put more than max_noise_chatter_a on I_ref, the
// predictor is slowed (DigitalGainTarget::predictor_speed) as far as the margins stay kept. The
// parameters are returned either way.
template <class Controller = void, std::floating_point S>
[[nodiscard]] typename DesignedController<Controller, S>::Params design_digital_controller_params(
    const ValveParams<S>& design_valve, DigitalDesignVerdict<S>* verdict = nullptr) {
  const ValveParams<S> valve = drive_view(design_valve);
  DigitalDesignVerdict<S> v;
  v.validation = design_valve_validation(valve);
  v.margins = digital_loop_margins(valve, linearise(valve, FlowRegion::inside_lap),
                                   linearise(valve, FlowRegion::beyond_lap), v.target);
  if (!v.margins.keeps({})) {
    const MarginScan<S> scan = scan_margins(valve, v.target);
    v.target = scan.found ? scan.fastest : scan.nearest;
    v.margins = scan.found
                    ? digital_loop_margins(valve, linearise(valve, FlowRegion::inside_lap),
                                           linearise(valve, FlowRegion::beyond_lap), v.target)
                    : scan.nearest_margins;
  }
  v.margins_kept = v.margins.keeps({});
  // A noisy LVDT or a coarse ADC: the predictor slowed in 2 % steps until the noise puts at most
  // max_noise_chatter_a on I_ref, as long as the margins stay kept (docs/MODEL.md §9).
  const auto inside = linearise(valve, FlowRegion::inside_lap);
  const auto chatter = [&](const DigitalGainTarget<S>& t) {
    return noise_to_current(digital_controller_params(valve, design_digital_gains(inside, t)),
                            valve.sensor)
        .chatter_rms_a;
  };
  v.noise_chatter_a = chatter(v.target);
  if (v.margins_kept && v.noise_chatter_a > max_noise_chatter_a<S>) {
    const auto beyond = linearise(valve, FlowRegion::beyond_lap);
    for (S k = S(0.98); k >= S(0.2); k *= S(0.98)) {
      DigitalGainTarget<S> t = v.target;
      t.predictor_speed = k;
      const DesignMargins<S> m = digital_loop_margins(valve, inside, beyond, t);
      if (!m.keeps({})) break;
      v.target = t;
      v.margins = m;
      v.noise_chatter_a = chatter(t);
      if (v.noise_chatter_a <= max_noise_chatter_a<S>) break;
    }
  }
  if (v.validation && !(v.margins.gains_valid && v.margins.stable))
    v.validation = reject(Status::unstable, "natural_frequency_hz");
  // NaN margins are no verdict (an infinite one is a loop without that crossover).
  if (v.validation &&
      (std::isnan(v.margins.gain_margin_db) || std::isnan(v.margins.phase_margin_deg)))
    v.validation = reject(Status::not_finite, "gain_margin_db");
  auto p = make_digital_controller_params<Controller>(valve, v.target);
  if (v.validation) v.validation = p.validate();
  if (verdict) *verdict = v;
  return p;
}

}  // namespace ehvalve
