// The default digital position controller (docs/MODEL.md §4.3, §4.4): make_digital_controller
// designs it for a valve. The entry point of the gain design, whose parts it includes:
//   design/digital_gains.hpp      b and the eq. 31 gains by pole placement (method there), or by
//                                 emulation of the analogue gains;
//   design/controller_params.hpp  a controller's parameters from a valve and gains: the drive's
//                                 view of the valve, the low-noise predictor, the dither, the
//                                 friction and flow-force feedforward;
//   design/loop_check.hpp         the full sampled linear loop: stability and margins;
//   design/feedforward_fit.hpp    its reference response and the fitted reference feedforward;
//   design/margin_design.hpp      the fastest ω_n that keeps the margins (design_for_margins).
// Host-side design maths (libm, Eigen fixed-size).
#pragma once
#include <concepts>

#include <ehvalve/design/controller_params.hpp>
#include <ehvalve/design/digital_gains.hpp>
#include <ehvalve/design/feedforward_fit.hpp>
#include <ehvalve/design/linear_valve.hpp>
#include <ehvalve/design/loop_check.hpp>
#include <ehvalve/design/margin_design.hpp>
#include <ehvalve/plant/valve_params.hpp>

namespace ehvalve {

// THE DEFAULT DIGITAL CONTROLLER for a valve: gains by pole placement on its linearisation inside
// the lap (the flow stiffness is fed forward, the rest left to the integral) with the default
// target (ω_n = 43.4 Hz for the nominal valve; call design_for_margins() for another valve), the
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
  // (docs/MODEL.md §9 has the figures of both). A failed fit leaves the model inverse's gains
  // (they are the fit's starting point anyway).
  if (target.feedforward == ReferenceFeedforward::fitted) {
    FeedforwardFitBand<S> band;
    band.max_frequency_hz = S(55);
    (void)fit_reference_feedforward(inside, p, band);
  }
  return p;
}

template <class Controller = void, std::floating_point S>
[[nodiscard]] DesignedController<Controller, S> make_digital_controller(
    const ValveParams<S>& valve, const DigitalGainTarget<S>& target = {}) noexcept {
  return DesignedController<Controller, S>(
      make_digital_controller_params<Controller>(valve, target));
}

}  // namespace ehvalve
