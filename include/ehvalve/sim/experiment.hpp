// One closed-loop experiment and its metrics (docs/MODEL.md §5): the setup (plant valve, design
// valve, reference, duration, seed), the run, the figures of a run and of a frequency sweep.
// Host-side.
#pragma once
#include <algorithm>
#include <array>
#include <atomic>
#include <charconv>
#include <cmath>
#include <complex>
#include <concepts>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <system_error>
#include <thread>
#include <type_traits>
#include <vector>

#include <ehvalve/baseline/analog_design.hpp>
#include <ehvalve/baseline/analog_pidd2.hpp>
#include <ehvalve/baseline/tustin_pidd2.hpp>
#include <ehvalve/design/digital_response.hpp>
#include <ehvalve/design/gain_design.hpp>
#include <ehvalve/plant/valve.hpp>
#include <ehvalve/sim/closed_loop.hpp>
#include <ehvalve/sim/controllers.hpp>
#include <ehvalve/sim/current_metrics.hpp>
#include <ehvalve/sim/json.hpp>
#include <ehvalve/sim/metrics.hpp>
#include <ehvalve/sim/reference.hpp>

namespace ehvalve {

// ---------------------------------------------------------------------------------------------
// One experiment: the valve at static equilibrium at the hydraulic zero, then `duration_s` of
// closed loop with `reference` (plant noise seeded by `seed`).

// `valve` is the simulated plant, `design` the valve the controller is designed from (what a
// drive knows; the nominal valve by default, never the plant implicitly). The loop timing (T and
// the plant sub-steps) is the plant's: design_for_loop() copies it into the design.
template <std::floating_point S>
struct ExperimentSetup {
  ValveParams<S> valve{};
  Reference<S> reference{};
  S duration_s = S(1);
  std::uint64_t seed = 1;
  ValveParams<S> design{};

  [[nodiscard]] ValveParams<S> design_for_loop() const noexcept {
    ValveParams<S> d = design;
    d.tick_s = valve.tick_s;
    d.substeps = valve.substeps;
    return d;
  }

  [[nodiscard]] std::size_t ticks() const noexcept {
    return static_cast<std::size_t>(std::llround(duration_s / valve.tick_s));
  }
};

template <std::floating_point S, class C>
[[nodiscard]] Trace<S> run_closed_loop(C& controller, const ExperimentSetup<S>& e) {
  ValvePlant<S> plant(e.valve, e.seed);
  plant.reset_at(S(0));
  return simulate<S>(plant, controller, e.reference, e.ticks());
}

// The reference of a run: "p % stroke" of the valve (docs/MODEL.md §1), the step delayed by 10 ms
// so that its transition is inside the record (the slew rate needs the position before it).
template <std::floating_point S>
[[nodiscard]] Reference<S> run_reference(Waveform waveform, S stroke, S frequency_hz,
                                         const ValveParams<S>& valve) {
  Reference<S> r =
      Reference<S>::from_stroke(waveform, stroke, frequency_hz, valve.spool.max_position_m);
  if (waveform == Waveform::step) r.start_s = S(10e-3);
  return r;
}

template <std::floating_point S>
[[nodiscard]] Trace<S> run_experiment(ControllerKind kind, const ExperimentSetup<S>& e) {
  return with_controller(kind, e.design_for_loop(), [&](auto& c) { return run_closed_loop(c, e); });
}

// A seed from an experiment's identity (FNV-1a, mixed with the base seed). The identity leaves the
// controller out on purpose: the three controllers meet the same noise realisation.
[[nodiscard]] constexpr std::uint64_t experiment_seed(std::uint64_t base,
                                                      std::string_view identity) noexcept {
  std::uint64_t h = 14695981039346656037ULL ^ base;
  for (const char c : identity) {
    h ^= static_cast<unsigned char>(c);
    h *= 1099511628211ULL;
  }
  return h;
}

// "<p>bar": the pressure's part of a report experiment's identity and of its files' names.
[[nodiscard]] inline std::string pressure_tag(double bar) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%gbar", bar);
  return buffer;
}

// The report's noise seed of `experiment` at `pressure_bar` (identity "<p>bar <experiment>"):
// every controller, and every Monte Carlo valve, at one pressure meets the same noise.
[[nodiscard]] inline std::uint64_t report_noise_seed(std::uint64_t base, double pressure_bar,
                                                     std::string_view experiment) {
  return experiment_seed(base, pressure_tag(pressure_bar) + " " + std::string(experiment));
}

// ---------------------------------------------------------------------------------------------
// Metrics of a run (docs/MODEL.md §5), each a named optional figure: absent (null in JSON) where it
// does not apply to the reference shape. A flag (true/false) is stored as 1/0.

struct Metric {
  std::string_view key;
  std::optional<double> value;
  bool flag = false;
};
using Metrics = std::vector<Metric>;

[[nodiscard]] inline std::optional<double> find_metric(const Metrics& metrics,
                                                       std::string_view key) {
  for (const Metric& m : metrics) {
    if (m.key == key) return m.value;
  }
  return std::nullopt;
}

// The keys of a run's metrics, in the order they are written.
inline constexpr std::array<std::string_view, 15> run_metric_keys = {
    "delay_s",           "delay_at_search_bound", "residual_max_m",
    "residual_rms_m",    "residual_eq9_max_m",    "slew_rate_m_per_s",
    "transit_10_90_s",   "peak_velocity_m_per_s", "x_min_m",
    "x_max_m",           "i_ref_min_a",           "i_ref_max_a",
    "current_chatter_a", "coil_voltage_rms_v",    "voltage_saturated_share"};

// The least-squares delay is searched in [0, delay_search_max_s].
inline constexpr double delay_search_max_s = 10e-3;

// Which position the metrics are taken on: the true spool position (docs/MODEL.md §5) or the
// measured one.
enum class PositionSource : std::uint8_t { true_position, measured };

template <std::floating_point S>
struct RunAnalysis {
  Metrics metrics;
  std::vector<S>
      residual_m;  // eq. 8's eta over the delay fit's window (empty where it does not apply)
};

// Delay and residuals apply to periodic references (window after the first period); eq. 9 to the
// smooth ones (a square's r_dot is infinite); slew rate and transit to the square and the step;
// the peak |x_dot| to the true position only (the velocity is not measured).
template <std::floating_point S>
[[nodiscard]] RunAnalysis<S> analyse_run(const Trace<S>& trace, const Reference<S>& reference,
                                         S tick_s,
                                         PositionSource source = PositionSource::true_position) {
  const bool measured = source == PositionSource::measured;
  const std::span<const S> r(trace.r_m), x(measured ? trace.y_m : trace.x_m);
  const bool periodic = reference.waveform != Waveform::step;
  const bool smooth =
      reference.waveform == Waveform::triangle || reference.waveform == Waveform::sine;
  const bool jumps = reference.waveform == Waveform::square || reference.waveform == Waveform::step;
  const auto opt = [](bool applies, S v) {
    return applies ? std::optional<double>(double(v)) : std::nullopt;
  };

  RunAnalysis<S> out;
  std::optional<double> delay, eta_max, eta_rms, eq9_max, at_bound;
  if (periodic) {
    const DelayFit<S> fit =
        fit_delay(r, x, tick_s, reference.start_s + reference.period_s(), S(delay_search_max_s));
    if (fit.status == Status::ok) {
      // A minimum on the edge of the search interval is no measured delay.
      const S edge = S(1e-3) * tick_s;
      at_bound = !(fit.delay_s > edge) || !(fit.delay_s < S(delay_search_max_s) - edge) ? 1.0 : 0.0;
      out.residual_m = delay_residual(r, x, tick_s, fit);
      const Accuracy<S> eta = accuracy(std::span<const S>(out.residual_m));
      delay = double(fit.delay_s);
      eta_max = double(eta.max_abs);
      eta_rms = double(eta.rms);
      if (smooth) {
        const std::vector<S> e9 = eq9_residual(r, x, tick_s, fit);
        eq9_max = double(accuracy(std::span<const S>(e9)).max_abs);
      }
    }
  }
  const SlewRate<S> slew = slew_rate(r, x, std::span<const S>(trace.v_m_per_s), tick_s);
  const bool slewed = jumps && slew.status == Status::ok;
  const auto [x_lo, x_hi] = std::minmax_element(x.begin(), x.end());
  const auto [i_lo, i_hi] = std::minmax_element(trace.i_ref_a.begin(), trace.i_ref_a.end());
  const bool any = !x.empty();
  out.metrics = {{"delay_s", delay},
                 {"delay_at_search_bound", at_bound, true},
                 {"residual_max_m", eta_max},
                 {"residual_rms_m", eta_rms},
                 {"residual_eq9_max_m", eq9_max},
                 {"slew_rate_m_per_s", opt(slewed, slew.slew_rate_m_per_s)},
                 {"transit_10_90_s", opt(slewed, slew.transit_10_90_s)},
                 {"peak_velocity_m_per_s", opt(any && !measured, slew.peak_speed_m_per_s)},
                 {"x_min_m", opt(any, any ? *x_lo : S(0))},
                 {"x_max_m", opt(any, any ? *x_hi : S(0))},
                 {"i_ref_min_a", opt(any, any ? *i_lo : S(0))},
                 {"i_ref_max_a", opt(any, any ? *i_hi : S(0))}};
  // The current a coil must follow (sim/current_metrics.hpp), after the first period like the
  // delay: chatter without the deliberate dither, the coil's RMS voltage and the share of plant
  // steps at the supply's limit (both 0 for the ideal loop, which has no coil).
  const auto skip =
      static_cast<std::size_t>(std::llround((reference.start_s + reference.period_s()) / tick_s));
  const std::size_t first = skip < trace.size() ? skip : 0;
  const S chatter = current_chatter_rms_a<S>(trace.i_ref_a, trace.dither_a, first);
  S square_v = S(0), saturated = S(0);
  for (std::size_t k = first; k < trace.coil_voltage_v.size(); ++k) {
    square_v += trace.coil_voltage_v[k] * trace.coil_voltage_v[k];
    saturated += trace.voltage_saturated[k];
  }
  const S counted =
      static_cast<S>(trace.coil_voltage_v.size() > first ? trace.coil_voltage_v.size() - first : 1);
  out.metrics.push_back({"current_chatter_a", opt(any, chatter)});
  out.metrics.push_back({"coil_voltage_rms_v", opt(any, std::sqrt(square_v / counted))});
  out.metrics.push_back({"voltage_saturated_share", opt(any, saturated / counted)});
  return out;
}

// Ticks [first, last) of a trace (clamped to its length), e.g. the part of a faulted run before
// the fault or after the recovery.
template <std::floating_point S>
[[nodiscard]] Trace<S> trace_slice(const Trace<S>& t, std::size_t first, std::size_t last) {
  Trace<S> out;
  last = std::min(last, t.size());
  first = std::min(first, last);
  const auto cut = [&](const std::vector<S>& c) {
    return std::vector<S>(c.begin() + static_cast<std::ptrdiff_t>(first),
                          c.begin() + static_cast<std::ptrdiff_t>(last));
  };
  out.t_s = cut(t.t_s);
  out.r_m = cut(t.r_m);
  out.x_m = cut(t.x_m);
  out.y_m = cut(t.y_m);
  out.i_ref_a = cut(t.i_ref_a);
  out.i_a = cut(t.i_a);
  out.v_m_per_s = cut(t.v_m_per_s);
  out.peak_speed_m_per_s = cut(t.peak_speed_m_per_s);
  return out;
}

// ---------------------------------------------------------------------------------------------
// Frequency sweeps (docs/MODEL.md §5): one closed-loop run per frequency, the fundamental of x over
// r fitted over whole periods after max(0.1 s, 3 periods).

// `points` frequencies from fmin_hz to fmax_hz, equally spaced in log f (one point: fmin_hz).
template <std::floating_point S>
[[nodiscard]] std::vector<S> log_frequencies(S fmin_hz, S fmax_hz, std::size_t points) {
  std::vector<S> f;
  f.reserve(points);
  for (std::size_t i = 0; i < points; ++i) {
    const S u = points > 1 ? static_cast<S>(i) / static_cast<S>(points - 1) : S(0);
    f.push_back(fmin_hz * std::pow(fmax_hz / fmin_hz, u));
  }
  return f;
}

// Settling max(0.1 s, 3 periods), then whole periods covering at least 0.1 s (at least one),
// plus two ticks so rounding never loses the last period.
template <std::floating_point S>
[[nodiscard]] S frequency_point_duration_s(S frequency_hz, S tick_s) {
  const S settle_s = std::max(S(0.1), S(3) / frequency_hz);
  const S periods = std::max(S(1), std::ceil(S(0.1) * frequency_hz));
  return settle_s + periods / frequency_hz + S(2) * tick_s;
}

template <std::floating_point S>
[[nodiscard]] ExperimentSetup<S> frequency_point_setup(const ValveParams<S>& valve, S stroke,
                                                       S frequency_hz, std::uint64_t seed,
                                                       const ValveParams<S>& design = {}) {
  return {
      valve,
      Reference<S>::from_stroke(Waveform::sine, stroke, frequency_hz, valve.spool.max_position_m),
      frequency_point_duration_s(frequency_hz, valve.tick_s), seed, design};
}

template <std::floating_point S>
[[nodiscard]] FrequencyPoint<S> measure_frequency_point(const Trace<S>& trace,
                                                        const ExperimentSetup<S>& e) {
  return frequency_point(std::span<const S>(trace.r_m), std::span<const S>(trace.x_m),
                         e.valve.tick_s, e.reference.frequency_hz);
}

// A sweep's points (ascending frequency) and the delay the "delay-like" check compares with.
template <std::floating_point S>
struct Sweep {
  std::vector<FrequencyPoint<S>> points;
  std::optional<S> delay_s;
};

// bandwidth_3db_hz, phase_90_hz (null when not crossed), the largest |magnitude| deviation in dB
// up to max_frequency_hz, the delay, whether the phase is delay-like up to max_frequency_hz and
// how far it strays from that delay's line; then the delay the phase is closest to
// (fit_phase_delay) and how far it strays from that one.
template <std::floating_point S>
[[nodiscard]] Metrics sweep_metrics(const Sweep<S>& sweep, S max_frequency_hz = S(100)) {
  const std::span<const FrequencyPoint<S>> p(sweep.points);
  const auto crossing = [](Crossing<S> c) {
    return c.status == Status::ok ? std::optional<double>(double(c.frequency_hz)) : std::nullopt;
  };
  // The band's verdicts need a measured point in the band (n/a otherwise).
  bool all_ok = false;
  for (const FrequencyPoint<S>& q : p) all_ok = all_ok || !(q.frequency_hz > max_frequency_hz);
  for (const FrequencyPoint<S>& q : p) all_ok = all_ok && q.status == Status::ok;
  std::optional<double> like, excess, fit_delay, fit_excess;
  if (sweep.delay_s && all_ok) {
    like = delay_like(p, *sweep.delay_s, max_frequency_hz) ? 1.0 : 0.0;
    excess = double(phase_excess_deg(p, *sweep.delay_s, max_frequency_hz));
  }
  if (const PhaseDelayFit<S> fit = fit_phase_delay(p, max_frequency_hz);
      all_ok && fit.status == Status::ok) {
    fit_delay = double(fit.delay_s);
    fit_excess = double(fit.excess_deg);
  }
  return {{"bandwidth_3db_hz", crossing(bandwidth_3db(p))},
          {"phase_90_hz", crossing(phase_90(p))},
          {"max_magnitude_deviation_db",
           all_ok ? std::optional<double>(double(max_magnitude_deviation_db(p, max_frequency_hz)))
                  : std::nullopt},
          {"delay_s", sweep.delay_s ? std::optional<double>(double(*sweep.delay_s)) : std::nullopt},
          {"delay_like", like, true},
          {"phase_excess_deg", excess},
          {"phase_fit_delay_s", fit_delay},
          {"phase_fit_excess_deg", fit_excess}};
}

}  // namespace ehvalve
