// `ehvalve-sim run`: one closed-loop run of a valve from rest at the hydraulic zero, trace.csv and
// metrics.json.
#pragma once
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <optional>
#include <span>
#include <string>
#include <thread>
#include <vector>

#include <ehvalve/sim/experiments.hpp>
#include <ehvalve/sim/faults.hpp>

#include "sim_common.hpp"

namespace ehvalve::cli {

inline constexpr const char* run_footer = R"(
The plant is --valve (default the nominal valve); the controller is designed from --design-valve
(default the NOMINAL valve: a drive knows its datasheet, not the valve it is fitted to).
Outputs, written to a staging directory that replaces DIR only when complete:
  DIR/trace.csv     t_s, r_m, x_m, y_m, i_ref_a, i_a, v_m_per_s, peak_speed_m_per_s, one row per tick
  DIR/metrics.json  the options, plant_valve and design_valve (every field, SI), delay_s,
                    residual_max_m, residual_rms_m (eq. 8), residual_eq9_max_m, slew_rate_m_per_s
                    (10-90 %), transit_10_90_s, peak_velocity_m_per_s, x_min_m, x_max_m,
                    i_ref_min_a, i_ref_max_a (true position; null where the metric does not apply
                    to the shape), delay_at_search_bound, the same on the measured position under
                    "measured"; with --fault also faults [{kind, time_s, first_sign_s,
                    latch_s, …}], fault_detected_s (the first sign), fault_latched_s, transitions
                    [{t_s, from, to, fault}], final_state, fault, before_fault {metrics
                    before the first onset}, recovered_s and after_recovery {metrics from one
                    period after the last return to active; null when it does not recover}.
Faults (digital controller only, run under control/supervisor.hpp's supervisor): sensor-nan,
sensor-open, sensor-stuck, sensor-drift:V_PER_S, sensor-jump:V, spool-jam, pressure-step:BAR,
friction-x10, current-limit:A, each @TIME in s and optionally +DURATION in s (permanent
otherwise; sensor-stuck down to one tick).
)";

struct RunCommand {
  ControllerKind kind = ControllerKind::digital;
  std::string reference;
  double stroke = 0, frequency = 10, duration = 0;
  std::uint64_t seed = 1;
  std::vector<std::string> faults;
  std::string out;
  bool timing = false;
  ValveOptions valves;
  CLI::Option *frequency_option = nullptr, *duration_option = nullptr;

  void add(CLI::App& app) {
    CLI::App* c = app.add_subcommand("run", "one closed-loop run: trace.csv and metrics.json");
    c->footer(run_footer);
    add_controller(*c, kind);
    c->add_option("--reference", reference,
                  "square, triangle, sine (each from its upward start) or step")
        ->required()
        ->check(CLI::IsMember({"square", "triangle", "sine", "step"}));
    c->add_option("--stroke", stroke, "amplitude as a fraction P of X_max (2 P X_max peak to peak)")
        ->required()
        ->check(real(0, 1, true));
    frequency_option = c->add_option("--frequency", frequency,
                                     "Hz, below the loop's Nyquist limit (required unless step)")
                           ->check(real(0, 1e6, true, "Hz"));
    duration_option = c->add_option("--duration", duration, "s; default max(0.5 s, 5 periods)")
                          ->check(real(0, 200, true, "s"));
    valves.add(*c);
    c->add_option("--seed", seed, "plant noise seed, default 1")->transform(whole(0, 1ULL << 53));
    c->add_option("--fault", faults, "KIND@TIME[+DUR] ... faults injected (see below)");
    c->add_option("--out", out, "output directory")->required();
    c->add_flag("--timing", timing, "print the wall time of the loop and of the rest on stderr");
    c->callback([this] { result = run(); });
  }

  int result = 0;

  [[nodiscard]] int run() const {
    const auto started = std::chrono::steady_clock::now();
    std::string error;
    Waveform waveform{};
    if (parse_waveform(reference, waveform) != Status::ok)
      return fail(sim_tool, "--reference " + reference);
    const bool step = waveform == Waveform::step;
    if (step && frequency_option->count() > 0)
      return fail(sim_tool, typed(frequency_option) + " has no meaning with --reference step");
    if (!step && frequency_option->count() == 0)
      return fail(sim_tool, "--frequency is required for --reference " + reference);
    ValveParams<double> plant, design;
    if (!valves.check_controller(kind, error) || !valves.resolve(plant, design, error))
      return fail(sim_tool, error);
    if (!step && !below_nyquist(frequency_option, frequency, plant.tick_s, error))
      return fail(sim_tool, error);
    std::vector<FaultSpec> specs;
    for (const std::string& f : faults)
      if (!parse_fault(f, specs.emplace_back(), error)) return fail(sim_tool, "--fault: " + error);
    if (!specs.empty() && kind != ControllerKind::digital)
      return fail(sim_tool,
                  "--fault: the supervisor wraps the digital controller; use --controller digital");
    const double run_s =
        duration_option->count() > 0 ? duration : std::max(0.5, step ? 0.5 : 5 / frequency);
    if (!check_ticks(run_s, plant.tick_s,
                     duration_option->count() > 0
                         ? typed(duration_option)
                         : "5 periods of " + typed(frequency_option) + " (give --duration)",
                     error))
      return fail(sim_tool, error);
    if (!check_plant_steps(
            run_s, plant, duration_option->count() > 0 ? typed(duration_option) : "the run", error))
      return fail(sim_tool, error);
    if (!(run_s >= 2 * plant.tick_s))
      return fail(sim_tool, typed(duration_option) + " is shorter than two ticks (" +
                                format(2 * plant.tick_s) + " s)");
    // A fault acts from a tick on, for at least one tick: its onset no later than the last tick.
    const double last_tick_s = run_s - plant.tick_s * (1 + 1e-9);
    for (std::size_t k = 0; k < specs.size(); ++k) {
      if (!(specs[k].time_s <= last_tick_s))
        return fail(sim_tool, "--fault " + faults[k] +
                                  ": its onset is after the run's last tick (" +
                                  format(last_tick_s) + " s)");
      if (!(specs[k].duration_s >= plant.tick_s * (1 - 1e-9)))
        return fail(sim_tool, "--fault " + faults[k] + ": it lasts less than one tick (" +
                                  format(plant.tick_s) + " s)");
    }
    // The metrics of a periodic reference skip its first period and need a whole one after it.
    if (!step && !(run_s * frequency >= 2))
      return fail(sim_tool, typed(duration_option) + " holds no whole period after the first of " +
                                typed(frequency_option) + " (at least " + format(2 / frequency) +
                                " s)");
    // Last: the design's ω_n scan can take seconds on a valve that misses the margins.
    if (kind == ControllerKind::digital &&
        !check_digital_design(design, error, &valves.design_typed))
      return fail(sim_tool, error);
    StagedDirectory dir;
    if (!dir.open(out, error)) return fail(sim_tool, error);

    const ExperimentSetup<double> e{plant, run_reference(waveform, stroke, frequency, plant), run_s,
                                    seed, design};
    std::optional<FaultedRun<double>> faulted =
        specs.empty() ? std::nullopt
                      : std::optional(run_faulted_experiment(e, std::span<const FaultSpec>(specs)));
    const Trace<double> trace = faulted ? std::move(faulted->trace) : run_experiment(kind, e);
    const double loop_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    // The CSV is written on a second thread while the two analyses run.
    std::string csv_error;
    bool csv_ok = false;
    std::thread writer(
        [&] { csv_ok = write_trace_csv_atomically(dir.path() / "trace.csv", trace, csv_error); });
    RunAnalysis<double> seen;
    std::thread measured(
        [&] { seen = analyse_run(trace, e.reference, plant.tick_s, PositionSource::measured); });
    const auto truth = analyse_run(trace, e.reference, plant.tick_s);
    measured.join();
    writer.join();
    if (!csv_ok) return fail(sim_tool, csv_error) - 1;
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
        .value(run_s)
        .key("pressure_bar")
        .value(plant.flow.pressure_drop_pa / 1e5);
    json.key("design_pressure_bar").value(design.flow.pressure_drop_pa / 1e5);
    json.key("substeps")
        .value(static_cast<double>(plant.substeps))
        .key("seed")
        .value(static_cast<double>(seed));
    write_valves(json, plant, &design);
    write_metrics(json, truth.metrics);
    if (faulted) {
      write_fault_fields(json, std::span<const FaultSpec>(specs), *faulted);
      // The metrics before the first fault's onset, and after the last return to active at or
      // after it (from one reference period on, so the loop has settled); null where empty.
      double onset = run_s;
      for (const FaultSpec& f : specs) onset = std::min(onset, f.time_s);
      std::optional<double> recovered;
      for (const Transition& t : faulted->transitions)
        if (t.to == DeviceState::active && t.t_s >= onset) recovered = t.t_s;
      if (recovered && faulted->final_state != DeviceState::active) recovered.reset();
      const auto tick_at = [&](double t) {
        return static_cast<std::size_t>(std::max(0.0, std::floor(t / plant.tick_s)));
      };
      json.key("before_fault").begin_object();
      write_metrics(
          json,
          analyse_run(trace_slice(trace, 0, tick_at(onset)), e.reference, plant.tick_s).metrics);
      json.end_object();
      json.key("recovered_s").value(recovered);
      json.key("after_recovery");
      if (recovered) {
        Reference<double> after = e.reference;
        after.start_s = 0;  // the window opens one period after the recovery
        json.begin_object();
        write_metrics(json, analyse_run(trace_slice(trace, tick_at(*recovered), trace.size()),
                                        after, plant.tick_s)
                                .metrics);
        json.end_object();
      } else {
        json.null();
      }
    }
    json.key("measured").begin_object();
    write_metrics(json, seen.metrics);
    json.end_object().end_object();
    if (!write_file_atomically(dir.path() / "metrics.json", json.str() + "\n", error) ||
        !dir.commit(error))
      return fail(sim_tool, error) - 1;
    const double total_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    std::printf(
        "%s %s %g %% stroke: delay %s ms%s, max |eta| %s um, slew %s m/s -> %s\n", to_string(kind),
        to_string(waveform), stroke * 100, shown(truth.metrics, "delay_s", 1e3).c_str(),
        find_metric(truth.metrics, "delay_at_search_bound").value_or(0) > 0.5
            ? " (at the search bound)"
            : "",
        shown(truth.metrics, "residual_max_m", 1e6).c_str(),
        shown(truth.metrics, "slew_rate_m_per_s", 1).c_str(), dir.final_path().string().c_str());
    if (faulted) {
      std::printf("faults: detected at %s s, %zu transitions, final state %s (fault %s)\n",
                  faulted->detected_s ? format(*faulted->detected_s, 6).c_str() : "n/a",
                  faulted->transitions.size(), to_string(faulted->final_state),
                  to_string(faulted->fault));
    }
    if (timing)
      std::fprintf(stderr,
                   "%s run: %.3g s simulated in %.3f s (loop %.3f s, analysis and files %.3f s)\n",
                   sim_tool.data(), run_s, total_s, loop_s, total_s - loop_s);
    return 0;
  }
};

}  // namespace ehvalve::cli
