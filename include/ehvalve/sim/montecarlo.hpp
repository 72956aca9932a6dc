// Monte Carlo robustness of a FIXED design (issue 7 item 7): Table 3's requirements (SPEC §5) run
// on valves drawn from a spread of tau_a, dead band, dK_s, friction, mass and dp, each with the
// controller designed for the NOMINAL valve (at the sample's dp, as the report designs per
// pressure), so it measures how one design copes with the valves it meets. Per requirement: the
// pass count, rate, and the worst figure with the run that gave it. Host-side (allocates, threads).
#pragma once
#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <concepts>
#include <cstdint>
#include <cstdio>
#include <ehvalve/plant/noise.hpp>
#include <ehvalve/sim/experiments.hpp>
#include <ehvalve/sim/json.hpp>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace ehvalve {

// ---------------------------------------------------------------------------------------------
// The spread and its samples.

// One valve of the spread: the values that differ from the nominal valve. Friction scales F_c,
// F_st and sigma2 (as the friction-x10 fault does); mass scales m at a fixed spring K (f_o moves).
template <std::floating_point S>
struct ValveSample {
  S lag_time_constant_s = S(1.5e-3);  // tau_a (eq. 6)
  S dead_band_width_a = S(0.3);       // w, total width
  S sensor_gain_error = S(0.005);     // dK_s (eq. 7), unknown to the controller
  S friction_scale = S(1);
  S mass_scale = S(1);
  S pressure_bar = S(20);  // dp of the flow force
};

inline constexpr std::array<std::string_view, 6> sample_field_names = {
    "lag_time_constant_s", "dead_band_width_a", "sensor_gain_error",
    "friction_scale",      "mass_scale",        "pressure_bar"};

template <std::floating_point S>
inline constexpr std::array<S ValveSample<S>::*, 6> sample_fields = {
    &ValveSample<S>::lag_time_constant_s, &ValveSample<S>::dead_band_width_a,
    &ValveSample<S>::sensor_gain_error,   &ValveSample<S>::friction_scale,
    &ValveSample<S>::mass_scale,          &ValveSample<S>::pressure_bar};

// The sample that reproduces `nominal` exactly.
template <std::floating_point S>
[[nodiscard]] constexpr ValveSample<S> nominal_sample(const ValveParams<S>& nominal) noexcept {
  return {nominal.hysteresis.lag_time_constant_s, nominal.hysteresis.dead_band_width_a,
          nominal.sensor.gain_error,              S(1),
          S(1),                                   nominal.flow.pressure_drop_pa / S(1e5)};
}

// `nominal` with the sample's values.
template <std::floating_point S>
[[nodiscard]] ValveParams<S> sampled_valve(const ValveParams<S>& nominal,
                                           const ValveSample<S>& s) noexcept {
  ValveParams<S> v = nominal.at_pressure_bar(s.pressure_bar);
  v.hysteresis.lag_time_constant_s = s.lag_time_constant_s;
  v.hysteresis.dead_band_width_a = s.dead_band_width_a;
  v.sensor.gain_error = s.sensor_gain_error;
  v.friction.coulomb_n *= s.friction_scale;
  v.friction.stiction_n *= s.friction_scale;
  v.friction.viscous_n_s_per_m *= s.friction_scale;
  v.spool.mass_kg *= s.mass_scale;
  v.spool.natural_frequency_hz /= std::sqrt(s.mass_scale);  // K = m (2 pi f_o)^2 kept
  return v;
}

// Each value uniform in [low, high] (issue 7's ranges by default; low == high fixes it).
template <std::floating_point S>
struct MonteCarloSpread {
  ValveSample<S> low{S(1e-3), S(0.2), S(-0.05), S(0.5), S(0.8), S(20)};
  ValveSample<S> high{S(2e-3), S(0.4), S(0.05), S(2), S(1.2), S(100)};

  // The spread of zero width at `s`.
  [[nodiscard]] static constexpr MonteCarloSpread at(const ValveSample<S>& s) noexcept {
    return {s, s};
  }

  // Names the first value that is not finite or whose low is above its high; the valves are
  // checked by valid_for().
  [[nodiscard]] constexpr Validation validate() const noexcept {
    for (std::size_t k = 0; k < sample_fields<S>.size(); ++k) {
      const S lo = low.*sample_fields<S>[k], hi = high.*sample_fields<S>[k];
      if (!is_finite(lo) || !is_finite(hi))
        return reject(Status::not_finite, sample_field_names[k].data());
      if (lo > hi) return reject(Status::out_of_range, sample_field_names[k].data());
    }
    return {};
  }

  // validate(), then the two extreme valves (each value monotone in its field, so every sample
  // lies between them) by ValveParams::validate(), which names the valve's field.
  [[nodiscard]] Validation valid_for(const ValveParams<S>& nominal) const noexcept {
    if (const Validation v = validate(); !v) return v;
    if (const Validation v = sampled_valve(nominal, low).validate(); !v) return v;
    return sampled_valve(nominal, high).validate();
  }
};

// Sets the range of the value named `name` (sample_field_names); an unknown name gives
// Status::not_supported and leaves the spread unchanged.
template <std::floating_point S>
[[nodiscard]] constexpr Status set_range(MonteCarloSpread<S>& spread, std::string_view name, S low,
                                         S high) noexcept {
  for (std::size_t k = 0; k < sample_fields<S>.size(); ++k) {
    if (sample_field_names[k] != name) continue;
    spread.low.*sample_fields<S>[k] = low;
    spread.high.*sample_fields<S>[k] = high;
    return Status::ok;
  }
  return Status::not_supported;
}

// Sample `index` of the spread for `seed`: its own stream, so it depends on (seed, index) only,
// never on the order or the number of workers.
template <std::floating_point S>
[[nodiscard]] ValveSample<S> draw_sample(const MonteCarloSpread<S>& spread, std::uint64_t seed,
                                         std::size_t index) {
  Noise<S> rng(stream_seed(experiment_seed(seed, "montecarlo sample"), index));
  ValveSample<S> s;
  for (const auto field : sample_fields<S>) {
    const S u = rng.uniform();
    s.*field = spread.low.*field + (spread.high.*field - spread.low.*field) * u;
  }
  return s;
}

template <std::floating_point S>
[[nodiscard]] std::vector<ValveSample<S>> draw_samples(const MonteCarloSpread<S>& spread,
                                                       std::uint64_t seed, std::size_t count) {
  std::vector<ValveSample<S>> out;
  out.reserve(count);
  for (std::size_t i = 0; i < count; ++i) out.push_back(draw_sample(spread, seed, i));
  return out;
}

// Every corner of the spread: 2^d samples over the d values of non-zero width, bit j of the
// corner's index choosing the high end of the j-th of them.
template <std::floating_point S>
[[nodiscard]] std::vector<ValveSample<S>> corner_samples(const MonteCarloSpread<S>& spread) {
  std::vector<S ValveSample<S>::*> free;
  for (const auto field : sample_fields<S>)
    if (spread.low.*field < spread.high.*field) free.push_back(field);
  std::vector<ValveSample<S>> out(std::size_t{1} << free.size(), spread.low);
  for (std::size_t c = 0; c < out.size(); ++c)
    for (std::size_t j = 0; j < free.size(); ++j)
      if ((c >> j) & 1U) out[c].*free[j] = spread.high.*free[j];
  return out;
}

// ---------------------------------------------------------------------------------------------
// What one run measures: the report's experiments that Table 3's requirements name.

// The band of Table 3's small-signal requirement (sweep_metrics' default): sweep points above it
// change no verdict, so a run leaves them out.
inline constexpr double small_signal_band_hz = 100;

struct MonteCarloPlan {
  std::vector<ExperimentSpec> experiments;    // time-domain, in the report's order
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

// Runs the plan on every sample, the controller `kind` designed for `nominal` at the sample's dp;
// the experiments of all runs share one pool of `workers` threads, and on_run_done(done, total)
// is called (under a lock) as each run completes. Results depend on (samples, seed) only.
template <std::floating_point S, class OnRunDone>
[[nodiscard]] std::vector<MonteCarloRun> run_monte_carlo(const MonteCarloPlan& plan,
                                                         ControllerKind kind,
                                                         const ValveParams<S>& nominal,
                                                         std::span<const ValveSample<S>> samples,
                                                         std::uint64_t seed, unsigned workers,
                                                         OnRunDone&& on_run_done) {
  const std::size_t n_time = plan.experiments.size();
  const std::size_t n_freq = plan.sweep_frequencies_hz.size();
  const std::size_t per_run = n_time + plan.sweeps.size() * n_freq;
  // Within a run, longest first (the 1 Hz points), so a run's tasks end together.
  std::vector<std::size_t> order(per_run);
  std::vector<double> cost(per_run);
  for (std::size_t t = 0; t < per_run; ++t) {
    order[t] = t;
    cost[t] = t < n_time ? plan.experiments[t].duration_s
                         : frequency_point_duration_s(
                               plan.sweep_frequencies_hz[(t - n_time) % n_freq],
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
    const double bar = double(samples[i].pressure_bar);
    std::vector<Row> rows;
    for (std::size_t e = 0; e < n_time; ++e)
      rows.push_back({kind, bar, std::string(plan.experiments[e].name),
                      std::move(time_metrics[i * n_time + e]), {}});
    for (std::size_t s = 0; s < plan.sweeps.size(); ++s) {
      Sweep<S> sweep;
      const auto first = points.begin() + static_cast<std::ptrdiff_t>(
                                              (i * plan.sweeps.size() + s) * n_freq);
      sweep.points.assign(first, first + static_cast<std::ptrdiff_t>(n_freq));
      for (const Row& r : rows)
        if (r.experiment == plan.sweeps[s].delay_experiment)
          if (const auto d = find_metric(r.metrics, "delay_s")) sweep.delay_s = S(*d);
      rows.push_back({kind, bar, std::string(plan.sweeps[s].name),
                      sweep_metrics(sweep, S(small_signal_band_hz)), {}});
    }
    runs[i] = judge(std::move(rows));
    const std::lock_guard<std::mutex> lock(progress);
    on_run_done(++done, samples.size());
  };

  parallel_for(samples.size() * per_run, workers, [&](std::size_t n) {
    const std::size_t i = n / per_run, t = order[n % per_run];
    const ValveSample<S>& sample = samples[i];
    const ValveParams<S> design = nominal.at_pressure_bar(sample.pressure_bar);
    const ValveParams<S> valve = sampled_valve(nominal, sample);
    const double bar = double(sample.pressure_bar);
    if (t < n_time) {
      const ExperimentSpec& spec = plan.experiments[t];
      const ExperimentSetup<S> e{
          valve,
          Reference<S>::from_stroke(spec.waveform, S(spec.stroke), S(spec.frequency_hz),
                                    valve.spool.max_position_m),
          S(spec.duration_s), report_noise_seed(seed, bar, spec.name)};
      const Trace<S> trace =
          with_controller(kind, design, [&](auto& c) { return run_closed_loop(c, e); });
      time_metrics[i * n_time + t] = analyse_run(trace, e.reference, valve.tick_s).metrics;
    } else {
      const std::size_t s = (t - n_time) / n_freq, k = (t - n_time) % n_freq;
      const SweepSpec& spec = plan.sweeps[s];
      const auto e = frequency_point_setup(
          valve, S(spec.stroke), S(plan.sweep_frequencies_hz[k]),
          report_noise_seed(seed, bar, std::string(spec.name) + " " + std::to_string(k)));
      const Trace<S> trace =
          with_controller(kind, design, [&](auto& c) { return run_closed_loop(c, e); });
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
          i == 0 || !v.value ||
          (at_most ? *v.value > *s.worst_value : *v.value < *s.worst_value);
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
void write_sample(JsonWriter& json, const ValveSample<S>& s) {
  json.begin_object();
  for (std::size_t k = 0; k < sample_fields<S>.size(); ++k)
    json.key(sample_field_names[k]).value(double(s.*sample_fields<S>[k]));
  json.end_object();
}

// One line per requirement: met / runs, the rate, the worst figure (in the label's unit) and its
// run; then all requirements together.
[[nodiscard]] inline std::string monte_carlo_table(const MonteCarloSummary& summary) {
  using experiments_detail::padded;
  constexpr std::size_t label_width = 52, cell = 12;
  std::string out = padded("requirement (SPEC 5, Table 3)", label_width) + padded("met", cell) +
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
    const std::string worst =
        req.metric == "delay_like"
            ? (s.worst_value ? (*s.worst_value > 0.5 ? "yes" : "no") : "n/a")
            : experiments_detail::number_text(s.worst_value, req.scale);
    out += padded(req.label, label_width) + padded(count(s.met, s.runs), cell) +
           padded(rate(s.met, s.runs), cell) + padded(worst, cell) +
           (s.runs > 0 ? std::to_string(s.worst_run) : "-") + "\n";
  }
  out += padded("all requirements", label_width) + padded(count(summary.all_met, summary.runs), cell) +
         rate(summary.all_met, summary.runs) + "\n";
  return out;
}

// montecarlo.json: `extra` fields first, then spread {field: [low, high]}, sweep_frequencies_hz,
// summary [{id, label, experiment, metric, bound, limit, met, runs, pass_rate, worst_value,
// worst_run}], all_met, all_pass_rate, runs [{index, sample, all_met, results [{id, value, met}],
// experiments {name: metrics}}].
template <std::floating_point S, class Extra>
[[nodiscard]] std::string monte_carlo_json(const MonteCarloSpread<S>& spread,
                                           const MonteCarloPlan& plan,
                                           std::span<const ValveSample<S>> samples,
                                           std::span<const MonteCarloRun> runs,
                                           const MonteCarloSummary& summary, Extra&& extra) {
  JsonWriter json;
  json.begin_object();
  extra(json);
  json.key("spread").begin_object();
  for (std::size_t k = 0; k < sample_fields<S>.size(); ++k) {
    json.key(sample_field_names[k]).begin_array();
    json.value(double(spread.low.*sample_fields<S>[k]));
    json.value(double(spread.high.*sample_fields<S>[k])).end_array();
  }
  json.end_object();
  json.key("sweep_frequencies_hz").numbers(plan.sweep_frequencies_hz);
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
      json.value(static_cast<double>(s.worst_run));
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
  json.key("runs").begin_array();
  for (std::size_t i = 0; i < runs.size() && i < samples.size(); ++i) {
    json.begin_object().key("index").value(static_cast<double>(i)).key("sample");
    write_sample(json, samples[i]);
    json.key("all_met").value(runs[i].all_met);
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
