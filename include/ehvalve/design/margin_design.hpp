// Design for margins (docs/MODEL.md §4.3): design_for_margins() picks the fastest ω_n whose
// sampled linear loop keeps GM ≥ 6 dB and PM ≥ 35° inside and beyond the lap, so that another
// valve gets its gains without hand tuning. Host-side design maths (libm, Eigen fixed-size).
#pragma once
#include <algorithm>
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

// A target's sampled linear loop on a valve (drive_view'd, linearised inside and beyond the lap):
// whether its gains are valid, and the smaller gain and phase margins of the two regions (an
// unstable region counts as no margin at all).
template <std::floating_point S>
struct DesignMargins {
  bool gains_valid = false;
  S gain_margin_db = S(0);
  S phase_margin_deg = S(0);

  [[nodiscard]] bool keeps(const MarginTarget<S>& m) const noexcept {
    return gains_valid && gain_margin_db >= m.gain_margin_db &&
           phase_margin_deg >= m.phase_margin_deg;
  }
  // How much of the asked margins the worse of the two is (≥ 1: kept).
  [[nodiscard]] S share_of(const MarginTarget<S>& m) const noexcept {
    return std::min(gain_margin_db / m.gain_margin_db, phase_margin_deg / m.phase_margin_deg);
  }
};

template <std::floating_point S>
[[nodiscard]] DesignMargins<S> loop_margins(const ValveParams<S>& valve,
                                            const LinearValve<S>& inside,
                                            const LinearValve<S>& beyond,
                                            const DigitalGainTarget<S>& target) {
  DesignMargins<S> out;
  const auto g = design_digital_gains(inside, target);
  out.gains_valid = g.validation.ok();
  const auto p = digital_controller_params(valve, g);
  bool first = true;
  for (const auto* v : {&inside, &beyond}) {
    const auto c = check_digital_loop(*v, p, ProportionalSlope::outer);
    const S gm = c.stable() ? c.gain_margin_db : std::min(c.gain_margin_db, S(0));
    const S pm = c.stable() ? c.phase_margin_deg : std::min(c.phase_margin_deg, S(0));
    out.gain_margin_db = first ? gm : std::min(out.gain_margin_db, gm);
    out.phase_margin_deg = first ? pm : std::min(out.phase_margin_deg, pm);
    first = false;
  }
  return out;
}

template <std::floating_point S>
[[nodiscard]] bool keeps_margins(const ValveParams<S>& valve, const LinearValve<S>& inside,
                                 const LinearValve<S>& beyond, const DigitalGainTarget<S>& target,
                                 const MarginTarget<S>& margins = {}) {
  return loop_margins(valve, inside, beyond, target).keeps(margins);
}

// The target (ω_n from 20 Hz up in 1 % steps, the shape of `shape`) with valid gains whose loop
// comes nearest the margins (DesignMargins::share_of), for a valve on which none keeps them; its
// margins go to `margins_out`, whose gains_valid is false when no ω_n gives valid gains.
template <std::floating_point S>
[[nodiscard]] DigitalGainTarget<S> design_for_best_margins(
    const ValveParams<S>& design_valve, const DigitalGainTarget<S>& shape = {},
    const MarginTarget<S>& margins = {}, DesignMargins<S>* margins_out = nullptr) {
  const ValveParams<S> valve = drive_view(design_valve);
  const auto inside = linearise(valve, FlowRegion::inside_lap);
  const auto beyond = linearise(valve, FlowRegion::beyond_lap);
  DigitalGainTarget<S> best = shape;
  DesignMargins<S> best_margins;
  for (S fn = S(20); fn < S(0.1) / valve.tick_s; fn *= S(1.01)) {
    DigitalGainTarget<S> t = shape;
    t.natural_frequency_hz = fn;
    const DesignMargins<S> m = loop_margins(valve, inside, beyond, t);
    if (m.gains_valid &&
        (!best_margins.gains_valid || m.share_of(margins) > best_margins.share_of(margins))) {
      best = t;
      best_margins = m;
    }
  }
  if (margins_out) *margins_out = best_margins;
  return best;
}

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
    if (!keeps_margins(valve, inside, beyond, t, margins)) {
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
