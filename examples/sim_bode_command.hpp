// `ehvalve-sim bode`: the closed-loop sine response x/r of a valve, bode.json.
#pragma once
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include <ehvalve/sim/experiments.hpp>

#include "sim_common.hpp"

namespace ehvalve::cli {

inline constexpr const char* bode_footer = R"(
At each of --points frequencies (log spaced) a run settles max(0.1 s, 3 periods), then the
fundamental is fitted over whole periods (>= 0.1 s). A 10 Hz sine at the same stroke gives the
delay the phase is compared with. The plant is --valve, the design --design-valve (default the
nominal valve). Writes DIR/bode.json (replacing DIR only when complete): plant_valve,
design_valve, points [{frequency_hz, magnitude, phase_deg (unwrapped)}], bandwidth_3db_hz,
phase_90_hz (null when not crossed), max_magnitude_deviation_db (1 to 100 Hz; null without a
point there), delay_s, delay_like (phase within +-10 deg of -360 f delay_s), phase_excess_deg
(how far it strays from that line), phase_fit_delay_s and phase_fit_excess_deg (the delay whose
line the phase is nearest over 1 to 100 Hz, and how far it strays from that one).
)";

// Simulated seconds of all the runs of a sweep, bounded before anything runs.
inline constexpr double max_sweep_seconds = 4000;

[[nodiscard]] inline double sweep_seconds(const std::vector<double>& f, double tick_s) {
  double total = 0;
  for (const double x : f) total += frequency_point_duration_s(x, tick_s);
  return total;
}

// Each frequency point one closed-loop run, `design` the controller's valve.
[[nodiscard]] inline std::string bode_json(ControllerKind kind, const ValveParams<double>& plant,
                                           const ValveParams<double>& design, double stroke,
                                           const Sweep<double>& sweep) {
  JsonWriter json;
  json.begin_object().key("controller").value(to_string(kind));
  json.key("pressure_bar").value(plant.flow.pressure_drop_pa / 1e5);
  json.key("design_pressure_bar").value(design.flow.pressure_drop_pa / 1e5);
  json.key("stroke").value(stroke);
  write_valves(json, plant, &design);
  write_sweep_points(json, sweep);
  write_metrics(json, sweep_metrics(sweep));
  json.end_object();
  return json.str() + "\n";
}

struct BodeCommand {
  ControllerKind kind = ControllerKind::digital;
  double stroke = 0, fmin = 1, fmax = 300;
  std::uint64_t points = 30, seed = 1;
  unsigned workers = default_workers();
  std::string out;
  ValveOptions valves;
  CLI::Option *fmin_option = nullptr, *fmax_option = nullptr;
  int result = 0;

  void add(CLI::App& app) {
    CLI::App* c =
        app.add_subcommand("bode", "closed-loop sine sweep: bode.json, -3 dB and -90 deg");
    c->footer(bode_footer);
    add_controller(*c, kind);
    c->add_option("--stroke", stroke, "amplitude as a fraction of X_max")
        ->required()
        ->check(real(0, 1, true));
    fmin_option = c->add_option("--fmin", fmin, "lowest frequency, Hz, default 1")
                      ->check(real(0.1, 1e6, false, "Hz"));
    fmax_option = c->add_option("--fmax", fmax, "highest frequency, Hz, default 300; below Nyquist")
                      ->check(real(0.1, 1e6, false, "Hz"));
    c->add_option("--points", points, "frequencies, default 30")->transform(whole(1, 1000));
    valves.add(*c);
    c->add_option("--seed", seed, "base noise seed, default 1")->transform(whole(0, 1ULL << 53));
    c->add_option("--jobs", workers,
                  "worker threads, default the cores (results do not depend on it)")
        ->transform(whole(1, 256));
    c->add_option("--out", out, "output directory")->required();
    c->callback([this] { result = run(); });
  }

  [[nodiscard]] int run() const {
    std::string error;
    if (fmax < fmin) return fail(sim_tool, typed(fmax_option) + " is below --fmin " + format(fmin));
    ValveParams<double> plant, design;
    if (!valves.check_controller(kind, error) || !valves.resolve(plant, design, error))
      return fail(sim_tool, error);
    if (fmax_option->count() > 0 && !below_nyquist(fmax_option, fmax, plant.tick_s, error))
      return fail(sim_tool, error);
    if (!(fmax < 0.5 / plant.tick_s))
      return fail(sim_tool,
                  "--fmax (default 300 Hz) is at or above the loop's Nyquist limit; give --fmax");
    const std::vector<double> f = log_frequencies(fmin, fmax, static_cast<std::size_t>(points));
    if (const double s = sweep_seconds(f, plant.tick_s);
        !(s <= max_sweep_seconds) || !check_ticks(s, plant.tick_s, "the sweep", error) ||
        !check_plant_steps(s, plant, "the sweep", error))
      return fail(sim_tool, error.empty()
                                ? "the sweep needs " + format(s) + " s of simulation, above the " +
                                      format(max_sweep_seconds) +
                                      " s bound (raise --fmin or lower --points)"
                                : error + " (or raise --fmin, lower --points)");
    // Last: the design's ω_n scan can take seconds on a valve that misses the margins.
    if (kind == ControllerKind::digital &&
        !check_digital_design(design, error, &valves.design_typed))
      return fail(sim_tool, error);
    StagedDirectory dir;
    if (!dir.open(out, error)) return fail(sim_tool, error);

    Sweep<double> sweep;
    sweep.points.resize(f.size());
    std::optional<double> delay;
    parallel_for(f.size() + 1, workers, [&](std::size_t i) {
      if (i == f.size()) {
        const ExperimentSetup<double> e{
            plant,
            Reference<double>::from_stroke(Waveform::sine, stroke, 10, plant.spool.max_position_m),
            0.5, experiment_seed(seed, "delay"), design};
        delay = find_metric(analyse_run(run_experiment(kind, e), e.reference, plant.tick_s).metrics,
                            "delay_s");
      } else {
        const auto e = frequency_point_setup(
            plant, stroke, f[i], experiment_seed(seed, "point " + std::to_string(i)), design);
        sweep.points[i] = measure_frequency_point(run_experiment(kind, e), e);
      }
    });
    sweep.delay_s = delay;
    if (!write_file_atomically(dir.path() / "bode.json",
                               bode_json(kind, plant, design, stroke, sweep), error) ||
        !dir.commit(error))
      return fail(sim_tool, error) - 1;
    const Metrics m = sweep_metrics(sweep);
    std::printf(
        "%s %g %% stroke: -3 dB %s Hz, -90 deg %s Hz, max |dB| 1-100 Hz %s, phase %s deg off the "
        "10 Hz delay %s ms (%s deg off %s ms, the nearest) -> %s\n",
        to_string(kind), stroke * 100, shown(m, "bandwidth_3db_hz", 1).c_str(),
        shown(m, "phase_90_hz", 1).c_str(), shown(m, "max_magnitude_deviation_db", 1).c_str(),
        shown(m, "phase_excess_deg", 1).c_str(), shown(m, "delay_s", 1e3).c_str(),
        shown(m, "phase_fit_excess_deg", 1).c_str(), shown(m, "phase_fit_delay_s", 1e3).c_str(),
        (dir.final_path() / "bode.json").string().c_str());
    return 0;
  }
};

}  // namespace ehvalve::cli
