// Design for margins (docs/MODEL.md §4.3): scan_margins() finds the fastest ω_n whose sampled
// linear loop keeps GM ≥ 6 dB and PM ≥ 35° inside and beyond the lap, and the nearest where none
// does, so that another valve gets its gains without hand tuning (design_for_margins() returns
// the fastest). Host-side design maths (libm, Eigen fixed-size).
#pragma once
#include <algorithm>
#include <cmath>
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
// whether its gains are valid and the loop stable in both regions, and the smaller gain and phase
// margins of the two (not computed for invalid gains).
template <std::floating_point S>
struct DesignMargins {
  bool gains_valid = false;
  bool stable = false;
  S gain_margin_db = S(0);
  S phase_margin_deg = S(0);

  [[nodiscard]] bool keeps(const MarginTarget<S>& m) const noexcept {
    return gains_valid && stable && gain_margin_db >= m.gain_margin_db &&
           phase_margin_deg >= m.phase_margin_deg;
  }
  // The worse of GM/GM_asked and PM/PM_asked (≥ 1 where kept); -1 for invalid gains or an
  // unstable loop, and for a NaN margin.
  [[nodiscard]] S worst_margin_ratio(const MarginTarget<S>& m) const noexcept {
    const S r = std::min(gain_margin_db / m.gain_margin_db, phase_margin_deg / m.phase_margin_deg);
    return gains_valid && stable && !std::isnan(r) ? r : S(-1);
  }
};

template <std::floating_point S>
[[nodiscard]] DesignMargins<S> digital_loop_margins(const ValveParams<S>& valve,
                                                    const LinearValve<S>& inside,
                                                    const LinearValve<S>& beyond,
                                                    const DigitalGainTarget<S>& target) {
  DesignMargins<S> out;
  const auto g = design_digital_gains(inside, target);
  out.gains_valid = g.validation.ok();
  if (!out.gains_valid) return out;
  const auto p = digital_controller_params(valve, g);
  out.stable = true;
  bool first = true;
  for (const auto* v : {&inside, &beyond}) {
    const auto c = check_digital_loop(*v, p, ProportionalSlope::outer);
    out.stable = out.stable && c.stable();
    out.gain_margin_db = first ? c.gain_margin_db : std::min(out.gain_margin_db, c.gain_margin_db);
    out.phase_margin_deg =
        first ? c.phase_margin_deg : std::min(out.phase_margin_deg, c.phase_margin_deg);
    first = false;
  }
  return out;
}

// The ω_n scan of design_for_margins (from 20 Hz up in 1 % steps, the shape of `shape`), once:
// the fastest target that keeps the margins (found: whether one does), and the target with valid
// gains whose loop comes nearest them (DesignMargins::worst_margin_ratio) with its margins, for a
// valve on which none keeps them (nearest_margins.gains_valid: whether any ω_n gives valid gains).
template <std::floating_point S>
struct MarginScan {
  bool found = false;
  DigitalGainTarget<S> fastest{};
  DigitalGainTarget<S> nearest{};
  DesignMargins<S> nearest_margins{};
};

template <std::floating_point S>
[[nodiscard]] MarginScan<S> scan_margins(const ValveParams<S>& design_valve,
                                         const DigitalGainTarget<S>& shape = {},
                                         const MarginTarget<S>& margins = {}) {
  const ValveParams<S> valve = drive_view(design_valve);
  const auto inside = linearise(valve, FlowRegion::inside_lap);
  const auto beyond = linearise(valve, FlowRegion::beyond_lap);
  MarginScan<S> out;
  out.fastest = out.nearest = shape;
  for (S fn = S(20); fn < S(0.1) / valve.tick_s; fn *= S(1.01)) {
    DigitalGainTarget<S> t = shape;
    t.natural_frequency_hz = fn;
    const DesignMargins<S> m = digital_loop_margins(valve, inside, beyond, t);
    if (m.keeps(margins)) {
      out.fastest = t;
      out.found = true;
    } else if (out.found) {
      break;  // the margins shrink as ω_n grows: the last good one is the answer
    }
    if (m.gains_valid &&
        (!out.nearest_margins.gains_valid ||
         m.worst_margin_ratio(margins) > out.nearest_margins.worst_margin_ratio(margins))) {
      out.nearest = t;
      out.nearest_margins = m;
    }
    // Past the first valid gains, a loop gone unstable only gets worse faster.
    if (out.nearest_margins.gains_valid && m.gains_valid && !m.stable) break;
  }
  return out;
}

// The fastest target whose loop keeps the margins inside and beyond the lap (scan_margins):
// gains without hand tuning for another valve. The result's validation is `unstable` when no
// ω_n ≥ 20 Hz keeps them.
template <std::floating_point S>
[[nodiscard]] DigitalGainTarget<S> design_for_margins(const ValveParams<S>& design_valve,
                                                      const DigitalGainTarget<S>& shape = {},
                                                      const MarginTarget<S>& margins = {},
                                                      Validation* verdict = nullptr) {
  const MarginScan<S> scan = scan_margins(design_valve, shape, margins);
  if (verdict)
    *verdict = scan.found ? Validation{} : reject(Status::unstable, "natural_frequency_hz");
  return scan.found ? scan.fastest : shape;
}

}  // namespace ehvalve
