// ehvalve-sim: the paper's Section 4 experiments in closed-loop simulation (SPEC §5-6, issue 5):
// one run, one frequency sweep, or the whole report with the requirements table and the plots.
// The experiments themselves live in ehvalve/sim/experiments.hpp; this file parses and writes.
#include <spawn.h>
#include <sys/wait.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <ehvalve/sim/experiments.hpp>
#include <ehvalve/sim/faults.hpp>
#include <ehvalve/sim/montecarlo.hpp>
#include <filesystem>
#include <numbers>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "cli_args.hpp"

extern char** environ;

namespace {

namespace fs = std::filesystem;
using namespace ehvalve;
using ehvalve::cli::Options;
using ehvalve::cli::OptionSpec;

constexpr std::string_view tool = "ehvalve-sim";

int fail(std::string_view message) { return cli::fail(tool, message); }

// ---------------------------------------------------------------------------------------------
// Option values shared by the subcommands; each reader leaves its default when the option is
// absent and fills `error` with one line when it is bad.

bool read_controller(const Options& o, ControllerKind& kind, std::string& error) {
  if (!o.has("--controller")) {
    error = "--controller is required (analog, tustin or digital)";
    return false;
  }
  const std::string_view name = o.values("--controller").front();
  if (parse_controller(name, kind) != Status::ok) {
    error =
        "--controller: unknown controller '" + std::string(name) + "' (analog, tustin or digital)";
    return false;
  }
  return true;
}

bool read_number(const Options& o, std::string_view name, double& value, std::string& error,
                 bool required, double low, double high, bool low_open, std::string_view range) {
  if (!o.has(name)) {
    if (required) error = std::string(name) + " is required";
    return !required;
  }
  if (!cli::number(o, name, value, error)) return false;
  if ((low_open ? !(value > low) : !(value >= low)) || value > high) {
    error = std::string(name) + ": " + cli::format(value) + " is outside " + std::string(range);
    return false;
  }
  return true;
}

bool read_integer(const Options& o, std::string_view name, std::uint64_t& value, std::string& error,
                  double low, double high) {
  double v = static_cast<double>(value);
  if (!read_number(o, name, v, error, false, low, high, false,
                   "[" + cli::format(low) + ", " + cli::format(high) + "]"))
    return false;
  if (!(std::floor(v) >= v)) {
    error = std::string(name) + ": " + cli::format(v) + " is not an integer";
    return false;
  }
  value = static_cast<std::uint64_t>(v);
  return true;
}

// --pressure-bar and --substeps: the nominal valve, checked by its own validation.
bool read_valve(const Options& o, ValveParams<double>& valve, std::string& error) {
  double bar = 20;
  std::uint64_t substeps = valve.substeps;
  if (!read_number(o, "--pressure-bar", bar, error, false, 0, 500, false, "[0, 500] bar") ||
      !read_integer(o, "--substeps", substeps, error, 1, 1000))
    return false;
  valve = valve.at_pressure_bar(bar);
  valve.substeps = static_cast<unsigned>(substeps);
  const Validation v = ValvePlant<double>(valve).validation();
  if (!v) {
    error = std::string("valve parameter ") + v.field + " is " + to_string(v.status);
    return false;
  }
  return true;
}

bool read_stroke(const Options& o, double& stroke, std::string& error) {
  return read_number(o, "--stroke", stroke, error, true, 0, 1, true,
                     "(0, 1] (a fraction of 2 X_max peak to peak)");
}

bool read_workers(const Options& o, unsigned& workers, std::string& error) {
  std::uint64_t w = workers;
  if (!read_integer(o, "--jobs", w, error, 1, 256)) return false;
  workers = static_cast<unsigned>(w);
  return true;
}

// A figure for a summary line: 4 significant digits times `scale`, or n/a.
std::string shown(const Metrics& m, std::string_view key, double scale) {
  const std::optional<double> v = find_metric(m, key);
  return v ? cli::format(*v * scale, 4) : "n/a";
}

// ---------------------------------------------------------------------------------------------
// run

constexpr const char* run_help =
    "usage: ehvalve-sim run --controller analog|tustin|digital --reference "
    "square|triangle|sine|step\n"
    "                       --stroke P --frequency HZ [--duration S] [--pressure-bar B]\n"
    "                       [--substeps N] [--seed K] [--fault KIND@TIME[+DUR] ...] --out DIR\n\n"
    "One closed-loop run of the nominal valve from rest at the hydraulic zero.\n"
    "  --controller    analog (SPEC 3), tustin (its conversion at T) or digital (EMC, SPEC 4)\n"
    "  --reference     square, triangle, sine (each from its upward start) or step\n"
    "  --stroke P      in (0, 1]: amplitude P*X_max, i.e. a fraction of 2*X_max peak to peak\n"
    "  --frequency HZ  > 0 (required unless --reference step)\n"
    "  --duration S    in (0, 100] s; default max(0.5 s, 5 periods)\n"
    "  --pressure-bar  flow-force pressure drop, default 20 (the paper's P_s)\n"
    "  --substeps N    plant steps per 100 us tick, default 20 (5 us)\n"
    "  --seed K        plant noise seed, default 1\n"
    "  --fault F ...   faults injected (digital controller only, run under the supervisor of\n"
    "                  control/supervisor.hpp): sensor-nan, sensor-open, sensor-stuck,\n"
    "                  pressure-step:BAR, friction-x10, current-limit:A, each @TIME in s and\n"
    "                  optionally +DURATION in s (permanent otherwise); metrics.json then adds\n"
    "                  faults, fault_detected_s, transitions [{t_s, from, to, fault}],\n"
    "                  final_state and fault\n"
    "  --out DIR       writes DIR/trace.csv (t_s, r_m, x_m, y_m, i_ref_a, i_a, v_m_per_s,\n"
    "                  peak_speed_m_per_s; one row per tick) and then DIR/metrics.json: delay_s,\n"
    "                  residual_max_m, residual_rms_m (eq. 8), residual_eq9_max_m,\n"
    "                  slew_rate_m_per_s (10-90 %), transit_10_90_s, peak_velocity_m_per_s,\n"
    "                  x_min_m, x_max_m, i_ref_min_a, i_ref_max_a (true position; null where the\n"
    "                  metric does not apply to the shape), the same on the measured position\n"
    "                  under \"measured\".\n";

int run_command(std::span<char* const> args) {
  static constexpr OptionSpec specs[] = {{"--controller", 1, 1}, {"--reference", 1, 1},
                                         {"--stroke", 1, 1},     {"--frequency", 1, 1},
                                         {"--duration", 1, 1},   {"--pressure-bar", 1, 1},
                                         {"--substeps", 1, 1},   {"--seed", 1, 1},
                                         {"--out", 1, 1},        {"--fault", 1, cli::unbounded}};
  std::string error;
  const auto o = cli::parse_options(args, specs, error);
  if (!o) return fail(error);
  ControllerKind kind{};
  Waveform waveform{};
  double stroke = 0, frequency = 10, duration = 0;
  std::uint64_t seed = 1;
  ValveParams<double> valve;
  if (!read_controller(*o, kind, error)) return fail(error);
  if (!o->has("--reference"))
    return fail("--reference is required (square, triangle, sine or step)");
  if (parse_waveform(o->values("--reference").front(), waveform) != Status::ok)
    return fail("--reference: unknown shape '" + std::string(o->values("--reference").front()) +
                "' (square, triangle, sine or step)");
  const bool step = waveform == Waveform::step;
  if (!read_stroke(*o, stroke, error) ||
      !read_number(*o, "--frequency", frequency, error, !step, 0, 1e4, true, "(0, 10000] Hz") ||
      !read_number(*o, "--duration", duration, error, false, 0, 100, true, "(0, 100] s") ||
      !read_integer(*o, "--seed", seed, error, 0, 9007199254740992.0) ||
      !read_valve(*o, valve, error))
    return fail(error);
  std::vector<FaultSpec> faults;
  for (const std::string_view f : o->values("--fault")) {
    if (!parse_fault(f, faults.emplace_back(), error)) return fail("--fault: " + error);
  }
  if (!faults.empty() && kind != ControllerKind::digital)
    return fail("--fault: the supervisor wraps the digital controller; use --controller digital");
  if (!o->has("--out")) return fail("--out DIR is required");
  if (!o->has("--duration")) duration = std::max(0.5, step ? 0.5 : 5 / frequency);
  const fs::path dir(o->values("--out").front());
  if (!prepare_directory(dir, error)) return fail(error);

  const ExperimentSetup<double> e{valve, run_reference(waveform, stroke, frequency, valve),
                                  duration, seed};
  const std::optional<FaultedRun<double>> faulted =
      faults.empty() ? std::nullopt
                     : std::optional(run_faulted_experiment(e, std::span<const FaultSpec>(faults)));
  const Trace<double> trace = faulted ? faulted->trace : run_experiment(kind, e);
  const auto truth = analyse_run(trace, e.reference, valve.tick_s);
  const auto seen = analyse_run(trace, e.reference, valve.tick_s, PositionSource::measured);
  JsonWriter json;
  json.begin_object()
      .key("controller")
      .value(to_string(kind))
      .key("reference")
      .value(to_string(waveform));
  json.key("stroke")
      .value(stroke)
      .key("frequency_hz")
      .value(step ? std::optional<double>() : frequency);
  json.key("duration_s")
      .value(duration)
      .key("pressure_bar")
      .value(valve.flow.pressure_drop_pa / 1e5);
  json.key("substeps")
      .value(static_cast<double>(valve.substeps))
      .key("seed")
      .value(static_cast<double>(seed));
  write_metrics(json, truth.metrics);
  if (faulted) write_fault_fields(json, std::span<const FaultSpec>(faults), *faulted);
  json.key("measured").begin_object();
  write_metrics(json, seen.metrics);
  json.end_object().end_object();
  // metrics.json last: its presence says the run is complete.
  if (!write_file_atomically(dir / "trace.csv", trace_csv(trace), error) ||
      !write_file_atomically(dir / "metrics.json", json.str() + "\n", error))
    return cli::fail(tool, error) - 1;
  std::printf("%s %s %g %% stroke: delay %s ms, max |eta| %s um, slew %s m/s -> %s\n",
              to_string(kind), to_string(waveform), stroke * 100,
              shown(truth.metrics, "delay_s", 1e3).c_str(),
              shown(truth.metrics, "residual_max_m", 1e6).c_str(),
              shown(truth.metrics, "slew_rate_m_per_s", 1).c_str(), dir.string().c_str());
  if (faulted) {
    std::printf("faults: detected at %s s, %zu transitions, final state %s (fault %s)\n",
                faulted->detected_s ? cli::format(*faulted->detected_s, 6).c_str() : "n/a",
                faulted->transitions.size(), to_string(faulted->final_state),
                to_string(faulted->fault));
  }
  return 0;
}

// ---------------------------------------------------------------------------------------------
// Sweeps (bode and report): each frequency point one closed-loop run, in parallel.

struct PointJob {
  ControllerKind controller;
  ValveParams<double> valve;
  double stroke;
  double frequency_hz;
  std::uint64_t seed;
};

FrequencyPoint<double> run_point(const PointJob& j) {
  const auto e = frequency_point_setup(j.valve, j.stroke, j.frequency_hz, j.seed);
  return measure_frequency_point(run_experiment(j.controller, e), e);
}

std::string bode_json(ControllerKind kind, double pressure_bar, double stroke,
                      const Sweep<double>& sweep) {
  JsonWriter json;
  json.begin_object()
      .key("controller")
      .value(to_string(kind))
      .key("pressure_bar")
      .value(pressure_bar);
  json.key("stroke").value(stroke);
  write_sweep_points(json, sweep);
  write_metrics(json, sweep_metrics(sweep));
  json.end_object();
  return json.str() + "\n";
}

constexpr const char* bode_help =
    "usage: ehvalve-sim bode --controller analog|tustin|digital --stroke P [--fmin 1] [--fmax "
    "300]\n"
    "                        [--points 30] [--pressure-bar B] [--substeps N] [--seed K] [--jobs "
    "N]\n"
    "                        --out DIR\n\n"
    "Closed-loop sine response x/r (SPEC 5): at each of --points frequencies (log spaced) a run\n"
    "settles max(0.1 s, 3 periods), then the fundamental is fitted over whole periods (>= 0.1 s).\n"
    "A 10 Hz sine at the same stroke gives the delay the phase is compared with.\n"
    "  --stroke P   in (0, 1], amplitude P*X_max\n"
    "  --jobs N     worker threads, default the number of cores (results do not depend on it)\n"
    "  --out DIR    writes DIR/bode.json: points [{frequency_hz, magnitude, phase_deg "
    "(unwrapped)}],\n"
    "               bandwidth_3db_hz, phase_90_hz (null when not crossed), "
    "max_magnitude_deviation_db\n"
    "               (1 to 100 Hz), delay_s, delay_like (phase within +-10 deg of -360 f "
    "delay_s).\n";

int bode_command(std::span<char* const> args) {
  static constexpr OptionSpec specs[] = {
      {"--controller", 1, 1}, {"--stroke", 1, 1},       {"--fmin", 1, 1},     {"--fmax", 1, 1},
      {"--points", 1, 1},     {"--pressure-bar", 1, 1}, {"--substeps", 1, 1}, {"--seed", 1, 1},
      {"--jobs", 1, 1},       {"--out", 1, 1}};
  std::string error;
  const auto o = cli::parse_options(args, specs, error);
  if (!o) return fail(error);
  ControllerKind kind{};
  double stroke = 0, fmin = 1, fmax = 300;
  std::uint64_t points = 30, seed = 1;
  unsigned workers = default_workers();
  ValveParams<double> valve;
  if (!read_controller(*o, kind, error) || !read_stroke(*o, stroke, error) ||
      !read_number(*o, "--fmin", fmin, error, false, 0, 4999, true, "(0, 4999] Hz") ||
      !read_number(*o, "--fmax", fmax, error, false, 0, 4999, true, "(0, 4999] Hz") ||
      !read_integer(*o, "--points", points, error, 1, 1000) ||
      !read_integer(*o, "--seed", seed, error, 0, 9007199254740992.0) ||
      !read_workers(*o, workers, error) || !read_valve(*o, valve, error))
    return fail(error);
  if (fmax < fmin)
    return fail("--fmax " + cli::format(fmax) + " is below --fmin " + cli::format(fmin));
  if (!o->has("--out")) return fail("--out DIR is required");
  const fs::path dir(o->values("--out").front());
  if (!prepare_directory(dir, error)) return fail(error);

  const std::vector<double> f = log_frequencies(fmin, fmax, static_cast<std::size_t>(points));
  Sweep<double> sweep;
  sweep.points.resize(f.size());
  std::optional<double> delay;
  parallel_for(f.size() + 1, workers, [&](std::size_t i) {
    if (i == f.size()) {
      const ExperimentSetup<double> e{
          valve,
          Reference<double>::from_stroke(Waveform::sine, stroke, 10, valve.spool.max_position_m),
          0.5, experiment_seed(seed, "delay")};
      delay = find_metric(analyse_run(run_experiment(kind, e), e.reference, valve.tick_s).metrics,
                          "delay_s");
    } else {
      sweep.points[i] = run_point(
          {kind, valve, stroke, f[i], experiment_seed(seed, "point " + std::to_string(i))});
    }
  });
  sweep.delay_s = delay;
  if (!write_file_atomically(dir / "bode.json",
                             bode_json(kind, valve.flow.pressure_drop_pa / 1e5, stroke, sweep),
                             error))
    return cli::fail(tool, error) - 1;
  const Metrics m = sweep_metrics(sweep);
  std::printf("%s %g %% stroke: -3 dB %s Hz, -90 deg %s Hz, max |dB| 1-100 Hz %s -> %s\n",
              to_string(kind), stroke * 100, shown(m, "bandwidth_3db_hz", 1).c_str(),
              shown(m, "phase_90_hz", 1).c_str(), shown(m, "max_magnitude_deviation_db", 1).c_str(),
              (dir / "bode.json").string().c_str());
  return 0;
}

// ---------------------------------------------------------------------------------------------
// report

constexpr const char* report_help =
    "usage: ehvalve-sim report --out DIR [--points 30] [--seed K] [--jobs N] [--no-plots]\n"
    "                          [--plot-script PATH]\n\n"
    "The experiment set of SPEC 6 for the analog, tustin and digital controllers at 20 and 100 "
    "bar:\n"
    "50 % square, 70 % and 100 % triangles, 5 %, 70 % and 90 % sines at 10 Hz, and sine sweeps at\n"
    "5 % and 90 % stroke from 1 to 300 Hz. Prints Table 3 (each requirement met or not) and the\n"
    "other figures, and writes\n"
    "  DIR/report.json          rows [{controller, pressure_bar, experiment, metrics..., "
    "measured}],\n"
    "                           requirements and comparisons with their verdicts\n"
    "  DIR/traces/*.csv         every time-domain run, one row per tick (columns as `run`)\n"
    "  DIR/psd/*.csv            Welch PSD of the residual eta (eq. 8), true and measured position\n"
    "  DIR/bode/*.json          every sweep (as `bode`)\n"
    "  DIR/feedback.csv         the controllers' feedback K = -dI_ref/dV_m (Fig. 6)\n"
    "  DIR/plots/*.png          Figs. 6 and 9-13, the three controllers overlaid (matplotlib, by\n"
    "                           examples/plot_report.py run with /usr/bin/python3)\n"
    "  --points N      sweep points, default 30\n"
    "  --seed K        base noise seed, default 1; each experiment is seeded by its identity, the\n"
    "                  same for the three controllers\n"
    "  --jobs N        worker threads, default the number of cores (results do not depend on it)\n"
    "  --no-plots      skip the plots\n"
    "  --plot-script   the plotting script, default plot_report.py beside this tool's source\n";

struct TimeJob {
  ControllerKind controller;
  double pressure_bar;
  const ExperimentSpec* spec;
};

std::string feedback_csv(const ValveParams<double>& valve) {
  std::string out =
      "frequency_hz,analog_magnitude_a_per_v,analog_phase_deg,tustin_magnitude_a_per_v,tustin_"
      "phase_deg,"
      "digital_magnitude_a_per_v,digital_phase_deg\n";
  for (const double f : log_frequencies(1.0, 2e4, 401)) {
    out += cli::format(f, 9);
    for (const ControllerKind c : all_controllers) {
      // Appended piece by piece: GCC 12 misreads "," + std::string as an overlapping copy (-Wrestrict).
      const auto k = feedback_response(c, valve, f);
      out += ',';
      if (k) out += cli::format(std::abs(*k), 9);
      out += ',';
      if (k) out += cli::format(std::arg(*k) * 180 / std::numbers::pi, 9);
    }
    out += '\n';
  }
  return out;
}

// Runs `python script dir`; returns its exit status (127 when it cannot start).
int run_plot_script(const std::string& python, const std::string& script, const std::string& dir) {
  std::string a0 = python, a1 = script, a2 = dir;
  char* argv[] = {a0.data(), a1.data(), a2.data(), nullptr};
  pid_t pid = 0;
  if (posix_spawn(&pid, python.c_str(), nullptr, nullptr, argv, environ) != 0) return 127;
  int status = 0;
  if (waitpid(pid, &status, 0) < 0) return 127;
  return WIFEXITED(status) ? WEXITSTATUS(status) : 127;
}

int report_command(std::span<char* const> args) {
  static constexpr OptionSpec specs[] = {{"--out", 1, 1},      {"--points", 1, 1},
                                         {"--seed", 1, 1},     {"--jobs", 1, 1},
                                         {"--no-plots", 0, 0}, {"--plot-script", 1, 1}};
  std::string error;
  const auto o = cli::parse_options(args, specs, error);
  if (!o) return fail(error);
  std::uint64_t points = 30, seed = 1;
  unsigned workers = default_workers();
  if (!read_integer(*o, "--points", points, error, 2, 1000) ||
      !read_integer(*o, "--seed", seed, error, 0, 9007199254740992.0) ||
      !read_workers(*o, workers, error))
    return fail(error);
  if (!o->has("--out")) return fail("--out DIR is required");
  const fs::path dir(o->values("--out").front());
  for (const char* sub : {"", "traces", "psd", "bode"})
    if (!prepare_directory(dir / sub, error)) return fail(error);
  const auto started = std::chrono::steady_clock::now();

  const ValveParams<double> nominal;
  const std::vector<double> frequencies =
      log_frequencies(1.0, 300.0, static_cast<std::size_t>(points));
  std::vector<TimeJob> time_jobs;
  std::vector<PointJob> point_jobs;
  for (const ControllerKind c : all_controllers) {
    for (const double p : report_pressures_bar) {
      for (const ExperimentSpec& e : report_experiments) time_jobs.push_back({c, p, &e});
      for (const SweepSpec& s : report_sweeps) {
        for (std::size_t i = 0; i < frequencies.size(); ++i) {
          point_jobs.push_back({c, nominal.at_pressure_bar(p), s.stroke, frequencies[i],
                                report_noise_seed(seed, p, std::string(s.name) + " " + std::to_string(i))});
        }
      }
    }
  }
  // Longest first, so the pool ends together (results depend on the job, not on the order).
  std::vector<std::size_t> order(time_jobs.size() + point_jobs.size());
  std::vector<double> cost(order.size());
  for (std::size_t i = 0; i < order.size(); ++i) {
    order[i] = i;
    const bool timed = i < time_jobs.size();
    const PointJob* point = timed ? nullptr : &point_jobs[i - time_jobs.size()];
    const ControllerKind c = timed ? time_jobs[i].controller : point->controller;
    const double seconds = timed ? time_jobs[i].spec->duration_s
                                 : frequency_point_duration_s(point->frequency_hz, nominal.tick_s);
    cost[i] =
        seconds * (c == ControllerKind::analog ? 2 : 1);  // the analogue runs at every plant step
  }
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return cost[a] > cost[b]; });

  std::vector<Row> time_rows(time_jobs.size());
  std::vector<std::string> errors(time_jobs.size());
  std::vector<FrequencyPoint<double>> point_results(point_jobs.size());
  parallel_for(order.size(), workers, [&](std::size_t n) {
    const std::size_t i = order[n];
    if (i >= time_jobs.size()) {
      point_results[i - time_jobs.size()] = run_point(point_jobs[i - time_jobs.size()]);
      return;
    }
    const TimeJob& j = time_jobs[i];
    const ValveParams<double> valve = nominal.at_pressure_bar(j.pressure_bar);
    const ExperimentSetup<double> e{
        valve,
        Reference<double>::from_stroke(j.spec->waveform, j.spec->stroke, j.spec->frequency_hz,
                                       valve.spool.max_position_m),
        j.spec->duration_s,
        report_noise_seed(seed, j.pressure_bar, j.spec->name)};
    const Trace<double> trace = run_experiment(j.controller, e);
    const auto truth = analyse_run(trace, e.reference, valve.tick_s);
    const auto seen = analyse_run(trace, e.reference, valve.tick_s, PositionSource::measured);
    time_rows[i] = {j.controller, j.pressure_bar, std::string(j.spec->name), truth.metrics,
                    seen.metrics};
    const std::string id = std::string(to_string(j.controller)) + "_" +
                           pressure_tag(j.pressure_bar) + "_" + std::string(j.spec->name);
    bool ok = write_file_atomically(dir / "traces" / (id + ".csv"), trace_csv(trace), errors[i]);
    if (ok && j.spec->spectrum) {
      const auto psd = [&](const std::vector<double>& eta) {
        return welch_psd(std::span<const double>(eta), valve.tick_s, residual_psd_segment);
      };
      ok = write_file_atomically(dir / "psd" / (id + ".csv"),
                                 spectrum_csv(psd(truth.residual_m), psd(seen.residual_m)),
                                 errors[i]);
    }
  });
  for (const std::string& e : errors)
    if (!e.empty()) return cli::fail(tool, e) - 1;

  // Rows in a fixed order: controller, pressure, then the time experiments and the sweeps.
  std::vector<Row> rows;
  std::size_t next_time = 0, next_point = 0;
  for (const ControllerKind c : all_controllers) {
    for (const double p : report_pressures_bar) {
      for (std::size_t k = 0; k < report_experiments.size(); ++k)
        rows.push_back(time_rows[next_time++]);
      for (const SweepSpec& s : report_sweeps) {
        Sweep<double> sweep;
        sweep.points.assign(
            point_results.begin() + static_cast<std::ptrdiff_t>(next_point),
            point_results.begin() + static_cast<std::ptrdiff_t>(next_point + frequencies.size()));
        next_point += frequencies.size();
        const Row* delay_row = find_row(rows, c, p, s.delay_experiment);
        if (const auto d = delay_row ? find_metric(delay_row->metrics, "delay_s") : std::nullopt)
          sweep.delay_s = *d;
        rows.push_back({c, p, std::string(s.name), sweep_metrics(sweep), {}});
        const std::string id =
            std::string(to_string(c)) + "_" + pressure_tag(p) + "_" + std::string(s.name);
        if (!write_file_atomically(dir / "bode" / (id + ".json"), bode_json(c, p, s.stroke, sweep),
                                   error))
          return cli::fail(tool, error) - 1;
      }
    }
  }
  if (!write_file_atomically(dir / "feedback.csv", feedback_csv(nominal), error))
    return cli::fail(tool, error) - 1;
  const double simulated_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  const std::string json =
      report_json(rows, all_controllers, report_pressures_bar, [&](JsonWriter& w) {
        w.key("tool").value("ehvalve-sim report").key("seed").value(static_cast<double>(seed));
        w.key("sweep_points")
            .value(static_cast<double>(points))
            .key("workers")
            .value(static_cast<double>(workers));
        w.key("simulation_wall_time_s").value(simulated_s);
      });
  if (!write_file_atomically(dir / "report.json", json, error)) return cli::fail(tool, error) - 1;

  std::printf("%s\n%s\n", requirements_table(rows, all_controllers, report_pressures_bar).c_str(),
              figures_table(rows, all_controllers, report_pressures_bar).c_str());
  std::printf("simulation: %zu runs on %u threads in %.2f s\n", order.size(), workers, simulated_s);
  if (o->has("--no-plots")) {
    std::printf("plots: skipped (--no-plots); data in %s\n", dir.string().c_str());
  } else {
    const std::string script = o->has("--plot-script")
                                   ? std::string(o->values("--plot-script").front())
                                   : (fs::path(__FILE__).parent_path() / "plot_report.py").string();
    const int status = run_plot_script("/usr/bin/python3", script, dir.string());
    if (status == 0)
      std::printf("plots: %s\n", (dir / "plots").string().c_str());
    else if (status == 3)
      std::printf("plots: not drawn, matplotlib is missing; the data are in %s\n",
                  dir.string().c_str());
    else
      std::printf("plots: not drawn (%s %s exited with %d); the data are in %s\n",
                  "/usr/bin/python3", script.c_str(), status, dir.string().c_str());
  }
  std::printf("wall time: %.2f s\n",
              std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count());
  return 0;
}

// ---------------------------------------------------------------------------------------------
// montecarlo

constexpr const char* montecarlo_help =
    "usage: ehvalve-sim montecarlo [--runs 100] [--seed K] [--jobs N] [--controller digital]\n"
    "                              [--pressure-bar-min 20] [--pressure-bar-max 100] [--corners]\n"
    "                              [--spread NAME=LOW:HIGH ...] [--points 30] [--out DIR]\n\n"
    "Robustness of a FIXED design (issue 7): the requirements of Table 3 (SPEC 5) on valves drawn\n"
    "uniformly from the spread tau_a 1-2 ms, dead band 0.2-0.4 A, dK_s -5..+5 %, friction\n"
    "(F_c, F_st, sigma2) x0.5-2, mass x0.8-1.2 (spring K kept) and dp between the pressure bounds,\n"
    "each run with the controller designed for the NOMINAL valve at the run's dp. A run is the\n"
    "report's 50 % square, 70 % and 100 % triangles, 5 % sine at 10 Hz and the 5 % sweep points\n"
    "up to 100 Hz (those above change no verdict); its noise is the report's for that dp, so\n"
    "runs differ by their valve only. Prints, per requirement, the runs that met it, the rate and\n"
    "the worst figure with its run, and each worst run's valve; a progress line goes to stderr.\n"
    "  --runs N            samples, default 100\n"
    "  --seed K            base seed of the samples and the noise, default 1 (the report's)\n"
    "  --jobs N            worker threads, default the number of cores (results do not depend\n"
    "                      on it)\n"
    "  --controller C      analog, tustin or digital (default)\n"
    "  --pressure-bar-min  lowest dp in bar, default 20; equal bounds fix dp (the 20 bar goal:\n"
    "  --pressure-bar-max  highest, default 100      --pressure-bar-min 20 --pressure-bar-max 20)\n"
    "  --corners           every corner of the spread instead of --runs random samples (2^d runs\n"
    "                      over the d values of non-zero width)\n"
    "  --spread NAME=LOW:HIGH ...  other ranges (NAME=V fixes one): lag_time_constant_s,\n"
    "                      dead_band_width_a, sensor_gain_error, friction_scale, mass_scale,\n"
    "                      pressure_bar; e.g. --spread sensor_gain_error=0.005 (the nominal dK_s)\n"
    "  --points N          the report's sweep points from 1 to 300 Hz, default 30\n"
    "  --out DIR           writes DIR/montecarlo.json: spread {field: [low, high]},\n"
    "                      sweep_frequencies_hz, summary [{id, label, experiment, metric, bound,\n"
    "                      limit, met, runs, pass_rate, worst_value, worst_run}], all_met,\n"
    "                      all_pass_rate, runs [{index, sample, all_met, results [{id, value,\n"
    "                      met}], experiments {name: metrics}}]\n";

// --spread NAME=LOW:HIGH or NAME=V tokens into `spread`.
bool read_spread(const Options& o, MonteCarloSpread<double>& spread, std::string& error) {
  for (const std::string_view token : o.values("--spread")) {
    const std::size_t eq = token.find('=');
    const std::string_view name = token.substr(0, eq);
    const std::string_view range = eq == std::string_view::npos ? "" : token.substr(eq + 1);
    const std::size_t colon = range.find(':');
    const auto lo = cli::parse_number(range.substr(0, colon));
    const auto hi = colon == std::string_view::npos ? lo : cli::parse_number(range.substr(colon + 1));
    if (!lo || !hi) {
      error = "--spread: '" + std::string(token) + "' is not NAME=LOW:HIGH or NAME=VALUE";
      return false;
    }
    if (set_range(spread, name, *lo, *hi) != Status::ok) {
      error = "--spread: unknown value '" + std::string(name) + "' (see --help)";
      return false;
    }
  }
  return true;
}

// A sample in one line, in the units people read.
std::string sample_text(const ValveSample<double>& s) {
  char buffer[160];
  std::snprintf(buffer, sizeof buffer,
                "tau_a %.3g ms, dead band %.3g A, dK_s %+.2g %%, friction x%.3g, mass x%.3g, "
                "dp %.3g bar",
                s.lag_time_constant_s * 1e3, s.dead_band_width_a, s.sensor_gain_error * 100,
                s.friction_scale, s.mass_scale, s.pressure_bar);
  return buffer;
}

int montecarlo_command(std::span<char* const> args) {
  static constexpr OptionSpec specs[] = {
      {"--runs", 1, 1},         {"--seed", 1, 1},    {"--jobs", 1, 1},
      {"--controller", 1, 1},   {"--corners", 0, 0}, {"--pressure-bar-min", 1, 1},
      {"--pressure-bar-max", 1, 1}, {"--spread", 1, cli::unbounded}, {"--points", 1, 1},
      {"--out", 1, 1}};
  std::string error;
  const auto o = cli::parse_options(args, specs, error);
  if (!o) return fail(error);
  std::uint64_t runs = 100, seed = 1, points = 30;
  unsigned workers = default_workers();
  ControllerKind kind = ControllerKind::digital;
  MonteCarloSpread<double> spread;
  if (!read_integer(*o, "--runs", runs, error, 1, 1e6) ||
      !read_integer(*o, "--seed", seed, error, 0, 9007199254740992.0) ||
      !read_integer(*o, "--points", points, error, 2, 1000) || !read_workers(*o, workers, error) ||
      (o->has("--controller") && !read_controller(*o, kind, error)) ||
      !read_number(*o, "--pressure-bar-min", spread.low.pressure_bar, error, false, 0, 500, false,
                   "[0, 500] bar") ||
      !read_number(*o, "--pressure-bar-max", spread.high.pressure_bar, error, false, 0, 500, false,
                   "[0, 500] bar") ||
      !read_spread(*o, spread, error))
    return fail(error);
  if (spread.high.pressure_bar < spread.low.pressure_bar)
    return fail("--pressure-bar-max " + cli::format(spread.high.pressure_bar) +
                " is below --pressure-bar-min " + cli::format(spread.low.pressure_bar));
  const ValveParams<double> nominal;
  if (const Validation v = spread.valid_for(nominal); !v)
    return fail(std::string("spread: ") + v.field + " is " + to_string(v.status));
  std::optional<fs::path> dir;
  if (o->has("--out")) {
    dir = fs::path(o->values("--out").front());
    if (!prepare_directory(*dir, error)) return fail(error);
  }

  const bool corners = o->has("--corners");
  const std::vector<ValveSample<double>> samples =
      corners ? corner_samples(spread) : draw_samples(spread, seed, static_cast<std::size_t>(runs));
  const MonteCarloPlan plan = requirement_plan(static_cast<std::size_t>(points));
  const auto started = std::chrono::steady_clock::now();
  const auto elapsed = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  };
  const std::vector<MonteCarloRun> results = run_monte_carlo(
      plan, kind, nominal, std::span<const ValveSample<double>>(samples), seed, workers,
      [&](std::size_t done, std::size_t total) {
        std::fprintf(stderr, "\rmontecarlo: %zu/%zu runs, %.1f s", done, total, elapsed());
      });
  std::fputc('\n', stderr);
  const double wall_s = elapsed();
  const MonteCarloSummary summary = summarise(results);

  if (dir) {
    const std::string json = monte_carlo_json(
        spread, plan, std::span<const ValveSample<double>>(samples),
        std::span<const MonteCarloRun>(results), summary, [&](JsonWriter& w) {
          w.key("tool").value("ehvalve-sim montecarlo").key("controller").value(to_string(kind));
          w.key("design").value("fixed: designed for the nominal valve at the run's dp");
          w.key("sampling").value(corners ? "corners" : "uniform");
          w.key("seed").value(static_cast<double>(seed));
          w.key("workers").value(static_cast<double>(workers)).key("wall_time_s").value(wall_s);
        });
    if (!write_file_atomically(*dir / "montecarlo.json", json, error))
      return cli::fail(tool, error) - 1;
  }
  std::printf("%s %s: %zu runs (%s), dp %g-%g bar, %s controller designed for the nominal valve\n\n%s\n",
              tool.data(), "montecarlo", samples.size(), corners ? "corners" : "uniform samples",
              spread.low.pressure_bar, spread.high.pressure_bar, to_string(kind),
              monte_carlo_table(summary).c_str());
  std::vector<std::size_t> worst;
  for (std::size_t k = 0; k < requirements.size(); ++k) {
    const RequirementSummary& s = summary.by_requirement[k];
    if (s.met < s.runs && std::find(worst.begin(), worst.end(), s.worst_run) == worst.end())
      worst.push_back(s.worst_run);
  }
  std::sort(worst.begin(), worst.end());
  for (const std::size_t i : worst)
    std::printf("run %zu: %s\n", i, sample_text(samples[i]).c_str());
  std::printf("%zu runs on %u threads in %.2f s%s%s\n", samples.size(), workers, wall_s,
              dir ? "; " : "", dir ? (*dir / "montecarlo.json").string().c_str() : "");
  return 0;
}

// ---------------------------------------------------------------------------------------------

using cli::Command;

constexpr Command commands[] = {
    {"run", "one closed-loop run: trace.csv and metrics.json (SPEC 5)", run_help, run_command},
    {"bode", "closed-loop sine sweep: bode.json, -3 dB and -90 deg frequencies", bode_help,
     bode_command},
    {"report", "the paper's experiments for the three controllers, Table 3 and the plots",
     report_help, report_command},
    {"montecarlo", "requirement pass rates of the design over a spread of valves", montecarlo_help,
     montecarlo_command},
};

}  // namespace

int main(int argc, char** argv) { return ehvalve::cli::run_command_line(tool, commands, argc, argv); }
