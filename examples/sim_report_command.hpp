// `ehvalve-sim report`: the paper's experiment set for the three controllers, Table 3, the data
// behind every figure and the plots.
#pragma once
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numbers>
#include <spawn.h>
#include <string>
#include <sys/wait.h>
#include <system_error>
#include <vector>

#include <ehvalve/sim/experiments.hpp>

#include "sim_bode_command.hpp"
#include "sim_common.hpp"

extern char** environ;

namespace ehvalve::cli {

inline constexpr const char* report_footer = R"(
The experiment set of the paper's Section 4 for the analog, tustin and digital controllers at 20
and 100 bar (or at --pressure-bar alone; a valve file's own pressure drop is not used, with a
warning unless it is one of them): 50 % square, 70 % and 100 % triangles, 5 %, 70 % and
90 % sines at 10 Hz, and sine sweeps at 5 % and 90 % stroke from 1 to 300 Hz. The plant is
--valve at each pressure, the design --design-valve (default the nominal valve) at the same
pressure unless --design-pressure-bar. Prints Table 3 (each requirement met or not) and the other
figures, and writes (DIR replaced only when complete)
  DIR/report.json     plant_valve, design_valve, rows [{controller, pressure_bar, experiment,
                      metrics..., measured}], requirements and comparisons with their verdicts
  DIR/traces/*.csv    every time-domain run, one row per tick (columns as `run`)
  DIR/psd/*.csv       Welch PSD of the residual eta (eq. 8), true and measured position
  DIR/bode/*.json     every sweep (as `bode`)
  DIR/feedback.csv    the controllers' feedback K = -dI_ref/dV_m (Fig. 6)
  DIR/plots/*.png     Figs. 6 and 9-13 (matplotlib, by plot_report.py and /usr/bin/python3; the
                      script installed in share/ehvalve beside the tool's bin/, or the source
                      tree's examples/plot_report.py for the build tree's binary); plots that
                      cannot be drawn leave the data written, one line on stderr and exit 1
)";

struct PointJob {
  ControllerKind controller;
  ValveParams<double> valve, design;
  double stroke;
  double frequency_hz;
  std::uint64_t seed;
};

[[nodiscard]] inline FrequencyPoint<double> run_point(const PointJob& j) {
  const auto e = frequency_point_setup(j.valve, j.stroke, j.frequency_hz, j.seed, j.design);
  return measure_frequency_point(run_experiment(j.controller, e), e);
}

struct TimeJob {
  ControllerKind controller;
  double pressure_bar;
  const ExperimentSpec* spec;
};

[[nodiscard]] inline std::string feedback_csv(const ValveParams<double>& valve) {
  std::string out =
      "frequency_hz,analog_magnitude_a_per_v,analog_phase_deg,tustin_magnitude_a_per_v,tustin_"
      "phase_deg,"
      "digital_magnitude_a_per_v,digital_phase_deg\n";
  for (const double f : log_frequencies(1.0, 2e4, 401)) {
    out += format(f, 9);
    for (const ControllerKind c : all_controllers) {
      // Appended piece by piece: GCC 12 misreads "," + std::string as an overlapping copy
      // (-Wrestrict).
      const auto k = feedback_response(c, valve, f);
      out += ',';
      if (k) out += format(std::abs(*k), 9);
      out += ',';
      if (k) out += format(std::arg(*k) * 180 / std::numbers::pi, 9);
    }
    out += '\n';
  }
  return out;
}

// Runs `python script dir`; returns its exit status (127 when it cannot start).
[[nodiscard]] inline int run_plot_script(const std::string& python, const std::string& script,
                                         const std::string& dir) {
  std::string a0 = python, a1 = script, a2 = dir;
  char* argv[] = {a0.data(), a1.data(), a2.data(), nullptr};
  pid_t pid = 0;
  if (posix_spawn(&pid, python.c_str(), nullptr, nullptr, argv, environ) != 0) return 127;
  int status = 0;
  if (waitpid(pid, &status, 0) < 0) return 127;
  return WIFEXITED(status) ? WEXITSTATUS(status) : 127;
}

// Where plot_report.py is when --plot-script is not given: for the build tree's binary the source
// tree's examples/plot_report.py (edits apply without a rebuild); otherwise the one installed with
// the tool, EHVALVE_PLOT_SCRIPT_FROM_BIN from the executable's directory (bin/../share/ehvalve),
// found through /proc/self/exe so that the prefix can move. `script` is empty when that file is
// absent, and `missing` then says what is.
struct PlotScriptLookup {
  std::string script, missing;
};

[[nodiscard]] inline PlotScriptLookup default_plot_script() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (ec) return {{}, "/proc/self/exe is unreadable: " + ec.message()};
  const fs::path bin = exe.parent_path();
  const fs::path source = EHVALVE_SOURCE_PLOT_SCRIPT;
  const bool build_tree = fs::equivalent(bin, fs::path(EHVALVE_BUILD_BIN_DIR), ec);
  const fs::path candidate =
      build_tree ? source : (bin / EHVALVE_PLOT_SCRIPT_FROM_BIN).lexically_normal();
  if (fs::is_regular_file(candidate, ec)) return {candidate.string(), {}};
  return {{}, candidate.string() + " is missing"};
}

struct ReportCommand {
  std::uint64_t points = 30, seed = 1;
  unsigned workers = default_workers();
  bool no_plots = false;
  std::string out, plot_script;
  ValveOptions valves;
  int result = 0;

  void add(CLI::App& app) {
    CLI::App* c = app.add_subcommand(
        "report", "the paper's experiments for the three controllers, Table 3 and the plots");
    c->footer(report_footer);
    c->add_option("--out", out, "output directory")->required();
    c->add_option("--points", points, "sweep points, default 30")->transform(whole(2, 1000));
    c->add_option("--seed", seed,
                  "base noise seed, default 1; each experiment is seeded by its identity")
        ->transform(whole(0, 1ULL << 53));
    c->add_option("--jobs", workers,
                  "worker threads, default the cores (results do not depend on it)")
        ->transform(whole(1, 256));
    c->add_flag("--no-plots", no_plots, "skip the plots");
    const PlotScriptLookup found = default_plot_script();
    c->add_option("--plot-script", plot_script,
                  "the plotting script, default " +
                      (found.script.empty() ? "none (" + found.missing + ")" : found.script) +
                      " (the one installed with the tool, or the source tree's for the build "
                      "tree's binary)")
        ->check(CLI::ExistingFile);
    valves.add(*c);
    c->callback([this] { result = run(); });
  }

  // --pressure-bar alone, else the paper's two.
  [[nodiscard]] static std::vector<double> report_pressures(const ValveOptions& v) {
    if (v.pressure->count() > 0) return {v.pressure_bar};
    return {report_pressures_bar.begin(), report_pressures_bar.end()};
  }

  // A valve file's pressure drop the columns do not use, in a warning (a file dumped by
  // `ehvalve-design valve --json` gives one, which is the nominal 20 bar).
  static void warn_unused_pressure(std::string_view which, const ValveParams<double>& valve,
                                   const std::vector<double>& pressures, std::string_view option) {
    const double bar = valve.flow.pressure_drop_pa / 1e5;
    for (const double p : pressures)
      if (std::abs(p - bar) <= 1e-9 * std::max(1.0, bar)) return;
    warn("warning: the " + std::string(which) + " file's flow.pressure_drop_pa (" + format(bar) +
         " bar) is not one of the report's pressures; give " + std::string(option) + " " +
         format(bar) + " to run at it");
  }

  [[nodiscard]] int run() const {
    std::string error;
    if (!plot_script.empty()) {
      std::error_code ec;
      if (!fs::is_regular_file(plot_script, ec))
        return fail(sim_tool, "--plot-script " + plot_script + ": not a regular file");
      cli_inputs().emplace_back(plot_script);
    }
    ValveParams<double> plant, design;
    if (!valves.resolve(plant, design, error)) return fail(sim_tool, error);
    // The design at a column's pressure: the plant's unless --design-pressure-bar.
    const auto design_at = [&](double p) {
      return valves.design_pressure->count() > 0 ? design : design.at_pressure_bar(p);
    };
    const auto pressures = report_pressures(valves);
    if (valves.plant_file_sets_dp && valves.pressure->count() == 0)
      warn_unused_pressure("--valve", plant, pressures, "--pressure-bar");
    if (valves.design_file_sets_dp && valves.design_pressure->count() == 0)
      warn_unused_pressure("--design-valve", design, pressures, "--design-pressure-bar");
    StagedDirectory dir;
    if (!dir.open(out, error)) return fail(sim_tool, error);
    for (const char* sub : {"traces", "psd", "bode"}) fs::create_directory(dir.path() / sub);
    const auto started = std::chrono::steady_clock::now();

    for (const double p : pressures)
      if (!check_digital_design(design_at(p), error, &valves.design_typed))
        return fail(sim_tool, error);
    const std::vector<double> frequencies =
        log_frequencies(1.0, 300.0, static_cast<std::size_t>(points));
    std::vector<TimeJob> time_jobs;
    std::vector<PointJob> point_jobs;
    for (const ControllerKind c : all_controllers) {
      for (const double p : pressures) {
        for (const ExperimentSpec& e : report_experiments) time_jobs.push_back({c, p, &e});
        for (const SweepSpec& s : report_sweeps) {
          for (std::size_t i = 0; i < frequencies.size(); ++i) {
            point_jobs.push_back(
                {c, plant.at_pressure_bar(p), design_at(p), s.stroke, frequencies[i],
                 report_noise_seed(seed, p, std::string(s.name) + " " + std::to_string(i))});
          }
        }
      }
    }
    // Longest first, so the pool ends together (results depend on the job, not on the order).
    std::vector<std::size_t> order(time_jobs.size() + point_jobs.size());
    std::vector<double> cost(order.size());
    double total_s = 0;
    for (std::size_t i = 0; i < order.size(); ++i) {
      order[i] = i;
      const bool timed = i < time_jobs.size();
      const PointJob* point = timed ? nullptr : &point_jobs[i - time_jobs.size()];
      const ControllerKind c = timed ? time_jobs[i].controller : point->controller;
      const double seconds = timed ? time_jobs[i].spec->duration_s
                                   : frequency_point_duration_s(point->frequency_hz, plant.tick_s);
      cost[i] =
          seconds * (c == ControllerKind::analog ? 2 : 1);  // the analogue runs at every plant step
      total_s += seconds;
    }
    if (!check_plant_steps(total_s, plant, "the report", error, true)) return fail(sim_tool, error);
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
      const ValveParams<double> valve = plant.at_pressure_bar(j.pressure_bar);
      const ExperimentSetup<double> e{
          valve,
          Reference<double>::from_stroke(j.spec->waveform, j.spec->stroke, j.spec->frequency_hz,
                                         valve.spool.max_position_m),
          j.spec->duration_s, report_noise_seed(seed, j.pressure_bar, j.spec->name),
          design_at(j.pressure_bar)};
      const Trace<double> trace = run_experiment(j.controller, e);
      const auto truth = analyse_run(trace, e.reference, valve.tick_s);
      const auto seen = analyse_run(trace, e.reference, valve.tick_s, PositionSource::measured);
      time_rows[i] = {j.controller, j.pressure_bar, std::string(j.spec->name), truth.metrics,
                      seen.metrics};
      const std::string id = std::string(to_string(j.controller)) + "_" +
                             pressure_tag(j.pressure_bar) + "_" + std::string(j.spec->name);
      bool ok = write_trace_csv_atomically(dir.path() / "traces" / (id + ".csv"), trace, errors[i]);
      if (ok && j.spec->spectrum) {
        const auto psd = [&](const std::vector<double>& eta) {
          return welch_psd(std::span<const double>(eta), valve.tick_s, residual_psd_segment);
        };
        ok = write_file_atomically(dir.path() / "psd" / (id + ".csv"),
                                   spectrum_csv(psd(truth.residual_m), psd(seen.residual_m)),
                                   errors[i]);
      }
    });
    for (const std::string& e : errors)
      if (!e.empty()) return fail(sim_tool, e) - 1;

    // Rows in a fixed order: controller, pressure, then the time experiments and the sweeps.
    std::vector<Row> rows;
    std::size_t next_time = 0, next_point = 0;
    for (const ControllerKind c : all_controllers) {
      for (const double p : pressures) {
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
          if (!write_file_atomically(
                  dir.path() / "bode" / (id + ".json"),
                  bode_json(c, plant.at_pressure_bar(p), design_at(p), s.stroke, sweep), error))
            return fail(sim_tool, error) - 1;
        }
      }
    }
    if (!write_file_atomically(dir.path() / "feedback.csv",
                               feedback_csv(design_at(pressures.front())), error))
      return fail(sim_tool, error) - 1;
    const double simulated_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    const std::string json = report_json(rows, all_controllers, pressures, [&](JsonWriter& w) {
      write_valves(w, plant, &design);
      w.key("tool").value("ehvalve-sim report").key("seed").value(static_cast<double>(seed));
      w.key("sweep_points")
          .value(static_cast<double>(points))
          .key("workers")
          .value(static_cast<double>(workers));
      w.key("simulation_wall_time_s").value(simulated_s);
    });
    if (!write_file_atomically(dir.path() / "report.json", json, error))
      return fail(sim_tool, error) - 1;

    const std::string failed = commissioning_failure(plant);
    std::printf("inner loop: %s%s%s\n\n",
                plant.inner_loop == InnerLoop::ideal
                    ? "ideal (eq. 1's 0.2 ms delay; the paper's comparison)"
                : plant.coil_commissioning == CoilCommissioning::datasheet
                    ? "regulated coil (the coil under the drive's current regulator, 1 kHz, its L "
                      "the datasheet's)"
                : failed.empty()
                    ? "regulated coil (the coil under the drive's current regulator, 1 kHz, its L "
                      "measured at power-up)"
                    : "regulated coil (the coil under the drive's current regulator, 1 kHz, its L "
                      "the datasheet's: the commissioning test failed at ",
                failed.c_str(), failed.empty() ? "" : ")");
    std::printf("%s\n%s\n", requirements_table(rows, all_controllers, pressures).c_str(),
                figures_table(rows, all_controllers, pressures).c_str());
    std::printf("simulation: %zu runs on %u threads in %.2f s\n", order.size(), workers,
                simulated_s);
    if (!dir.commit(error)) return fail(sim_tool, error) - 1;
    if (no_plots) {
      std::printf("plots: skipped (--no-plots); data in %s\n", dir.final_path().string().c_str());
    } else {
      const PlotScriptLookup found =
          plot_script.empty() ? default_plot_script() : PlotScriptLookup{plot_script, {}};
      const std::string& script = found.script;
      const std::string data = dir.final_path().string();
      const int status = script.empty() ? -1 : run_plot_script("/usr/bin/python3", script, data);
      // The report is written; plots asked for and not drawn fail the command (exit 1) with one
      // line on stderr (after the data's warnings), so that a script or CI does not take a report
      // without plots for one.
      if (status != 0) print_warnings(sim_tool);  // the data are written: their warnings hold
      if (status == 0) {
        std::printf("plots: %s\n", (dir.final_path() / "plots").string().c_str());
      } else if (status < 0) {
        return fail(sim_tool, "plots not drawn, no plotting script (" + found.missing +
                                  "; give --plot-script FILE); the data are in " + data) -
               1;
      } else if (status == 3) {
        return fail(sim_tool,
                    "plots not drawn, numpy or matplotlib is missing (install python3-numpy "
                    "python3-matplotlib); the data are in " +
                        data) -
               1;
      } else {
        return fail(sim_tool, "plots not drawn (/usr/bin/python3 " + script + " exited with " +
                                  std::to_string(status) + "); the data are in " + data) -
               1;
      }
    }
    std::printf("wall time: %.2f s\n",
                std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count());
    return 0;
  }
};

}  // namespace ehvalve::cli
