// Monte Carlo robustness of a design as a user ships it: Table 3's requirements (SPEC §5) run on
// valves drawn from a spread of any valve fields (key paths of sim/valve_fields.hpp) and a few
// named factors, by default each with ONE controller designed from the design valve (which never
// learns the sampled valve), optionally each with its own design. Per requirement: the pass
// count, rate, and the worst figure with the run that gave it. Host-side (allocates, threads).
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
#include <ehvalve/sim/valve_fields.hpp>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace ehvalve {

// ---------------------------------------------------------------------------------------------
// The spread and its samples.

// How a spread value acts on the valve: a field set to it (a key path of sim/valve_fields.hpp, or
// a name below for the classic ones), or a factor on the base valve's fields.
enum class SpreadAction : unsigned char { set, friction_scale, mass_scale, spring_scale, pressure_bar };

// The named values besides the key paths. friction_scale multiplies F_c, F_st and sigma2 (as the
// friction-x10 fault does); mass_scale multiplies m at a fixed spring K (f_o moves);
// spring_scale multiplies K at a fixed mass (f_o times its square root); pressure_bar sets dp.
struct SpreadName {
  std::string_view name;
  std::string_view path;  // the field it sets (SpreadAction::set), empty for a factor
  SpreadAction action;
};

inline constexpr std::array<SpreadName, 7> spread_names = {{
    {"lag_time_constant_s", "hysteresis.lag_time_constant_s", SpreadAction::set},
    {"dead_band_width_a", "hysteresis.dead_band_width_a", SpreadAction::set},
    {"sensor_gain_error", "sensor.gain_error", SpreadAction::set},
    {"friction_scale", "", SpreadAction::friction_scale},
    {"mass_scale", "", SpreadAction::mass_scale},
    {"spring_scale", "", SpreadAction::spring_scale},
    {"pressure_bar", "", SpreadAction::pressure_bar},
}};

// One value of the spread, uniform in [low, high] (low == high fixes it). `name` is a spread
// name or a key path; `label` the static text validation names.
template <std::floating_point S>
struct SpreadRange {
  std::string name;
  S low = S(0);
  S high = S(0);
};

// What a spread name does: the action and the key path it sets (nothing for an unknown name).
struct ResolvedSpread {
  SpreadAction action = SpreadAction::set;
  std::string_view path;  // static storage (the table's or spread_names'), "" for a factor
  std::string_view name;  // static storage
};

template <std::floating_point S>
[[nodiscard]] std::optional<ResolvedSpread> resolve_spread(std::string_view name) {
  for (const SpreadName& n : spread_names)
    if (n.name == name) return ResolvedSpread{n.action, n.path, n.name};
  std::string_view path = name;
  if (const std::size_t open = name.find('['); open != std::string_view::npos) path = name.substr(0, open);
  const ValveField<S>* f = find_valve_field<S>(path);
  if (f == nullptr) return std::nullopt;
  ValveParams<S> probe;
  if (valve_number(probe, name) == nullptr) return std::nullopt;  // a count, or a bad index
  return ResolvedSpread{SpreadAction::set, name, f->path};
}

// The spread of issue 7 (tau_a, dead band, dK_s, friction, mass, dp) and of issue 11 (Stribeck
// velocity, phi, spring, current delay, bias current), in this order: a sample's first six
// values are drawn as before the last five were added.
template <std::floating_point S>
[[nodiscard]] std::vector<SpreadRange<S>> default_spread_ranges() {
  return {{"lag_time_constant_s", S(1e-3), S(2e-3)},
          {"dead_band_width_a", S(0.2), S(0.4)},
          {"sensor_gain_error", S(-0.05), S(0.05)},
          {"friction_scale", S(0.5), S(2)},
          {"mass_scale", S(0.8), S(1.2)},
          {"pressure_bar", S(20), S(100)},
          {"friction.stribeck_velocity_m_per_s", S(2.5e-3), S(10e-3)},
          {"spool.force_per_current_n_per_a", S(31.5), S(38.5)},
          {"spring_scale", S(0.8), S(1.2)},
          {"current.delay_s", S(0.1e-3), S(0.3e-3)},
          {"spool.bias_current_a", S(1.35), S(1.65)}};
}

// One valve of the spread: a value per range of the spread, in its order.
template <std::floating_point S>
struct ValveSample {
  std::vector<S> values;
};

template <std::floating_point S>
struct MonteCarloSpread {
  std::vector<SpreadRange<S>> ranges = default_spread_ranges<S>();

  // The spread of zero width at `sample`'s values.
  [[nodiscard]] MonteCarloSpread at(const ValveSample<S>& sample) const {
    MonteCarloSpread out = *this;
    for (std::size_t k = 0; k < ranges.size() && k < sample.values.size(); ++k)
      out.ranges[k].low = out.ranges[k].high = sample.values[k];
    return out;
  }

  // Sets (or adds) the range of `name`; false for an unknown name (spread unchanged).
  [[nodiscard]] bool set(std::string_view name, S low, S high) {
    if (!resolve_spread<S>(name)) return false;
    for (SpreadRange<S>& r : ranges) {
      if (r.name == name) {
        r.low = low;
        r.high = high;
        return true;
      }
    }
    ranges.push_back({std::string(name), low, high});
    return true;
  }

  [[nodiscard]] const SpreadRange<S>* find(std::string_view name) const {
    for (const SpreadRange<S>& r : ranges)
      if (r.name == name) return &r;
    return nullptr;
  }

  // Names the first value that is unknown, not finite or whose low is above its high; the valves
  // are checked by valid_for().
  [[nodiscard]] Validation validate() const {
    for (const SpreadRange<S>& r : ranges) {
      const auto resolved = resolve_spread<S>(r.name);
      if (!resolved) return reject(Status::not_supported, "spread name");
      const char* label = resolved->name.data();
      if (!is_finite(r.low) || !is_finite(r.high)) return reject(Status::not_finite, label);
      if (r.low > r.high) return reject(Status::out_of_range, label);
    }
    return {};
  }

  // validate(), then the two extreme valves (each value monotone in its field, so every sample
  // lies between them) by ValveParams::validate(), which names the valve's field.
  [[nodiscard]] Validation valid_for(const ValveParams<S>& base) const;

  [[nodiscard]] ValveSample<S> lows() const {
    ValveSample<S> s;
    for (const SpreadRange<S>& r : ranges) s.values.push_back(r.low);
    return s;
  }
  [[nodiscard]] ValveSample<S> highs() const {
    ValveSample<S> s;
    for (const SpreadRange<S>& r : ranges) s.values.push_back(r.high);
    return s;
  }
};

// The sample's value of `name`, or nothing.
template <std::floating_point S>
[[nodiscard]] std::optional<S> sample_value(const MonteCarloSpread<S>& spread,
                                            const ValveSample<S>& s, std::string_view name) {
  for (std::size_t k = 0; k < spread.ranges.size() && k < s.values.size(); ++k)
    if (spread.ranges[k].name == name) return s.values[k];
  return std::nullopt;
}

// The sample's dp in bar (the base valve's when the spread does not name it).
template <std::floating_point S>
[[nodiscard]] S sample_pressure_bar(const MonteCarloSpread<S>& spread, const ValveSample<S>& s,
                                    const ValveParams<S>& base) {
  if (const auto bar = sample_value(spread, s, "pressure_bar")) return *bar;
  if (const auto pa = sample_value(spread, s, "flow.pressure_drop_pa")) return *pa / S(1e5);
  return base.flow.pressure_drop_pa / S(1e5);
}

// `base` with the sample's values: fields set first (in the spread's order), then the factors.
template <std::floating_point S>
[[nodiscard]] ValveParams<S> sampled_valve(const ValveParams<S>& base,
                                           const MonteCarloSpread<S>& spread,
                                           const ValveSample<S>& s) {
  ValveParams<S> v = base;
  const std::size_t n = std::min(spread.ranges.size(), s.values.size());
  for (int pass = 0; pass < 2; ++pass) {
    for (std::size_t k = 0; k < n; ++k) {
      const auto r = resolve_spread<S>(spread.ranges[k].name);
      if (!r) continue;
      const S x = s.values[k];
      const bool factor = r->action != SpreadAction::set && r->action != SpreadAction::pressure_bar;
      if (factor != (pass == 1)) continue;
      switch (r->action) {
        case SpreadAction::set:
          if (S* field = valve_number(v, r->path)) *field = x;
          break;
        case SpreadAction::pressure_bar:
          v.flow.pressure_drop_pa = x * S(1e5);
          break;
        case SpreadAction::friction_scale:
          v.friction.coulomb_n *= x;
          v.friction.stiction_n *= x;
          v.friction.viscous_n_s_per_m *= x;
          break;
        case SpreadAction::mass_scale:
          v.spool.mass_kg *= x;
          v.spool.natural_frequency_hz /= std::sqrt(x);  // K = m (2 pi f_o)^2 kept
          break;
        case SpreadAction::spring_scale:
          v.spool.natural_frequency_hz *= std::sqrt(x);  // K times x at the same mass
          break;
      }
    }
  }
  return v;
}

template <std::floating_point S>
Validation MonteCarloSpread<S>::valid_for(const ValveParams<S>& base) const {
  if (const Validation v = validate(); !v) return v;
  if (const Validation v = sampled_valve(base, *this, lows()).validate(); !v) return v;
  return sampled_valve(base, *this, highs()).validate();
}

// Sample `index` of the spread for `seed`: its own stream, so it depends on (seed, index) only,
// never on the order, the number of workers or the shard.
template <std::floating_point S>
[[nodiscard]] ValveSample<S> draw_sample(const MonteCarloSpread<S>& spread, std::uint64_t seed,
                                         std::size_t index) {
  Noise<S> rng(stream_seed(experiment_seed(seed, "montecarlo sample"), index));
  ValveSample<S> s;
  for (const SpreadRange<S>& r : spread.ranges) {
    const S u = rng.uniform();
    s.values.push_back(r.low + (r.high - r.low) * u);
  }
  return s;
}

template <std::floating_point S>
[[nodiscard]] std::vector<ValveSample<S>> draw_samples(const MonteCarloSpread<S>& spread,
                                                       std::uint64_t seed, std::size_t count,
                                                       std::size_t first = 0) {
  std::vector<ValveSample<S>> out;
  out.reserve(count);
  for (std::size_t i = 0; i < count; ++i) out.push_back(draw_sample(spread, seed, first + i));
  return out;
}

// Every corner of the spread: 2^d samples over the d values of non-zero width, bit j of the
// corner's index choosing the high end of the j-th of them.
template <std::floating_point S>
[[nodiscard]] std::vector<ValveSample<S>> corner_samples(const MonteCarloSpread<S>& spread) {
  std::vector<std::size_t> free;
  for (std::size_t k = 0; k < spread.ranges.size(); ++k)
    if (spread.ranges[k].low < spread.ranges[k].high) free.push_back(k);
  std::vector<ValveSample<S>> out(std::size_t{1} << free.size(), spread.lows());
  for (std::size_t c = 0; c < out.size(); ++c)
    for (std::size_t j = 0; j < free.size(); ++j)
      if ((c >> j) & 1U) out[c].values[free[j]] = spread.ranges[free[j]].high;
  return out;
}

// The slice [first, first + count) of `total` samples that shard `k` of `n` (1-based) runs:
// contiguous, disjoint, covering all.
struct Shard {
  std::size_t first = 0;
  std::size_t count = 0;
};
[[nodiscard]] constexpr Shard shard_slice(std::size_t total, std::size_t k, std::size_t n) noexcept {
  const std::size_t lo = total * (k - 1) / n, hi = total * k / n;
  return {lo, hi - lo};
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

// The plant of every run is `base` with the sample's values (sampled_valve). The controller is
// designed once from `design` (a drive as shipped: it never learns the sampled valve, dp
// included) or, with nullopt, from each sample's own plant valve (the per-sample design, for
// comparison).
template <std::floating_point S>
struct MonteCarloStudy {
  ControllerKind kind = ControllerKind::digital;
  ValveParams<S> base{};
  MonteCarloSpread<S> spread{};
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
    const double bar = double(sample_pressure_bar(study.spread, samples[i], nominal));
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
// experiments {name: metrics}}]; run i is sample first_index + i of the study.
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
  json.key("runs").begin_array();
  for (std::size_t i = 0; i < runs.size() && i < samples.size(); ++i) {
    json.begin_object().key("index").value(static_cast<double>(first_index + i)).key("sample");
    write_sample(json, spread, samples[i]);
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
