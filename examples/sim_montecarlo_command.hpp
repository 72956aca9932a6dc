// `ehvalve-sim montecarlo` and `ehvalve-sim merge`: Table 3's pass rates of a design over a spread
// of valves, in one run or in shards merged afterwards with the same result.
#pragma once
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <ehvalve/sim/montecarlo.hpp>

#include "sim_common.hpp"

namespace ehvalve::cli {

inline constexpr const char* montecarlo_footer = R"(
Robustness of a design as a user ships it: the requirements of Table 3 on valves drawn uniformly
from the spread, by default each run with ONE controller designed from --design-valve (the
nominal valve unless given) at --design-pressure-bar (default the design valve's dp: the sampled
dp stays unknown to it); --design-per-sample designs each valve's controller from that valve
itself (for comparison: what a perfectly identified drive would do). A run is the report's 50 %
square, 70 % and 100 % triangles, 5 % sine at 10 Hz and the 5 % sweep points up to 100 Hz; its
noise is the report's for its dp, so runs differ by their valve only.
Default spread (NAME=LOW:HIGH): lag_time_constant_s=1e-3:2e-3, dead_band_width_a=0.2:0.4,
sensor_gain_error=-0.05:0.05, friction_scale=0.5:2 (F_c, F_st, sigma2), mass_scale=0.8:1.2 (K
kept), pressure_bar=20:100, friction.stribeck_velocity_m_per_s=2.5e-3:10e-3,
spool.force_per_current_n_per_a=31.5:38.5, spring_scale=0.8:1.2 (K, mass kept), then for the
regulated coil coil.temperature_c=-20:100 (R 2.95-4.59 ohm), spool.bias_current_a=1.35:1.65,
coil.inductance_h=16e-3:24e-3, coil.supply_v=20:30 (the regulator keeps the design valve's R and
U_s and measures its L at power-up), or with --current-loop ideal current.delay_s=0.1e-3:0.3e-3, spool.bias_current_a=1.35:1.65.
--spread takes these names or any valve key path (ehvalve-design valve --json lists them; an
array element as path[k]); NAME=V fixes one. --shard K/N runs samples [(K-1) n/N, K n/N) of the same study; `ehvalve-sim merge` joins the
shards' montecarlo.json into the study's, identical to one run's.
Writes DIR/montecarlo.json: plant_valve (the base), design_valve, spread {name: [low, high]},
sweep_frequencies_hz, summary [{id, label, experiment, metric, bound, limit, met, runs, pass_rate,
worst_value, worst_run}], all_met, all_pass_rate, runs [{index, sample, all_met, design (with
--design-per-sample: validation, natural_frequency_hz, gain_margin_db, phase_margin_deg,
margins_kept), results [{id, value, met}], experiments {name: metrics}}]; with --worst N,
DIR/worst/run<i>_<experiment>.csv.
)";

// A sample in one line.
[[nodiscard]] inline std::string sample_text(const MonteCarloSpread<double>& spread,
                                             const ValveSample<double>& s) {
  std::string out;
  for (std::size_t k = 0; k < spread.ranges.size() && k < s.values.size(); ++k) {
    if (!(spread.ranges[k].low < spread.ranges[k].high)) continue;
    if (!out.empty()) out += ", ";
    out += spread.ranges[k].name + " " + format(s.values[k], 4);
  }
  return out;
}

struct MonteCarloCommand {
  std::uint64_t runs = 100, seed = 1, points = 30, worst = 0;
  unsigned workers = default_workers();
  ControllerKind kind = ControllerKind::digital;
  double pressure_min = 20, pressure_max = 100;
  bool corners = false, per_sample = false;
  std::vector<std::string> spreads;
  std::string out, shard;
  ValveOptions valves;
  CLI::Option *runs_option = nullptr, *pmin = nullptr, *pmax = nullptr, *spread_option = nullptr,
              *shard_option = nullptr, *out_option = nullptr;
  int result = 0;

  void add(CLI::App& app) {
    CLI::App* c = app.add_subcommand("montecarlo",
                                     "requirement pass rates of a design over a spread of valves");
    c->footer(montecarlo_footer);
    runs_option =
        c->add_option("--runs", runs, "samples, default 100")->transform(whole(1, 1000000));
    c->add_option("--seed", seed, "base seed of the samples and the noise, default 1")
        ->transform(whole(0, 1ULL << 53));
    c->add_option("--jobs", workers,
                  "worker threads, default the cores (results do not depend on it)")
        ->transform(whole(1, 256));
    add_controller(*c, kind, false);
    pmin = c->add_option("--pressure-bar-min", pressure_min, "lowest sampled dp, bar, default 20")
               ->check(real(0, 500, false, "bar"));
    pmax = c->add_option("--pressure-bar-max", pressure_max, "highest sampled dp, bar, default 100")
               ->check(real(0, 500, false, "bar"));
    c->add_flag("--corners", corners,
                "every corner of the spread instead of random samples (2^d runs)")
        ->excludes(runs_option);
    spread_option = c->add_option("--spread", spreads, "NAME=LOW:HIGH or NAME=V ... (see below)");
    c->add_option("--points", points, "the report's sweep points from 1 to 300 Hz, default 30")
        ->transform(whole(2, 1000));
    c->add_option("--worst", worst, "write the traces of the N worst valves")
        ->transform(whole(0, 100));
    shard_option =
        c->add_option("--shard", shard, "K/N: the K-th of N disjoint slices of the study");
    out_option = c->add_option("--out", out, "output directory");
    valves.add(*c, true);
    c->add_flag("--design-per-sample", per_sample, "design each valve's controller from that valve")
        ->excludes("--design-valve")
        ->excludes("--design-pressure-bar");
    c->callback([this] { result = run(); });
  }

  [[nodiscard]] bool read_spread(MonteCarloSpread<double>& spread, std::string& error) const {
    if (pmin->count() > 0 || pmax->count() > 0) {
      if (pressure_max < pressure_min) {
        error = typed(pmax) + " is below --pressure-bar-min " + format(pressure_min);
        return false;
      }
      (void)spread.set("pressure_bar", pressure_min, pressure_max);
    }
    std::set<std::string> seen;
    for (const std::string& token : spreads) {
      const std::size_t eq = token.find('=');
      const std::string name = token.substr(0, eq);
      const std::string range = eq == std::string::npos ? "" : token.substr(eq + 1);
      const std::size_t colon = range.find(':');
      const auto lo = parse_number(range.substr(0, colon));
      const auto hi = colon == std::string::npos ? lo : parse_number(range.substr(colon + 1));
      if (!lo || !hi) {
        error = "--spread " + token + ": not NAME=LOW:HIGH or NAME=VALUE with finite numbers";
        return false;
      }
      if (!seen.insert(name).second) {
        error = "--spread " + token + ": " + name + " is given twice";
        return false;
      }
      if ((name == "pressure_bar") && (pmin->count() > 0 || pmax->count() > 0)) {
        error = "--spread " + token + " conflicts with --pressure-bar-min/--pressure-bar-max";
        return false;
      }
      if (*hi < *lo) {
        error = "--spread " + token + ": the high end is below the low end";
        return false;
      }
      if (const ValveField<double>* f = find_valve_field<double>(name);
          f != nullptr && f->kind == FieldKind::count) {
        error = "--spread " + token + ": " + name +
                " is a whole number of the loop's timing, not spread (give --substeps)";
        return false;
      }
      if (!spread.set(name, *lo, *hi)) {
        error = "--spread " + token + ": unknown name " + name +
                " (a name of --help or a valve key path of ehvalve-design valve --json)";
        return false;
      }
    }
    return true;
  }

  [[nodiscard]] int run() const {
    std::string error;
    ValveParams<double> base, design;
    if (!valves.check_controller(kind, error) || !valves.resolve(base, design, error, true))
      return fail(sim_tool, error);
    if (!per_sample && !check_digital_design(design, error, &valves.design_typed))
      return fail(sim_tool, error);
    MonteCarloSpread<double> spread = default_spread<double>(base.inner_loop);
    if (!read_spread(spread, error)) return fail(sim_tool, error);
    if (const Validation v = spread.valid_for(base); !v)
      return fail(sim_tool, std::string("--spread: at an end of the spread ") + v.field + " is " +
                                to_string(v.status));
    std::size_t shard_k = 1, shard_n = 1;
    if (shard_option->count() > 0) {
      const std::size_t slash = shard.find('/');
      const auto k = parse_whole(shard.substr(0, slash));
      const auto n =
          slash == std::string::npos ? std::nullopt : parse_whole(shard.substr(slash + 1));
      if (!k || !n || *k < 1 || *k > *n || *n > 1000000)
        return fail(sim_tool, "--shard '" + shard +
                                  "': expected K/N, whole numbers with 1 <= K <= N <= 1000000");
      shard_k = static_cast<std::size_t>(*k);
      shard_n = static_cast<std::size_t>(*n);
    }
    std::size_t free = 0;
    for (const auto& r : spread.ranges) free += r.low < r.high ? 1 : 0;
    if (corners && free > 16)
      return fail(sim_tool, "--corners: " + std::to_string(free) +
                                " values of non-zero width give 2^" + std::to_string(free) +
                                " runs (at most 16; fix some with --spread NAME=V)");
    const std::size_t total = corners ? std::size_t{1} << free : static_cast<std::size_t>(runs);
    const Shard slice = shard_slice(total, shard_k, shard_n);
    if (slice.count == 0)
      return fail(sim_tool,
                  "--shard " + shard + ": no sample in this slice of " + std::to_string(total));
    const MonteCarloPlan plan = requirement_plan(static_cast<std::size_t>(points));
    double run_s = 0;  // one run of the study: its experiments and sweep points
    for (const ExperimentSpec& e : plan.experiments) run_s += e.duration_s;
    for (std::size_t s = 0; s < plan.sweeps.size(); ++s)
      for (const double f : plan.sweep_frequencies_hz)
        run_s += frequency_point_duration_s(f, base.tick_s);
    if (!check_plant_steps(run_s, base, "a run of the study", error, true))
      return fail(sim_tool, error);
    std::optional<StagedDirectory> dir;
    if (out_option->count() > 0) {
      dir.emplace();
      if (!dir->open(out, error)) return fail(sim_tool, error);
    } else if (worst > 0) {
      return fail(sim_tool, "--worst needs --out");
    }

    std::vector<ValveSample<double>> samples;
    if (corners) {
      const auto all = corner_samples(spread);
      samples.assign(all.begin() + static_cast<std::ptrdiff_t>(slice.first),
                     all.begin() + static_cast<std::ptrdiff_t>(slice.first + slice.count));
    } else {
      samples = draw_samples(spread, seed, slice.count, slice.first);
    }
    MonteCarloStudy<double> study{kind, base, spread, design};
    if (per_sample) study.design.reset();
    const auto started = std::chrono::steady_clock::now();
    const auto elapsed = [&] {
      return std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    };
    // Progress on a terminal only: in a log or a pipe, stderr keeps to the one-line rule.
    const bool progress = ::isatty(STDERR_FILENO) == 1;
    const std::vector<MonteCarloRun> results = run_monte_carlo(
        plan, study, std::span<const ValveSample<double>>(samples), seed, workers,
        [&](std::size_t done, std::size_t n) {
          if (progress)
            std::fprintf(stderr, "\rmontecarlo: %zu/%zu runs, %.1f s", done, n, elapsed());
        });
    if (progress) std::fputc('\n', stderr);
    const double wall_s = elapsed();
    const MonteCarloSummary summary = summarise(results);
    const std::string design_text =
        per_sample ? "per sample: each valve's controller designed from that valve"
                   : "fixed: one controller designed from the design valve at " +
                         format(design.flow.pressure_drop_pa / 1e5) + " bar";

    if (dir) {
      const std::string json = monte_carlo_json(
          spread, plan, std::span<const ValveSample<double>>(samples),
          std::span<const MonteCarloRun>(results), summary,
          [&](JsonWriter& w) {
            w.key("tool").value("ehvalve-sim montecarlo").key("controller").value(to_string(kind));
            w.key("design").value(design_text);
            w.key("sampling").value(corners ? "corners" : "uniform");
            w.key("seed").value(static_cast<double>(seed));
            w.key("study_runs").value(static_cast<double>(total));
            w.key("shard")
                .begin_array()
                .value(static_cast<double>(shard_k))
                .value(static_cast<double>(shard_n))
                .end_array();
            write_valves(w, base, per_sample ? nullptr : &design);
            w.key("workers").value(static_cast<double>(workers)).key("wall_time_s").value(wall_s);
          },
          slice.first);
      if (!write_file_atomically(dir->path() / "montecarlo.json", json, error))
        return fail(sim_tool, error) - 1;
      if (worst > 0 && !write_worst(dir->path(), plan, study, samples, results, slice.first, error))
        return fail(sim_tool, error) - 1;
      if (!dir->commit(error)) return fail(sim_tool, error) - 1;
    }
    std::printf("%s montecarlo: %zu runs (%s%s), %s controller, design %s\n\n%s\n", sim_tool.data(),
                samples.size(), corners ? "corners" : "uniform samples",
                shard_n > 1
                    ? (", shard " + std::to_string(shard_k) + "/" + std::to_string(shard_n)).c_str()
                    : "",
                to_string(kind), design_text.c_str(), monte_carlo_table(summary).c_str());
    std::vector<std::size_t> worst_runs;
    for (std::size_t k = 0; k < requirements.size(); ++k) {
      const RequirementSummary& s = summary.by_requirement[k];
      if (s.met < s.runs &&
          std::find(worst_runs.begin(), worst_runs.end(), s.worst_run) == worst_runs.end())
        worst_runs.push_back(s.worst_run);
    }
    std::sort(worst_runs.begin(), worst_runs.end());
    for (const std::size_t i : worst_runs)
      std::printf("run %zu: %s\n", slice.first + i, sample_text(spread, samples[i]).c_str());
    if (per_sample && kind == ControllerKind::digital) {
      std::size_t kept = 0, invalid = 0;
      for (const MonteCarloRun& r : results) {
        if (r.design && !r.design->validation) ++invalid;
        if (r.design && r.design->validation && r.design->margins_kept) ++kept;
      }
      std::printf(
          "designs per sample: %zu of %zu keep GM >= 6 dB and PM >= 35 deg, %zu miss "
          "them, %zu have no valid design (runs[].design)\n",
          kept, results.size(), results.size() - kept - invalid, invalid);
      if (invalid > 0)
        warn("warning: " + std::to_string(invalid) + " of " + std::to_string(results.size()) +
             " samples have no valid design of their own (runs[].design.validation); their runs "
             "use the nearest, which the tools refuse for a single valve");
    }
    std::printf("%zu runs on %u threads in %.2f s%s%s\n", samples.size(), workers, wall_s,
                dir ? "; " : "",
                dir ? (dir->final_path() / "montecarlo.json").string().c_str() : "");
    return 0;
  }

  // The traces of the `worst` runs with the most requirements not met (ties: the lower index).
  [[nodiscard]] bool write_worst(const fs::path& dir, const MonteCarloPlan& plan,
                                 const MonteCarloStudy<double>& study,
                                 const std::vector<ValveSample<double>>& samples,
                                 const std::vector<MonteCarloRun>& results, std::size_t first,
                                 std::string& error) const {
    std::vector<std::size_t> order(results.size());
    std::vector<std::size_t> failed(results.size());
    for (std::size_t i = 0; i < results.size(); ++i) {
      order[i] = i;
      for (const Verdict& v : results[i].verdicts) failed[i] += v.met ? 0 : 1;
    }
    std::stable_sort(order.begin(), order.end(),
                     [&](std::size_t a, std::size_t b) { return failed[a] > failed[b]; });
    order.resize(std::min<std::size_t>(order.size(), static_cast<std::size_t>(worst)));
    fs::create_directory(dir / "worst");
    for (const std::size_t i : order) {
      const ValveParams<double> valve = sampled_valve(study.base, study.spread, samples[i]);
      const ValveParams<double> d = study.design ? *study.design : valve;
      const double bar = sample_pressure_bar(study.spread, samples[i], study.base);
      for (const ExperimentSpec& spec : plan.experiments) {
        const ExperimentSetup<double> e{
            valve,
            Reference<double>::from_stroke(spec.waveform, spec.stroke, spec.frequency_hz,
                                           valve.spool.max_position_m),
            spec.duration_s, report_noise_seed(seed, bar, spec.name), d};
        const std::string name =
            "run" + std::to_string(first + i) + "_" + std::string(spec.name) + ".csv";
        if (!write_trace_csv_atomically(dir / "worst" / name, run_experiment(study.kind, e), error))
          return false;
      }
    }
    return true;
  }
};

// ---------------------------------------------------------------------------------------------
// merge: the shards' runs by index, the summary recomputed from their verdicts.

inline constexpr const char* merge_footer = R"(
Joins the montecarlo.json of the shards of one study (same seed, spread, design, sweep and
number of runs; every index exactly once) into DIR/montecarlo.json, with the summary and the
worst runs computed from all runs: the same file as one unsharded run's, but for wall_time_s,
workers and shard.
)";

struct MergeCommand {
  std::vector<std::string> inputs;
  std::string out;
  int result = 0;

  void add(CLI::App& app) {
    CLI::App* c =
        app.add_subcommand("merge", "join the montecarlo.json of --shard runs into the study's");
    c->footer(merge_footer);
    c->add_option("dirs", inputs, "the shards' output directories")
        ->required()
        ->check(CLI::ExistingDirectory);
    c->add_option("--out", out, "output directory")->required();
    c->callback([this] { result = run(); });
  }

  [[nodiscard]] int run() const {
    std::string error;
    std::vector<Json> shards;
    for (const std::string& d : inputs) cli_inputs().emplace_back(d);
    for (const std::string& d : inputs) {
      std::error_code ec;
      if (!fs::is_regular_file(fs::path(d) / "montecarlo.json", ec))
        return fail(sim_tool, d + ": no montecarlo.json (as a regular file)");
      std::ifstream in(fs::path(d) / "montecarlo.json", std::ios::binary);
      if (!in) return fail(sim_tool, d + ": no montecarlo.json");
      std::ostringstream text;
      text << in.rdbuf();
      if (json_depth(text.str()) > max_json_depth)
        return fail(sim_tool, d + "/montecarlo.json: nested deeper than " +
                                  std::to_string(max_json_depth) + " levels");
      try {
        shards.push_back(Json::parse(text.str()));
      } catch (const Json::exception& e) {
        return fail(sim_tool, d + "/montecarlo.json: " + json_message(e));
      }
      if (!shards.back().is_object())
        return fail(sim_tool, d + "/montecarlo.json: not a montecarlo.json of this tool");
    }
    // The study's identity: every field but the shard's own.
    const auto identity = [](Json j) {
      for (const char* k :
           {"runs", "summary", "all_met", "all_pass_rate", "shard", "workers", "wall_time_s"})
        j.erase(k);
      return j;
    };
    const Json study = identity(shards.front());
    if (!study.contains("study_runs"))
      return fail(sim_tool, inputs.front() + ": not a montecarlo.json of this tool");
    for (std::size_t i = 1; i < shards.size(); ++i)
      if (identity(shards[i]) != study)
        return fail(sim_tool, inputs[i] + ": a shard of another study");
    if (!study["study_runs"].is_number_unsigned())
      return fail(sim_tool, inputs.front() + ": study_runs is not a whole number");
    const auto total = study["study_runs"].get<std::size_t>();
    std::map<std::size_t, Json> by_index;
    std::map<std::size_t, MonteCarloRun> parsed;
    std::size_t s = 0;  // the shard being read, for messages
    try {
      for (; s < shards.size(); ++s) {
        for (const Json& run : shards[s].at("runs")) {
          const Json& index = run.at("index");
          if (!index.is_number_unsigned())
            return fail(sim_tool,
                        inputs[s] + ": a run's index " + index.dump() + " is not a whole number");
          const auto i = index.get<std::size_t>();
          if (i >= total || !by_index.emplace(i, run).second)
            return fail(sim_tool, inputs[s] + ": run " + std::to_string(i) +
                                      " is out of the study or given twice");
          MonteCarloRun& r = parsed[i];
          r.all_met = run.at("all_met").get<bool>();
          const Json& results = run.at("results");
          if (!results.is_array() || results.size() != requirements.size())
            return fail(sim_tool, inputs[s] + ": run " + std::to_string(i) + " does not hold " +
                                      std::to_string(requirements.size()) + " results");
          for (std::size_t k = 0; k < requirements.size(); ++k) {
            const Json& v = results.at(k);
            if (v.at("id").get<std::string>() != requirements[k].id)
              return fail(sim_tool, inputs[s] + ": results out of Table 3's order");
            if (!v.at("value").is_null()) r.verdicts[k].value = v.at("value").get<double>();
            r.verdicts[k].met = v.at("met").get<bool>();
          }
        }
      }
    } catch (const Json::exception& e) {
      return fail(sim_tool, inputs[s] + "/montecarlo.json: not a montecarlo.json of this tool (" +
                                json_message(e) + ")");
    }
    if (by_index.size() != total)
      return fail(sim_tool, "the shards hold " + std::to_string(by_index.size()) +
                                " of the study's " + std::to_string(total) + " runs");
    std::vector<MonteCarloRun> runs;  // in index order, as one unsharded run holds them
    for (auto& entry : parsed) runs.push_back(std::move(entry.second));
    const MonteCarloSummary summary = summarise(runs);
    // The one-run file: the same writer, from the study's fields and the runs as they are.
    JsonWriter json;
    json.begin_object();
    for (const auto& [key, value] : shards.front().items()) {
      if (key == "shard") {
        json.key("shard").begin_array().value(1.0).value(1.0).end_array();
      } else if (key == "workers" || key == "wall_time_s") {
        json.key(key).null();
      } else if (key == "summary") {
        write_summary(json, summary);  // all_met and all_pass_rate with it
      } else if (key == "all_met" || key == "all_pass_rate") {
        continue;  // written by write_summary, which follows "summary" as in one run's file
      } else if (key == "runs") {
        json.key("runs").begin_array();
        for (const auto& [i, run] : by_index) json.raw(run.dump());
        json.end_array();
      } else {
        json.key(key).raw(value.dump());
      }
    }
    json.end_object();
    StagedDirectory dir;
    if (!dir.open(out, error) ||
        !write_file_atomically(dir.path() / "montecarlo.json", json.str() + "\n", error) ||
        !dir.commit(error))
      return fail(sim_tool, error);
    std::printf("%s merge: %zu runs from %zu shards\n\n%s\n", sim_tool.data(), runs.size(),
                shards.size(), monte_carlo_table(summary).c_str());
    return 0;
  }
};

}  // namespace ehvalve::cli
