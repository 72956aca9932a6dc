// Monte Carlo robustness of a design as a user ships it: Table 3's requirements (docs/MODEL.md §5)
// run on valves drawn from a spread of any valve fields (key paths of sim/valve_fields.hpp) and a
// few named factors, by default each with ONE controller designed from the design valve (which
// never learns the sampled valve), optionally each with its own design. Per requirement: the pass
// count, rate, and the worst figure with the run that gave it. Host-side (allocates, threads).
#pragma once
#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <concepts>
#include <cstdint>
#include <cstdio>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <ehvalve/plant/noise.hpp>
#include <ehvalve/sim/experiments.hpp>
#include <ehvalve/sim/json.hpp>
#include <ehvalve/sim/montecarlo_spread.hpp>
#include <ehvalve/sim/valve_fields.hpp>

namespace ehvalve {

// ---------------------------------------------------------------------------------------------
// What one run measures: the report's experiments that Table 3's requirements name.

// The band of Table 3's small-signal requirement (sweep_metrics' default): sweep points above it
// change no verdict, so a run leaves them out.
inline constexpr double small_signal_band_hz = 100;

struct MonteCarloPlan {
  std::vector<ExperimentSpec> experiments;  // time-domain, in the report's order
  std::vector<SweepSpec> sweeps;
  std::vector<double> sweep_frequencies_hz;  // ascending; point i seeded as the report's point i
};

// The report's experiments and sweeps that a requirement names (with each sweep's delay
// experiment), and the report's `sweep_points` frequencies from 1 to 300 Hz up to the band.
[[nodiscard]] inline MonteCarloPlan requirement_plan(std::size_t sweep_points = 30) {
  const auto named = [](std::string_view name) {
    for (const Requirement& r : requirements)
      if (r.experiment == name) return true;
    return false;
  };
  MonteCarloPlan plan;
  for (const SweepSpec& s : report_sweeps)
    if (named(s.name)) plan.sweeps.push_back(s);
  for (const ExperimentSpec& e : report_experiments) {
    bool needed = named(e.name);
    for (const SweepSpec& s : plan.sweeps) needed = needed || s.delay_experiment == e.name;
    if (needed) plan.experiments.push_back(e);
  }
  for (const double f : log_frequencies(1.0, 300.0, sweep_points))
    if (!(f > small_signal_band_hz)) plan.sweep_frequencies_hz.push_back(f);
  return plan;
}

// One run's figures: a Row per experiment and sweep of the plan (the sample's dp as
// pressure_bar), the verdict of each requirement (Table 3's order) and whether all were met.
struct MonteCarloRun {
  std::vector<Row> rows;
  std::array<Verdict, requirements.size()> verdicts{};
  bool all_met = false;
  // The per-sample digital design's verdict (the target and margins it found on this valve);
  // empty for a study with one fixed design or another controller.
  std::optional<DigitalDesignVerdict<double>> design;
};

// The verdicts of `rows` against every requirement.
[[nodiscard]] inline MonteCarloRun judge(std::vector<Row> rows) {
  MonteCarloRun run;
  run.rows = std::move(rows);
  run.all_met = true;
  for (std::size_t k = 0; k < requirements.size(); ++k) {
    const Requirement& req = requirements[k];
    const Row* row = nullptr;
    for (const Row& r : run.rows)
      if (r.experiment == req.experiment) row = &r;
    run.verdicts[k] = evaluate(req, row);
    run.all_met = run.all_met && run.verdicts[k].met;
  }
  return run;
}

// The plant of every run is `base` with the sample's values (sampled_valve). The controller is
// designed once from `design` (a drive as shipped: it never learns the sampled valve, dp
// included) or, with nullopt, from each sample's own plant valve (the per-sample design, for
// comparison). The default spread is that of the base's inner loop, default_spread(base.inner_loop)
// (as `ehvalve-sim montecarlo` builds it): the coil's R, L and U_s on the regulated coil, eq. 1's
// delay on the ideal loop. It follows the base the study is initialised with
// (MonteCarloStudy<S>{.base = v}); a base assigned afterwards leaves it as it was (assign
// default_spread<S>(base.inner_loop) with it).
template <std::floating_point S>
struct MonteCarloStudy {
  ControllerKind kind = ControllerKind::digital;
  ValveParams<S> base{};
  MonteCarloSpread<S> spread = default_spread<S>(base.inner_loop);
  std::optional<ValveParams<S>> design = ValveParams<S>{};
};

// Runs the plan on every sample; the experiments of all runs share one pool of `workers`
// threads, and on_run_done(done, total) is called (under a lock) as each run completes. Results
// depend on (study, samples, seed) only.
template <std::floating_point S, class OnRunDone>
[[nodiscard]] std::vector<MonteCarloRun> run_monte_carlo(const MonteCarloPlan& plan,
                                                         const MonteCarloStudy<S>& study,
                                                         std::span<const ValveSample<S>> samples,
                                                         std::uint64_t seed, unsigned workers,
                                                         OnRunDone&& on_run_done) {
  const ControllerKind kind = study.kind;
  const ValveParams<S>& nominal = study.base;
  const std::size_t n_time = plan.experiments.size();
  const std::size_t n_freq = plan.sweep_frequencies_hz.size();
  const std::size_t per_run = n_time + plan.sweeps.size() * n_freq;
  // Within a run, longest first (the 1 Hz points), so a run's tasks end together.
  std::vector<std::size_t> order(per_run);
  std::vector<double> cost(per_run);
  for (std::size_t t = 0; t < per_run; ++t) {
    order[t] = t;
    cost[t] = t < n_time
                  ? plan.experiments[t].duration_s
                  : frequency_point_duration_s(plan.sweep_frequencies_hz[(t - n_time) % n_freq],
                                               double(nominal.tick_s));
  }
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return cost[a] > cost[b]; });

  std::vector<Metrics> time_metrics(samples.size() * n_time);
  std::vector<FrequencyPoint<S>> points(samples.size() * (per_run - n_time));
  std::vector<std::atomic<std::size_t>> remaining(samples.size());
  for (auto& r : remaining) r.store(per_run);
  std::vector<MonteCarloRun> runs(samples.size());
  std::mutex progress;
  std::size_t done = 0;

  // A run's rows and verdicts once its last task is in: the sweeps' delay from their experiment.
  const auto finish = [&](std::size_t i) {
    const double bar = double(sample_pressure_bar(study.spread, samples[i], nominal));
    std::vector<Row> rows;
    for (std::size_t e = 0; e < n_time; ++e)
      rows.push_back({kind,
                      bar,
                      std::string(plan.experiments[e].name),
                      std::move(time_metrics[i * n_time + e]),
                      {}});
    for (std::size_t s = 0; s < plan.sweeps.size(); ++s) {
      Sweep<S> sweep;
      const auto first =
          points.begin() + static_cast<std::ptrdiff_t>((i * plan.sweeps.size() + s) * n_freq);
      sweep.points.assign(first, first + static_cast<std::ptrdiff_t>(n_freq));
      for (const Row& r : rows)
        if (r.experiment == plan.sweeps[s].delay_experiment)
          if (const auto d = find_metric(r.metrics, "delay_s")) sweep.delay_s = S(*d);
      rows.push_back({kind,
                      bar,
                      std::string(plan.sweeps[s].name),
                      sweep_metrics(sweep, S(small_signal_band_hz)),
                      {}});
    }
    runs[i] = judge(std::move(rows));
    if (!study.design && kind == ControllerKind::digital) {
      // The design its runs used (from the tools' cache, or made again once evicted).
      DigitalDesignVerdict<S> v;
      (void)designed_digital_params(sampled_valve(nominal, study.spread, samples[i]), &v);
      runs[i].design = DigitalDesignVerdict<double>{
          v.validation,
          {},
          {v.margins.gains_valid, v.margins.stable, double(v.margins.gain_margin_db),
           double(v.margins.phase_margin_deg)},
          v.margins_kept};
      runs[i].design->target.natural_frequency_hz = double(v.target.natural_frequency_hz);
    }
    const std::lock_guard<std::mutex> lock(progress);
    on_run_done(++done, samples.size());
  };

  parallel_for(samples.size() * per_run, workers, [&](std::size_t n) {
    const std::size_t i = n / per_run, t = order[n % per_run];
    const ValveSample<S>& sample = samples[i];
    const ValveParams<S> valve = sampled_valve(nominal, study.spread, sample);
    const ValveParams<S> design = study.design ? *study.design : valve;
    const double bar = double(sample_pressure_bar(study.spread, sample, nominal));
    if (t < n_time) {
      const ExperimentSpec& spec = plan.experiments[t];
      const ExperimentSetup<S> e{
          valve,
          Reference<S>::from_stroke(spec.waveform, S(spec.stroke), S(spec.frequency_hz),
                                    valve.spool.max_position_m),
          S(spec.duration_s), report_noise_seed(seed, bar, spec.name), design};
      const Trace<S> trace = run_experiment(kind, e);
      time_metrics[i * n_time + t] = analyse_run(trace, e.reference, valve.tick_s).metrics;
    } else {
      const std::size_t s = (t - n_time) / n_freq, k = (t - n_time) % n_freq;
      const SweepSpec& spec = plan.sweeps[s];
      const auto e = frequency_point_setup(
          valve, S(spec.stroke), S(plan.sweep_frequencies_hz[k]),
          report_noise_seed(seed, bar, std::string(spec.name) + " " + std::to_string(k)), design);
      const Trace<S> trace = run_experiment(kind, e);
      points[(i * plan.sweeps.size() + s) * n_freq + k] = measure_frequency_point(trace, e);
    }
    if (remaining[i].fetch_sub(1) == 1) finish(i);
  });
  return runs;
}

// ---------------------------------------------------------------------------------------------
// Aggregation.

// A requirement over the runs: how many met it, and the worst figure with its run (a run without
// the figure is the worst; ties go to the first run).
struct RequirementSummary {
  std::size_t met = 0;
  std::size_t runs = 0;
  std::optional<double> worst_value;
  std::size_t worst_run = 0;

  [[nodiscard]] double pass_rate() const noexcept {
    return runs > 0 ? static_cast<double>(met) / static_cast<double>(runs) : 0.0;
  }
};

struct MonteCarloSummary {
  std::array<RequirementSummary, requirements.size()> by_requirement{};  // Table 3's order
  std::size_t all_met = 0;
  std::size_t runs = 0;
};

[[nodiscard]] inline MonteCarloSummary summarise(std::span<const MonteCarloRun> runs) {
  MonteCarloSummary out;
  out.runs = runs.size();
  for (std::size_t k = 0; k < requirements.size(); ++k) {
    RequirementSummary& s = out.by_requirement[k];
    const bool at_most = requirements[k].bound == Bound::at_most;
    bool missing = false;
    for (std::size_t i = 0; i < runs.size(); ++i) {
      const Verdict& v = runs[i].verdicts[k];
      ++s.runs;
      if (v.met) ++s.met;
      if (missing) continue;
      const bool worse =
          i == 0 || !v.value || (at_most ? *v.value > *s.worst_value : *v.value < *s.worst_value);
      if (worse) {
        s.worst_value = v.value;
        s.worst_run = i;
        missing = !v.value;
      }
    }
  }
  for (const MonteCarloRun& r : runs)
    if (r.all_met) ++out.all_met;
  return out;
}

// ---------------------------------------------------------------------------------------------
// Output.

template <std::floating_point S>
void write_sample(JsonWriter& json, const MonteCarloSpread<S>& spread, const ValveSample<S>& s) {
  json.begin_object();
  for (std::size_t k = 0; k < spread.ranges.size() && k < s.values.size(); ++k)
    json.key(spread.ranges[k].name).value(double(s.values[k]));
  json.end_object();
}

// One line per requirement: met / runs, the rate, the worst figure (in the label's unit) and its
// run; then all requirements together.
[[nodiscard]] inline std::string monte_carlo_table(const MonteCarloSummary& summary) {
  using experiments_detail::padded;
  constexpr std::size_t label_width = 52, cell = 12;
  std::string out = padded("requirement (Table 3)", label_width) + padded("met", cell) +
                    padded("rate", cell) + padded("worst", cell) + "worst run\n";
  const auto rate = [](std::size_t met, std::size_t runs) {
    char buffer[32];
    std::snprintf(buffer, sizeof buffer, "%.1f %%",
                  runs > 0 ? 100.0 * static_cast<double>(met) / static_cast<double>(runs) : 0.0);
    return std::string(buffer);
  };
  const auto count = [](std::size_t met, std::size_t runs) {
    return std::to_string(met) + "/" + std::to_string(runs);
  };
  for (std::size_t k = 0; k < requirements.size(); ++k) {
    const Requirement& req = requirements[k];
    const RequirementSummary& s = summary.by_requirement[k];
    const std::string worst = req.metric == "delay_like"
                                  ? (s.worst_value ? (*s.worst_value > 0.5 ? "yes" : "no") : "n/a")
                                  : experiments_detail::number_text(s.worst_value, req.scale);
    out += padded(req.label, label_width) + padded(count(s.met, s.runs), cell) +
           padded(rate(s.met, s.runs), cell) + padded(worst, cell) +
           (s.runs > 0 ? std::to_string(s.worst_run) : "-") + "\n";
  }
  out += padded("all requirements", label_width) +
         padded(count(summary.all_met, summary.runs), cell) + rate(summary.all_met, summary.runs) +
         "\n";
  return out;
}

// The summary fields of montecarlo.json: summary [{id, label, experiment, metric, bound, limit,
// met, runs, pass_rate, worst_value, worst_run}], all_met, all_pass_rate; worst_run counts from
// first_index (null where no run gave the metric).
inline void write_summary(JsonWriter& json, const MonteCarloSummary& summary,
                          std::size_t first_index = 0) {
  json.key("summary").begin_array();
  for (std::size_t k = 0; k < requirements.size(); ++k) {
    const Requirement& req = requirements[k];
    const RequirementSummary& s = summary.by_requirement[k];
    json.begin_object().key("id").value(req.id).key("label").value(req.label);
    json.key("experiment").value(req.experiment).key("metric").value(req.metric);
    json.key("bound").value(req.bound == Bound::at_most ? "at_most" : "at_least");
    json.key("limit").value(req.limit).key("met").value(static_cast<double>(s.met));
    json.key("runs").value(static_cast<double>(s.runs)).key("pass_rate").value(s.pass_rate());
    json.key("worst_value").value(s.worst_value);
    json.key("worst_run");
    if (s.runs > 0)
      json.value(static_cast<double>(first_index + s.worst_run));
    else
      json.null();
    json.end_object();
  }
  json.end_array();
  json.key("all_met").value(static_cast<double>(summary.all_met));
  json.key("all_pass_rate")
      .value(summary.runs > 0
                 ? static_cast<double>(summary.all_met) / static_cast<double>(summary.runs)
                 : 0.0);
}

// montecarlo.json: `extra` fields first, then spread {field: [low, high]}, sweep_frequencies_hz,
// summary [{id, label, experiment, metric, bound, limit, met, runs, pass_rate, worst_value,
// worst_run}], all_met, all_pass_rate, runs [{index, sample, all_met, design (per-sample digital
// designs: validation, natural_frequency_hz, gain_margin_db, phase_margin_deg, margins_kept),
// results [{id, value, met}], experiments {name: metrics}}]; run i is sample first_index + i.
template <std::floating_point S, class Extra>
[[nodiscard]] std::string monte_carlo_json(const MonteCarloSpread<S>& spread,
                                           const MonteCarloPlan& plan,
                                           std::span<const ValveSample<S>> samples,
                                           std::span<const MonteCarloRun> runs,
                                           const MonteCarloSummary& summary, Extra&& extra,
                                           std::size_t first_index = 0) {
  JsonWriter json;
  json.begin_object();
  extra(json);
  json.key("spread").begin_object();
  for (const SpreadRange<S>& r : spread.ranges)
    json.key(r.name).begin_array().value(double(r.low)).value(double(r.high)).end_array();
  json.end_object();
  json.key("sweep_frequencies_hz").numbers(plan.sweep_frequencies_hz);
  write_summary(json, summary, first_index);
  json.key("runs").begin_array();
  for (std::size_t i = 0; i < runs.size() && i < samples.size(); ++i) {
    json.begin_object().key("index").value(static_cast<double>(first_index + i)).key("sample");
    write_sample(json, spread, samples[i]);
    json.key("all_met").value(runs[i].all_met);
    if (const auto& d = runs[i].design) {
      json.key("design").begin_object().key("validation");
      if (d->validation)
        json.value("ok");
      else
        json.value(std::string(d->validation.field) + " " + to_string(d->validation.status));
      json.key("natural_frequency_hz").value(d->target.natural_frequency_hz);
      json.key("gain_margin_db").value(d->margins.gain_margin_db);
      json.key("phase_margin_deg").value(d->margins.phase_margin_deg);
      json.key("margins_kept").value(d->margins_kept).end_object();
    }
    json.key("results").begin_array();
    for (std::size_t k = 0; k < requirements.size(); ++k) {
      json.begin_object().key("id").value(requirements[k].id);
      json.key("value").value(runs[i].verdicts[k].value);
      json.key("met").value(runs[i].verdicts[k].met).end_object();
    }
    json.end_array();
    json.key("experiments").begin_object();
    for (const Row& r : runs[i].rows) {
      json.key(r.experiment).begin_object();
      write_metrics(json, r.metrics);
      json.end_object();
    }
    json.end_object().end_object();
  }
  json.end_array();
  json.end_object();
  return json.str() + "\n";
}

}  // namespace ehvalve
