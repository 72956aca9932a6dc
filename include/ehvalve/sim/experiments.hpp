// The paper's Section 4 experiments in closed-loop simulation (SPEC.md §5-6, issue 5): the three
// controllers behind one seam, one experiment run and measured for any of them, frequency sweeps,
// the report's experiment set and the requirements of Table 3 with their verdicts, CSV and JSON
// output, atomic file writes and a fixed thread pool. Host-side (allocates, threads, files).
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
#include <ehvalve/control/analog_pidd2.hpp>
#include <ehvalve/control/tustin_pidd2.hpp>
#include <ehvalve/design/analog_design.hpp>
#include <ehvalve/design/digital_response.hpp>
#include <ehvalve/design/gain_design.hpp>
#include <ehvalve/plant/valve.hpp>
#include <ehvalve/sim/closed_loop.hpp>
#include <ehvalve/sim/json.hpp>
#include <ehvalve/sim/metrics.hpp>
#include <ehvalve/sim/reference.hpp>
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

namespace ehvalve {

// ---------------------------------------------------------------------------------------------
// The controllers: analogue PIDD² (SPEC §3), its Tustin conversion and the EMC digital
// controller (SPEC §4.4), each built for a given valve.

enum class ControllerKind : std::uint8_t { analog, tustin, digital };

inline constexpr std::array<ControllerKind, 3> all_controllers = {
    ControllerKind::analog, ControllerKind::tustin, ControllerKind::digital};

[[nodiscard]] constexpr const char* to_string(ControllerKind kind) noexcept {
  switch (kind) {
    case ControllerKind::analog:
      return "analog";
    case ControllerKind::tustin:
      return "tustin";
    case ControllerKind::digital:
      return "digital";
  }
  return "unknown";
}

// Reads "analog", "tustin" or "digital"; an unknown name gives Status::not_supported.
[[nodiscard]] constexpr Status parse_controller(std::string_view name,
                                                ControllerKind& kind) noexcept {
  for (const ControllerKind k : all_controllers) {
    if (name == to_string(k)) {
      kind = k;
      return Status::ok;
    }
  }
  return Status::not_supported;
}

// The analogue design (Table 1 and design/analog_design.hpp's time constants) with the valve's
// I_0, I_max and nominal sensor K_s, b_0.
template <std::floating_point S>
[[nodiscard]] AnalogPidd2Params<S> analog_params_for(const ValveParams<S>& valve) noexcept {
  AnalogPidd2Params<S> p;
  p.bias_current_a = valve.spool.bias_current_a;
  p.max_current_a = valve.current.max_current_a;
  p.sensor_gain_v_per_m = valve.sensor.gain_v_per_m;
  p.sensor_bias_v = valve.sensor.bias_v;
  return p;
}

// The same design converted at the valve's tick.
template <std::floating_point S>
[[nodiscard]] TustinPidd2Params<S> tustin_params_for(const ValveParams<S>& valve) noexcept {
  TustinPidd2Params<S> p;
  p.analog = analog_params_for(valve);
  p.tick_s = valve.tick_s;
  return p;
}

// The seam: builds controller `kind` from `valve`, the valve the controller is DESIGNED for (the
// digital one by design/gain_design.hpp's factory; never pass the simulated plant unless the
// drive is meant to know it exactly), and returns f(controller&); f is called with each type.
template <std::floating_point S, class F>
[[nodiscard]] std::invoke_result_t<F, AnalogPidd2<S>&> with_controller(ControllerKind kind,
                                                                       const ValveParams<S>& valve,
                                                                       F&& f) {
  if (kind == ControllerKind::analog) {
    AnalogPidd2<S> c(analog_params_for(valve), valve.step_s());
    return f(c);
  }
  if (kind == ControllerKind::tustin) {
    TustinPidd2<S> c(tustin_params_for(valve));
    return f(c);
  }
  PositionController<S, 4> c = make_digital_controller(valve);
  return f(c);
}

// The feedback transfer function -dI_ref/dV_m of controller `kind` (Fig. 6, SPEC §4.4), A/V, K_p
// or K_dp at the outer slope; nothing for the sampled controllers at or above the Nyquist
// frequency.
template <std::floating_point S>
[[nodiscard]] std::optional<std::complex<S>> feedback_response(ControllerKind kind,
                                                               const ValveParams<S>& valve,
                                                               S frequency_hz) {
  if (kind == ControllerKind::analog)
    return analog_feedback_response(analog_params_for(valve), frequency_hz);
  if (!(frequency_hz * valve.tick_s < S(0.5))) return std::nullopt;
  if (kind == ControllerKind::tustin)
    return tustin_feedback_response(tustin_params_for(valve), frequency_hz);
  return digital_feedback_response(make_digital_controller_params(valve), frequency_hz);
}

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

// The reference of a run: "p % stroke" of the valve (SPEC §1), the step delayed by 10 ms so that
// its transition is inside the record (the slew rate needs the position before it).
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
// Metrics of a run (SPEC §5), each a named optional figure: absent (null in JSON) where it does
// not apply to the reference shape. A flag (true/false) is stored as 1/0.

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

// The keys of a run's metrics, in the order they are written (issue 5 item 2).
inline constexpr std::array<std::string_view, 12> run_metric_keys = {"delay_s",
                                                                     "delay_at_search_bound",
                                                                     "residual_max_m",
                                                                     "residual_rms_m",
                                                                     "residual_eq9_max_m",
                                                                     "slew_rate_m_per_s",
                                                                     "transit_10_90_s",
                                                                     "peak_velocity_m_per_s",
                                                                     "x_min_m",
                                                                     "x_max_m",
                                                                     "i_ref_min_a",
                                                                     "i_ref_max_a"};

// The least-squares delay is searched in [0, delay_search_max_s].
inline constexpr double delay_search_max_s = 10e-3;

// Which position the metrics are taken on: the true spool position (SPEC §5) or the measured one.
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
  return out;
}

// ---------------------------------------------------------------------------------------------
// Frequency sweeps (SPEC §5): one closed-loop run per frequency, the fundamental of x over r
// fitted over whole periods after max(0.1 s, 3 periods).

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
// up to max_frequency_hz, the delay and whether the phase is delay-like up to max_frequency_hz.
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
  std::optional<double> like;
  if (sweep.delay_s && all_ok) like = delay_like(p, *sweep.delay_s, max_frequency_hz) ? 1.0 : 0.0;
  return {{"bandwidth_3db_hz", crossing(bandwidth_3db(p))},
          {"phase_90_hz", crossing(phase_90(p))},
          {"max_magnitude_deviation_db",
           all_ok ? std::optional<double>(double(max_magnitude_deviation_db(p, max_frequency_hz)))
                  : std::nullopt},
          {"delay_s", sweep.delay_s ? std::optional<double>(double(*sweep.delay_s)) : std::nullopt},
          {"delay_like", like, true}};
}

// ---------------------------------------------------------------------------------------------
// Output: JSON and CSV.

inline void write_metrics(JsonWriter& json, const Metrics& metrics) {
  for (const Metric& m : metrics) {
    json.key(m.key);
    if (!m.value)
      json.null();
    else if (m.flag)
      json.value(*m.value > 0.5);
    else
      json.value(*m.value);
  }
}

// The sweep's points [{frequency_hz, magnitude, phase_deg}], the phase unwrapped from the first
// point (so -90° and delay-like lags read directly).
template <std::floating_point S>
void write_sweep_points(JsonWriter& json, const Sweep<S>& sweep) {
  const std::vector<S> phase =
      unwrapped_phase_deg(std::span<const FrequencyPoint<S>>(sweep.points));
  json.key("points").begin_array();
  for (std::size_t i = 0; i < sweep.points.size(); ++i) {
    const FrequencyPoint<S>& p = sweep.points[i];
    const bool ok = p.status == Status::ok;
    json.begin_object().key("frequency_hz").value(double(p.frequency_hz));
    json.key("magnitude").value(ok ? std::optional<double>(double(p.magnitude)) : std::nullopt);
    json.key("phase_deg").value(ok ? std::optional<double>(double(phase[i])) : std::nullopt);
    json.end_object();
  }
  json.end_array();
}

namespace experiments_detail {
// 9 significant digits (%.9g); to_chars, as the report writes millions of them.
inline void append_number(std::string& out, double v) {
  char buffer[32];
  const auto end = std::to_chars(buffer, buffer + sizeof buffer, v, std::chars_format::general, 9).ptr;
  out.append(buffer, end);
}
}  // namespace experiments_detail

inline constexpr std::array<std::string_view, 8> trace_columns = {
    "t_s", "r_m", "x_m", "y_m", "i_ref_a", "i_a", "v_m_per_s", "peak_speed_m_per_s"};

// One header row (trace_columns) and one row per tick.
namespace experiments_detail {
// Formats rows [first, last) of `trace` into `p` (room for 16 characters per number) and returns
// the end: std::to_chars, 9 significant digits, at most 15 characters and a separator each.
template <std::floating_point S>
char* trace_rows(const Trace<S>& trace, std::size_t first, std::size_t last, char* p) {
  constexpr std::size_t cell = 16;
  const std::vector<S>* columns[] = {
      &trace.t_s,     &trace.r_m, &trace.x_m,       &trace.y_m,
      &trace.i_ref_a, &trace.i_a, &trace.v_m_per_s, &trace.peak_speed_m_per_s};
  for (std::size_t k = first; k < last; ++k) {
    for (std::size_t c = 0; c < trace_columns.size(); ++c) {
      p = std::to_chars(p, p + cell - 1, double((*columns[c])[k]), std::chars_format::general, 9).ptr;
      *p++ = c + 1 < trace_columns.size() ? ',' : '\n';
    }
  }
  return p;
}

[[nodiscard]] inline std::string trace_header() {
  std::string out;
  for (std::size_t c = 0; c < trace_columns.size(); ++c) {
    if (c > 0) out += ',';
    out += trace_columns[c];
  }
  return out + '\n';
}
}  // namespace experiments_detail

// One header row (trace_columns) and one row per tick.
template <std::floating_point S>
[[nodiscard]] std::string trace_csv(const Trace<S>& trace) {
  std::string out = experiments_detail::trace_header();
  const std::size_t header = out.size();
  out.resize(header + trace.size() * trace_columns.size() * 16);
  char* end = experiments_detail::trace_rows(trace, 0, trace.size(), out.data() + header);
  out.resize(static_cast<std::size_t>(end - out.data()));
  return out;
}

// Welch PSDs of the residual on the true and the measured position, one row per frequency.
template <std::floating_point S>
[[nodiscard]] std::string spectrum_csv(const Spectrum<S>& true_position,
                                       const Spectrum<S>& measured) {
  std::string out = "frequency_hz,eta_psd_m2_per_hz,eta_measured_psd_m2_per_hz\n";
  const std::size_t n = std::min(true_position.frequency_hz.size(), measured.frequency_hz.size());
  for (std::size_t k = 0; k < n; ++k) {
    experiments_detail::append_number(out, double(true_position.frequency_hz[k]));
    out += ',';
    experiments_detail::append_number(out, double(true_position.density[k]));
    out += ',';
    experiments_detail::append_number(out, double(measured.density[k]));
    out += '\n';
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// Files: nothing half-written is left under its final name.

// Writes `content` to `directory/.tmp-<name>` and renames it to `directory/<name>` (atomic on
// POSIX within one file system); on failure removes the temporary and says why in `error`.
[[nodiscard]] inline bool write_file_atomically(const std::filesystem::path& path,
                                                std::string_view content, std::string& error) {
  const std::filesystem::path tmp = path.parent_path() / (".tmp-" + path.filename().string());
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (out) out.write(content.data(), static_cast<std::streamsize>(content.size()));
    if (out) out.close();
    if (!out) {
      std::error_code ignored;
      std::filesystem::remove(tmp, ignored);
      error = "cannot write " + path.string();
      return false;
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    error = "cannot write " + path.string();
    return false;
  }
  return true;
}

// trace_csv(trace) written as write_file_atomically would, formatted block by block into a
// fixed buffer (the CSV is never whole in memory).
template <std::floating_point S>
[[nodiscard]] bool write_trace_csv_atomically(const std::filesystem::path& path, const Trace<S>& trace,
                                              std::string& error) {
  const std::filesystem::path tmp = path.parent_path() / (".tmp-" + path.filename().string());
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  bool ok = f != nullptr;
  const std::string header = experiments_detail::trace_header();
  if (ok) ok = std::fwrite(header.data(), 1, header.size(), f) == header.size();
  constexpr std::size_t rows = 512;
  std::vector<char> buffer(rows * trace_columns.size() * 16);
  for (std::size_t k = 0; ok && k < trace.size(); k += rows) {
    const char* end = experiments_detail::trace_rows(trace, k, std::min(trace.size(), k + rows), buffer.data());
    const auto n = static_cast<std::size_t>(end - buffer.data());
    ok = std::fwrite(buffer.data(), 1, n, f) == n;
  }
  if (f != nullptr) ok = std::fclose(f) == 0 && ok;
  std::error_code ec;
  if (ok) std::filesystem::rename(tmp, path, ec);
  if (!ok || ec) {
    std::filesystem::remove(tmp, ec);
    error = "cannot write " + path.string();
    return false;
  }
  return true;
}

// Creates `directory` (and its parents) and proves it writable with a probe file.
[[nodiscard]] inline bool prepare_directory(const std::filesystem::path& directory,
                                            std::string& error) {
  std::error_code ec;
  std::filesystem::create_directories(directory, ec);
  if (ec || !std::filesystem::is_directory(directory, ec)) {
    error = "cannot create directory " + directory.string();
    return false;
  }
  const std::filesystem::path probe = directory / ".tmp-probe";
  if (!write_file_atomically(probe, "", error)) {
    error = "directory " + directory.string() + " is not writable";
    return false;
  }
  std::filesystem::remove(probe, ec);
  return true;
}

// ---------------------------------------------------------------------------------------------
// A fixed pool: job(i) for i in [0, count) on `workers` threads taking indices in order from one
// counter. Results must depend on i only (write them to slot i), so they do not depend on the
// number of workers.

template <class F>
void parallel_for(std::size_t count, unsigned workers, F&& job) {
  std::atomic<std::size_t> next{0};
  const auto work = [&] {
    for (std::size_t i = next++; i < count; i = next++) job(i);
  };
  std::vector<std::thread> pool;
  const std::size_t extra =
      std::min<std::size_t>(std::max(1U, workers), std::max<std::size_t>(count, 1)) - 1;
  pool.reserve(extra);
  for (std::size_t t = 0; t < extra; ++t) pool.emplace_back(work);
  work();
  for (std::thread& t : pool) t.join();
}

[[nodiscard]] inline unsigned default_workers() noexcept {
  return std::max(1U, std::thread::hardware_concurrency());
}

// ---------------------------------------------------------------------------------------------
// The report's experiment set (SPEC §6) at each controller and pressure, and Table 3.

// A time-domain experiment at 10 Hz; `spectrum` keeps the residual's Welch PSD (Fig. 13).
struct ExperimentSpec {
  std::string_view name;
  Waveform waveform;
  double stroke;  // fraction of 2·X_max peak to peak (amplitude stroke·X_max)
  double frequency_hz;
  double duration_s;
  bool spectrum;
};

// Fig. 9 (square_50), Fig. 10 (triangle_70), Table 3's 100 % delay (triangle_100) and 5 % sine
// delay (sine_5), the delays the sweeps' phase is compared with (sine_5, sine_90), and Fig. 13's
// shapes (square_50, triangle_70, sine_70) over 1 s after the first period for the PSD.
inline constexpr std::array<ExperimentSpec, 6> report_experiments = {{
    {"square_50", Waveform::square, 0.5, 10, 1.1, true},
    {"triangle_70", Waveform::triangle, 0.7, 10, 1.1, true},
    {"sine_70", Waveform::sine, 0.7, 10, 1.1, true},
    {"triangle_100", Waveform::triangle, 1.0, 10, 0.5, false},
    {"sine_5", Waveform::sine, 0.05, 10, 0.5, false},
    {"sine_90", Waveform::sine, 0.9, 10, 0.5, false},
}};

// Figs. 11-12: sine responses at 5 % and 90 % stroke; the delay-like phase is judged against the
// delay of the 10 Hz sine at the same stroke.
struct SweepSpec {
  std::string_view name;
  double stroke;
  std::string_view delay_experiment;
};

inline constexpr std::array<SweepSpec, 2> report_sweeps = {
    {{"sweep_5", 0.05, "sine_5"}, {"sweep_90", 0.9, "sine_90"}}};

inline constexpr std::array<double, 2> report_pressures_bar = {20, 100};

// Welch segment for the residual PSDs: 2048 ticks, 4.9 Hz resolution, 8 segments in 1 s.
inline constexpr std::size_t residual_psd_segment = 2048;

// One row of report.json: an experiment's figures on the true and on the measured position.
struct Row {
  ControllerKind controller;
  double pressure_bar;
  std::string experiment;
  Metrics metrics;
  Metrics measured;  // empty for a sweep
};

[[nodiscard]] inline const Row* find_row(std::span<const Row> rows, ControllerKind controller,
                                         double pressure_bar, std::string_view experiment) {
  for (const Row& r : rows) {
    if (r.controller == controller && !(r.pressure_bar < pressure_bar) &&
        !(r.pressure_bar > pressure_bar) && r.experiment == experiment) {
      return &r;
    }
  }
  return nullptr;
}

enum class Bound : std::uint8_t { at_most, at_least };

// A line of Table 3 (SPEC §5): `metric` of `experiment` against `limit` (SI), shown times `scale`
// in the label's unit.
struct Requirement {
  std::string_view id;
  std::string_view label;
  std::string_view experiment;
  std::string_view metric;
  Bound bound;
  double limit;
  double scale;
};

inline constexpr std::array<Requirement, 10> requirements = {{
    {"delay_100", "delay, 100 % triangle 10 Hz <= 5 ms", "triangle_100", "delay_s", Bound::at_most,
     5e-3, 1e3},
    {"delay_70", "delay, 70 % triangle 10 Hz <= 3.5 ms", "triangle_70", "delay_s", Bound::at_most,
     3.5e-3, 1e3},
    {"delay_5", "delay, 5 % sine 10 Hz <= 3.5 ms", "sine_5", "delay_s", Bound::at_most, 3.5e-3,
     1e3},
    {"residual_max_goal", "max |eta|, 70 % triangle <= 10 um (goal)", "triangle_70",
     "residual_max_m", Bound::at_most, 10e-6, 1e6},
    {"residual_max_paper", "max |eta|, 70 % triangle <= 40 um (paper hw)", "triangle_70",
     "residual_max_m", Bound::at_most, 40e-6, 1e6},
    {"residual_rms", "RMS eta, 70 % triangle <= 10 um", "triangle_70", "residual_rms_m",
     Bound::at_most, 10e-6, 1e6},
    {"slew_goal", "slew 10-90 %, 50 % square >= 0.25 m/s (goal)", "square_50", "slew_rate_m_per_s",
     Bound::at_least, 0.25, 1},
    {"slew_paper", "slew 10-90 %, 50 % square >= 0.12 m/s (paper hw)", "square_50",
     "slew_rate_m_per_s", Bound::at_least, 0.12, 1},
    {"small_signal_magnitude", "5 % sine |X/R| 1-100 Hz within +-1 dB", "sweep_5",
     "max_magnitude_deviation_db", Bound::at_most, 1, 1},
    {"small_signal_phase", "5 % sine phase delay-like 1-100 Hz (+-10 deg)", "sweep_5", "delay_like",
     Bound::at_least, 1, 1},
}};

// A measured figure and whether it meets its bound (never met when the figure is missing, nor
// for a delay at the edge of its search interval).
struct Verdict {
  std::optional<double> value;
  bool met = false;
  bool at_bound = false;
};

[[nodiscard]] inline Verdict evaluate(const Requirement& req, const Row* row) {
  Verdict v;
  if (row == nullptr || row->experiment != req.experiment) return v;
  v.value = find_metric(row->metrics, req.metric);
  v.at_bound = req.metric == "delay_s" &&
               find_metric(row->metrics, "delay_at_search_bound").value_or(0) > 0.5;
  if (v.value && !v.at_bound)
    v.met = req.bound == Bound::at_most ? !(*v.value > req.limit) : !(*v.value < req.limit);
  return v;
}

// Issue 5's "better than the traditional conversion": `metric` of `experiment` lower for the
// candidate than for the baseline.
struct Comparison {
  std::string_view id;
  std::string_view label;
  std::string_view experiment;
  std::string_view metric;
};

inline constexpr std::array<Comparison, 2> comparisons_with_tustin = {{
    {"delay_below_tustin", "delay, 70 % triangle, below tustin's", "triangle_70", "delay_s"},
    {"residual_below_tustin", "max |eta|, 70 % triangle, below tustin's", "triangle_70",
     "residual_max_m"},
}};

[[nodiscard]] inline Verdict compare(const Comparison& c, const Row* candidate,
                                     const Row* baseline) {
  Verdict v;
  if (candidate == nullptr || baseline == nullptr) return v;
  v.value = find_metric(candidate->metrics, c.metric);
  const std::optional<double> base = find_metric(baseline->metrics, c.metric);
  v.met = v.value && base && *v.value < *base;
  return v;
}

// Figures shown beside the requirements (no verdict), `measured` taken on the measured position.
struct Figure {
  std::string_view label;
  std::string_view experiment;
  std::string_view metric;
  double scale;
  bool measured;
};

inline constexpr std::array<Figure, 14> report_figures = {{
    {"delay, 50 % square [ms]", "square_50", "delay_s", 1e3, false},
    {"transit 10-90 %, 50 % square [ms]", "square_50", "transit_10_90_s", 1e3, false},
    {"peak |x_dot|, 50 % square [m/s]", "square_50", "peak_velocity_m_per_s", 1, false},
    {"eq. 9 max, 70 % triangle [um]", "triangle_70", "residual_eq9_max_m", 1e6, false},
    {"delay, 70 % triangle, measured x [ms]", "triangle_70", "delay_s", 1e3, true},
    {"max |eta|, 70 % triangle, measured x [um]", "triangle_70", "residual_max_m", 1e6, true},
    {"RMS eta, 70 % sine [um]", "sine_70", "residual_rms_m", 1e6, false},
    {"I_ref min, 70 % triangle [A]", "triangle_70", "i_ref_min_a", 1, false},
    {"I_ref max, 70 % triangle [A]", "triangle_70", "i_ref_max_a", 1, false},
    {"-3 dB, 5 % sine [Hz]", "sweep_5", "bandwidth_3db_hz", 1, false},
    {"-90 deg, 5 % sine [Hz]", "sweep_5", "phase_90_hz", 1, false},
    {"-3 dB, 90 % sine [Hz]", "sweep_90", "bandwidth_3db_hz", 1, false},
    {"-90 deg, 90 % sine [Hz]", "sweep_90", "phase_90_hz", 1, false},
    {"max |dB| 1-100 Hz, 90 % sine [dB]", "sweep_90", "max_magnitude_deviation_db", 1, false},
}};

namespace experiments_detail {
[[nodiscard]] inline std::string number_text(std::optional<double> v, double scale) {
  if (!v) return "n/a";
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.3g", *v * scale);
  return buffer;
}

[[nodiscard]] inline std::string padded(std::string_view s, std::size_t width) {
  std::string out(s);
  if (out.size() < width) out.append(width - out.size(), ' ');
  return out;
}

// The two header lines (controller, pressure) over a label column of `label_width`.
[[nodiscard]] inline std::string table_header(std::string_view title, std::size_t label_width,
                                              std::size_t cell_width,
                                              std::span<const ControllerKind> controllers,
                                              std::span<const double> pressures_bar) {
  std::string line1 = padded(title, label_width), line2 = padded("", label_width);
  for (const ControllerKind c : controllers) {
    for (const double p : pressures_bar) {
      line1 += padded(to_string(c), cell_width);
      char buffer[32];
      std::snprintf(buffer, sizeof buffer, "%g bar", p);
      line2 += padded(buffer, cell_width);
    }
  }
  return line1 + "\n" + line2 + "\n";
}
}  // namespace experiments_detail

// Table 3 as text: one line per requirement, one column per controller and
// pressure, each cell the figure on the true position and "met" or "not met"; then the
// comparisons of the digital controller with the Tustin conversion.
[[nodiscard]] inline std::string requirements_table(std::span<const Row> rows,
                                                    std::span<const ControllerKind> controllers,
                                                    std::span<const double> pressures_bar) {
  using experiments_detail::padded;
  constexpr std::size_t label_width = 52, cell_width = 14;
  std::string out = experiments_detail::table_header("requirement (SPEC 5, Table 3)", label_width,
                                                     cell_width, controllers, pressures_bar);
  for (const Requirement& req : requirements) {
    out += padded(req.label, label_width);
    for (const ControllerKind c : controllers) {
      for (const double p : pressures_bar) {
        const Verdict v = evaluate(req, find_row(rows, c, p, req.experiment));
        const std::string figure = req.metric == "delay_like"
                                       ? (v.value ? (v.met ? "yes" : "no") : "n/a")
                                       : experiments_detail::number_text(v.value, req.scale);
        out += padded(figure + (v.met ? " met" : v.at_bound ? " not met (at bound)" : " not met"),
                      cell_width);
      }
    }
    out += '\n';
  }
  for (const Comparison& cmp : comparisons_with_tustin) {
    out += padded(std::string(cmp.label) + " (digital)", label_width);
    for (const ControllerKind c : controllers) {
      for (const double p : pressures_bar) {
        if (c != ControllerKind::digital) {
          out += padded("-", cell_width);
          continue;
        }
        const Verdict v = compare(cmp, find_row(rows, c, p, cmp.experiment),
                                  find_row(rows, ControllerKind::tustin, p, cmp.experiment));
        out += padded(v.met ? "met" : "not met", cell_width);
      }
    }
    out += '\n';
  }
  return out;
}

// The other figures, same columns, numbers only.
[[nodiscard]] inline std::string figures_table(std::span<const Row> rows,
                                               std::span<const ControllerKind> controllers,
                                               std::span<const double> pressures_bar) {
  using experiments_detail::padded;
  constexpr std::size_t label_width = 52, cell_width = 14;
  std::string out =
      experiments_detail::table_header("other figures (true position unless said)", label_width,
                                       cell_width, controllers, pressures_bar);
  for (const Figure& f : report_figures) {
    out += padded(f.label, label_width);
    for (const ControllerKind c : controllers) {
      for (const double p : pressures_bar) {
        const Row* row = find_row(rows, c, p, f.experiment);
        const std::optional<double> v =
            row ? find_metric(f.measured ? row->measured : row->metrics, f.metric) : std::nullopt;
        out += padded(experiments_detail::number_text(v, f.scale), cell_width);
      }
    }
    out += '\n';
  }
  return out;
}

// report.json's rows and verdicts: {"rows": [{controller, pressure_bar, experiment, metrics…,
// "measured": {…}}], "requirements": [{id, label, experiment, metric, bound, limit (SI), results:
// [{controller, pressure_bar, value, met}]}], "comparisons": [...]}; `extra` adds top-level fields
// first.
template <class Extra>
[[nodiscard]] std::string report_json(std::span<const Row> rows,
                                      std::span<const ControllerKind> controllers,
                                      std::span<const double> pressures_bar, Extra&& extra) {
  JsonWriter json;
  json.begin_object();
  extra(json);
  json.key("rows").begin_array();
  for (const Row& r : rows) {
    json.begin_object().key("controller").value(to_string(r.controller));
    json.key("pressure_bar").value(r.pressure_bar).key("experiment").value(r.experiment);
    write_metrics(json, r.metrics);
    if (!r.measured.empty()) {
      json.key("measured").begin_object();
      write_metrics(json, r.measured);
      json.end_object();
    }
    json.end_object();
  }
  json.end_array();
  const auto results = [&](auto&& verdict_of) {
    json.key("results").begin_array();
    for (const ControllerKind c : controllers) {
      for (const double p : pressures_bar) {
        const std::optional<Verdict> v = verdict_of(c, p);
        if (!v) continue;
        json.begin_object().key("controller").value(to_string(c)).key("pressure_bar").value(p);
        json.key("value").value(v->value).key("met").value(v->met).end_object();
      }
    }
    json.end_array();
  };
  json.key("requirements").begin_array();
  for (const Requirement& req : requirements) {
    json.begin_object().key("id").value(req.id).key("label").value(req.label);
    json.key("experiment").value(req.experiment).key("metric").value(req.metric);
    json.key("bound")
        .value(req.bound == Bound::at_most ? "at_most" : "at_least")
        .key("limit")
        .value(req.limit);
    results([&](ControllerKind c, double p) {
      return std::optional<Verdict>(evaluate(req, find_row(rows, c, p, req.experiment)));
    });
    json.end_object();
  }
  json.end_array();
  json.key("comparisons").begin_array();
  for (const Comparison& cmp : comparisons_with_tustin) {
    json.begin_object().key("id").value(cmp.id).key("label").value(cmp.label);
    json.key("experiment").value(cmp.experiment).key("metric").value(cmp.metric);
    results([&](ControllerKind c, double p) {
      if (c != ControllerKind::digital) return std::optional<Verdict>();
      return std::optional<Verdict>(
          compare(cmp, find_row(rows, c, p, cmp.experiment),
                  find_row(rows, ControllerKind::tustin, p, cmp.experiment)));
    });
    json.end_object();
  }
  json.end_array();
  json.end_object();
  return json.str() + "\n";
}

}  // namespace ehvalve
