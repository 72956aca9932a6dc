// Design for margins (docs/MODEL.md §4.3): design_for_margins() picks the fastest ω_n whose
// sampled linear loop keeps GM ≥ 6 dB and PM ≥ 35° inside and beyond the lap, so that another
// valve gets its gains without hand tuning. Host-side design maths (libm, Eigen fixed-size).
#pragma once
#include <concepts>

#include <ehvalve/design/controller_params.hpp>
#include <ehvalve/design/digital_gains.hpp>
#include <ehvalve/design/digital_response.hpp>
#include <ehvalve/design/linear_valve.hpp>
#include <ehvalve/design/loop_check.hpp>
#include <ehvalve/plant/valve_params.hpp>
#include <ehvalve/status.hpp>

namespace ehvalve {

// The margins a design must keep on the full sampled linear loop, both inside the lap and beyond
// it (the flow stiffness added): docs/MODEL.md §3's criteria for the analogue loop, kept for the
// digital.
template <std::floating_point S>
struct MarginTarget {
  S gain_margin_db = S(6);
  S phase_margin_deg = S(35);
};

// The fastest target (ω_n from 20 Hz up in 1 % steps, the shape of `shape`) whose loop keeps the
// margins inside and beyond the lap: gains without hand tuning for another valve. The result's
// validation is `unstable` when no ω_n ≥ 20 Hz keeps them.
template <std::floating_point S>
[[nodiscard]] DigitalGainTarget<S> design_for_margins(const ValveParams<S>& design_valve,
                                                      const DigitalGainTarget<S>& shape = {},
                                                      const MarginTarget<S>& margins = {},
                                                      Validation* verdict = nullptr) {
  const ValveParams<S> valve = drive_view(design_valve);
  DigitalGainTarget<S> best = shape;
  bool found = false;
  const auto inside = linearise(valve, FlowRegion::inside_lap);
  const auto beyond = linearise(valve, FlowRegion::beyond_lap);
  for (S fn = S(20); fn < S(0.1) / valve.tick_s; fn *= S(1.01)) {
    DigitalGainTarget<S> t = shape;
    t.natural_frequency_hz = fn;
    const auto g = design_digital_gains(inside, t);
    if (!g.validation) continue;
    const auto p = digital_controller_params(valve, g);
    bool ok = true;
    for (const auto* v : {&inside, &beyond}) {
      const auto c = check_digital_loop(*v, p, ProportionalSlope::outer);
      ok = ok && c.stable() && c.gain_margin_db >= margins.gain_margin_db &&
           c.phase_margin_deg >= margins.phase_margin_deg;
    }
    if (!ok) {
      if (found) break;  // the margins shrink as ω_n grows: the last good one is the answer
      continue;
    }
    best = t;
    found = true;
  }
  if (verdict) *verdict = found ? Validation{} : reject(Status::unstable, "natural_frequency_hz");
  return best;
}

}  // namespace ehvalve
