// Monte Carlo robustness (sim/montecarlo.hpp): samples inside the spread, reproducible for a seed
// and drawn by index; corners; the sampled valve; the plan; aggregation on hand-made runs; runs
// independent of the worker count with the nominal design; and a zero-width spread reproducing
// the nominal experiments computed independently through experiments.hpp.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include <ehvalve/sim/montecarlo.hpp>

#include "support/tolerance.hpp"

namespace {

using namespace ehvalve;

bool same_value(std::optional<double> a, std::optional<double> b) {
  return a.has_value() == b.has_value() && (!a || (!(*a < *b) && !(*a > *b)));
}

bool same_metrics(const Metrics& a, const Metrics& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t k = 0; k < a.size(); ++k)
    if (a[k].key != b[k].key || a[k].flag != b[k].flag || !same_value(a[k].value, b[k].value))
      return false;
  return true;
}

bool same_runs(const MonteCarloRun& a, const MonteCarloRun& b) {
  if (a.rows.size() != b.rows.size() || a.all_met != b.all_met) return false;
  for (std::size_t r = 0; r < a.rows.size(); ++r)
    if (a.rows[r].experiment != b.rows[r].experiment ||
        !same_metrics(a.rows[r].metrics, b.rows[r].metrics))
      return false;
  for (std::size_t k = 0; k < requirements.size(); ++k)
    if (a.verdicts[k].met != b.verdicts[k].met ||
        !same_value(a.verdicts[k].value, b.verdicts[k].value))
      return false;
  return true;
}

std::size_t requirement_index(std::string_view id) {
  for (std::size_t k = 0; k < requirements.size(); ++k)
    if (requirements[k].id == id) return k;
  return requirements.size();
}

std::size_t occurrences(const std::string& text, std::string_view what) {
  std::size_t n = 0;
  for (std::size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

}  // namespace

TEMPLATE_TEST_CASE("samples stay inside the spread, cover it, and depend on (seed, index) only",
                   "[montecarlo]", float, double) {
  using S = TestType;
  const MonteCarloSpread<S> spread;
  const std::size_t d = spread.ranges.size();
  REQUIRE(d == 13);
  const std::vector<ValveSample<S>> a = draw_samples(spread, 7, 200);
  REQUIRE(a.size() == 200);
  for (std::size_t k = 0; k < d; ++k) {
    const S lo = spread.ranges[k].low, hi = spread.ranges[k].high;
    S seen_lo = hi, seen_hi = lo;
    for (const ValveSample<S>& s : a) {
      REQUIRE(s.values.size() == d);
      CHECK(s.values[k] >= lo);
      CHECK(s.values[k] <= hi);
      seen_lo = std::min(seen_lo, s.values[k]);
      seen_hi = std::max(seen_hi, s.values[k]);
    }
    // 200 uniform draws all miss an end's tenth with probability 0.9^200 < 1e-9.
    INFO(spread.ranges[k].name);
    CHECK(seen_lo < lo + S(0.1) * (hi - lo));
    CHECK(seen_hi > hi - S(0.1) * (hi - lo));
  }
  const std::vector<ValveSample<S>> again = draw_samples(spread, 7, 200);
  const std::vector<ValveSample<S>> other = draw_samples(spread, 8, 200);
  const std::vector<ValveSample<S>> tail = draw_samples(spread, 7, 50, 150);  // a shard's slice
  std::size_t differ = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const ValveSample<S> alone = draw_sample(spread, 7, i);
    CHECK(again[i].values == a[i].values);
    CHECK(alone.values == a[i].values);
    if (i >= 150) CHECK(tail[i - 150].values == a[i].values);
    for (std::size_t k = 0; k < d; ++k)
      if (other[i].values[k] < a[i].values[k] || other[i].values[k] > a[i].values[k]) ++differ;
  }
  CHECK(differ == a.size() * d);
}

// The default spread acts on the inner loop the plant runs: the regulated coil's R (through its
// temperature), L and supply, eq. 1's delay on the ideal loop; the other values are the same
// names, ranges and draws in both.
TEMPLATE_TEST_CASE(
    "the default spread draws the coil's R, L and supply on the regulated coil, "
    "the delay on the ideal loop",
    "[montecarlo]", float, double) {
  using S = TestType;
  const MonteCarloSpread<S> coil;
  const MonteCarloSpread<S> ideal{default_spread_ranges<S>(InnerLoop::ideal)};
  REQUIRE(ideal.ranges.size() == 11);
  // The first six in their order (the supervision tests' 64 corners), then the shared three.
  const char* first[] = {"lag_time_constant_s",
                         "dead_band_width_a",
                         "sensor_gain_error",
                         "friction_scale",
                         "mass_scale",
                         "pressure_bar",
                         "friction.stribeck_velocity_m_per_s",
                         "spool.force_per_current_n_per_a",
                         "spring_scale"};
  for (std::size_t k = 0; k < 9; ++k) {
    CHECK(coil.ranges[k].name == first[k]);
    CHECK(ideal.ranges[k].name == first[k]);
    CHECK(!(coil.ranges[k].low < ideal.ranges[k].low || coil.ranges[k].low > ideal.ranges[k].low));
    CHECK(!(coil.ranges[k].high < ideal.ranges[k].high ||
            coil.ranges[k].high > ideal.ranges[k].high));
  }
  CHECK(coil.ranges[9].name == "coil.temperature_c");
  CHECK(coil.ranges[10].name == "spool.bias_current_a");
  CHECK(coil.ranges[11].name == "coil.inductance_h");
  CHECK(coil.ranges[12].name == "coil.supply_v");
  CHECK(coil.find("current.delay_s") == nullptr);
  CHECK(ideal.ranges[9].name == "current.delay_s");
  CHECK(ideal.ranges[10].name == "spool.bias_current_a");
  for (const char* name : {"coil.temperature_c", "coil.inductance_h", "coil.supply_v"})
    CHECK(ideal.find(name) == nullptr);
  const ValveParams<S> nominal;
  ValveParams<S> ideal_valve;
  ideal_valve.inner_loop = InnerLoop::ideal;
  CHECK(coil.valid_for(nominal).ok());
  CHECK(ideal.valid_for(ideal_valve).ok());

  // R(ϑ) = R_20·(1 + α·(ϑ - 20 °C)) over -20..100 °C: 2.954..4.592 Ω for the nominal 3.5 Ω.
  const S r20 = nominal.coil.resistance_ohm, alpha = nominal.coil.temperature_coefficient_per_k;
  const S r_low = r20 * (S(1) - S(40) * alpha), r_high = r20 * (S(1) + S(80) * alpha);
  CHECK(r_low == Approx(S(2.954)).epsilon(1e-3));
  CHECK(r_high == Approx(S(4.592)).epsilon(1e-3));
  const S tol = test::relative_tolerance<S>();
  S seen_r_low = r_high, seen_r_high = r_low;
  for (std::size_t i = 0; i < 200; ++i) {
    const ValveSample<S> a = draw_sample(coil, 3, i), b = draw_sample(ideal, 3, i);
    // The shared values are the same draws: 0-8 and the bias current at 10.
    for (const std::size_t k : {0U, 1U, 2U, 3U, 4U, 5U, 6U, 7U, 8U, 10U})
      CHECK(!(a.values[k] < b.values[k] || a.values[k] > b.values[k]));
    const ValveParams<S> v = sampled_valve(nominal, coil, a);
    const S r = v.coil.resistance_at_temperature_ohm();
    CHECK(r >= r_low * (S(1) - tol));
    CHECK(r <= r_high * (S(1) + tol));
    seen_r_low = std::min(seen_r_low, r);
    seen_r_high = std::max(seen_r_high, r);
    CHECK(v.coil.inductance_h >= S(16e-3));
    CHECK(v.coil.inductance_h <= S(24e-3));
    CHECK(v.coil.supply_v >= S(20));
    CHECK(v.coil.supply_v <= S(30));
    // Neither the delay nor the regulator's design values move on the coil.
    CHECK(!(v.current.delay_s < nominal.current.delay_s ||
            v.current.delay_s > nominal.current.delay_s));
    CHECK(!(v.regulator.resistance_ohm < nominal.regulator.resistance_ohm ||
            v.regulator.resistance_ohm > nominal.regulator.resistance_ohm));
    const ValveParams<S> w = sampled_valve(ideal_valve, ideal, b);
    CHECK(w.current.delay_s >= S(0.1e-3) * (S(1) - tol));
    CHECK(w.current.delay_s <= S(0.3e-3) * (S(1) + tol));
    CHECK(!(w.coil.temperature_c < nominal.coil.temperature_c ||
            w.coil.temperature_c > nominal.coil.temperature_c));
  }
  // 200 draws reach within a tenth of each end of R's span (0.9^200 < 1e-9).
  CHECK(seen_r_low < r_low + S(0.1) * (r_high - r_low));
  CHECK(seen_r_high > r_high - S(0.1) * (r_high - r_low));
}

// A library user's study gets the spread `ehvalve-sim montecarlo` builds for the base's inner
// loop (default_spread): the coil's R, L and U_s on the regulated coil, the delay on the ideal.
TEMPLATE_TEST_CASE("a study's default spread follows its base's inner loop", "[montecarlo]", float,
                   double) {
  using S = TestType;
  const auto names = [](const MonteCarloSpread<S>& s) {
    std::vector<std::string> out;
    for (const SpreadRange<S>& r : s.ranges) out.push_back(r.name);
    return out;
  };
  ValveParams<S> ideal_valve;
  ideal_valve.inner_loop = InnerLoop::ideal;
  const MonteCarloStudy<S> coil;
  const MonteCarloStudy<S> ideal{.base = ideal_valve};
  const MonteCarloStudy<S> ideal_by_position{ControllerKind::tustin, ideal_valve};
  CHECK(names(coil.spread) == names(default_spread<S>(InnerLoop::regulated_coil)));
  CHECK(names(ideal.spread) == names(default_spread<S>(InnerLoop::ideal)));
  CHECK(names(ideal_by_position.spread) == names(ideal.spread));
  CHECK(coil.spread.find("coil.temperature_c") != nullptr);
  CHECK(coil.spread.find("current.delay_s") == nullptr);
  REQUIRE(ideal.spread.find("current.delay_s") != nullptr);
  CHECK(ideal.spread.find("coil.temperature_c") == nullptr);
  CHECK(ideal.spread.valid_for(ideal.base).ok());
  // The ideal study's plants move eq. 1's delay over 0.1-0.3 ms; a coil spread left on the
  // ideal base would keep it at 0.2 ms.
  const ValveParams<S> lows = sampled_valve(ideal.base, ideal.spread, ideal.spread.lows());
  const ValveParams<S> highs = sampled_valve(ideal.base, ideal.spread, ideal.spread.highs());
  CHECK(!(lows.current.delay_s < S(0.1e-3) || lows.current.delay_s > S(0.1e-3)));
  CHECK(!(highs.current.delay_s < S(0.3e-3) || highs.current.delay_s > S(0.3e-3)));
  // A spread given explicitly is kept.
  const MonteCarloStudy<S> given{.base = ideal_valve, .spread = MonteCarloSpread<S>{}};
  CHECK(names(given.spread) == names(coil.spread));
}

TEST_CASE("shards are disjoint contiguous slices covering the study", "[montecarlo]") {
  for (const std::size_t total : {1U, 7U, 100U}) {
    for (const std::size_t n : {1U, 2U, 3U, 7U}) {
      std::size_t next = 0;
      for (std::size_t k = 1; k <= n; ++k) {
        const Shard s = shard_slice(total, k, n);
        CHECK(s.first == next);
        next += s.count;
      }
      CHECK(next == total);
    }
  }
}

TEMPLATE_TEST_CASE("the corners are the 2^d distinct ends of the values of non-zero width",
                   "[montecarlo]", float, double) {
  using S = TestType;
  MonteCarloSpread<S> spread;
  CHECK(corner_samples(spread).size() == 8192);
  spread.ranges.resize(6);
  REQUIRE(spread.set("pressure_bar", S(20), S(20)));  // dp fixed: 5 free values
  const std::vector<ValveSample<S>> c = corner_samples(spread);
  REQUIRE(c.size() == 32);
  for (std::size_t i = 0; i < c.size(); ++i) {
    for (std::size_t k = 0; k < spread.ranges.size(); ++k) {
      const S v = c[i].values[k], lo = spread.ranges[k].low, hi = spread.ranges[k].high;
      CHECK(((!(v < lo) && !(v > lo)) || (!(v < hi) && !(v > hi))));
    }
    for (std::size_t j = 0; j < i; ++j) CHECK_FALSE(c[i].values == c[j].values);
  }
}

TEMPLATE_TEST_CASE("a sample changes its fields of the valve only; mass moves f_o and keeps K",
                   "[montecarlo]", float, double) {
  using S = TestType;
  const ValveParams<S> nominal;
  MonteCarloSpread<S> spread;
  spread.ranges.resize(6);
  // The zero-width spread at the nominal values changes nothing.
  const ValveSample<S> at_nominal{{nominal.hysteresis.lag_time_constant_s,
                                   nominal.hysteresis.dead_band_width_a, nominal.sensor.gain_error,
                                   S(1), S(1), S(20)}};
  const ValveParams<S> same = sampled_valve(nominal, spread, at_nominal);
  CHECK(!(same.spool.natural_frequency_hz < nominal.spool.natural_frequency_hz));
  CHECK(!(same.spool.natural_frequency_hz > nominal.spool.natural_frequency_hz));
  CHECK(!(same.flow.pressure_drop_pa < nominal.flow.pressure_drop_pa));
  CHECK(!(same.flow.pressure_drop_pa > nominal.flow.pressure_drop_pa));
  CHECK(!(same.friction.coulomb_n < nominal.friction.coulomb_n));
  CHECK(!(same.friction.coulomb_n > nominal.friction.coulomb_n));

  REQUIRE(spread.set("spool.force_per_current_n_per_a", S(30), S(40)));
  REQUIRE(spread.set("sensor.ripple_amplitude_v[1]", S(0), S(1e-2)));
  REQUIRE(spread.set("spring_scale", S(0.8), S(1.2)));
  const ValveSample<S> s{
      {S(1.9e-3), S(0.37), S(-0.04), S(1.8), S(0.85), S(70), S(33), S(4e-3), S(1.1)}};
  const ValveParams<S> v = sampled_valve(nominal, spread, s);
  const S tol = test::relative_tolerance<S>();
  CHECK(v.hysteresis.lag_time_constant_s == Approx(S(1.9e-3)).epsilon(tol));
  CHECK(v.hysteresis.dead_band_width_a == Approx(S(0.37)).epsilon(tol));
  CHECK(v.sensor.gain_error == Approx(S(-0.04)).epsilon(tol));
  CHECK(v.flow.pressure_drop_pa == Approx(S(70e5)).epsilon(tol));
  CHECK(v.friction.coulomb_n == Approx(S(1.8) * nominal.friction.coulomb_n).epsilon(tol));
  CHECK(v.friction.stiction_n == Approx(S(1.8) * nominal.friction.stiction_n).epsilon(tol));
  CHECK(v.friction.viscous_n_s_per_m ==
        Approx(S(1.8) * nominal.friction.viscous_n_s_per_m).epsilon(tol));
  CHECK(v.spool.mass_kg == Approx(S(0.85) * nominal.spool.mass_kg).epsilon(tol));
  // mass x0.85 at K kept, then K x1.1 at that mass.
  CHECK(v.spool.spring_stiffness_n_per_m() ==
        Approx(S(1.1) * nominal.spool.spring_stiffness_n_per_m()).epsilon(S(4) * tol));
  CHECK(v.spool.force_per_current_n_per_a == Approx(S(33)).epsilon(tol));
  CHECK(v.sensor.ripple_amplitude_v[1] == Approx(S(4e-3)).epsilon(tol));
  CHECK(v.sensor.ripple_amplitude_v[0] ==
        Approx(nominal.sensor.ripple_amplitude_v[0]).epsilon(tol));
  CHECK(v.sensor.gain_v_per_m == Approx(nominal.sensor.gain_v_per_m).epsilon(tol));
  CHECK(v.validate().ok());
  CHECK(sample_pressure_bar(spread, s, nominal) == Approx(S(70)).epsilon(tol));
}

TEST_CASE("the spread's validation names the bad value or the valve field it breaks",
          "[montecarlo]") {
  const ValveParams<double> nominal;
  CHECK(MonteCarloSpread<double>{}.valid_for(nominal).ok());
  MonteCarloSpread<double> s;
  REQUIRE(s.set("friction_scale", 3, 3));  // F_c, F_st and sigma2 together: still valid
  CHECK(s.valid_for(nominal).ok());
  s = {};
  REQUIRE(s.set("mass_scale", 1, std::nan("")));
  CHECK(s.validate().status == Status::not_finite);
  CHECK(std::string(s.validate().field) == "mass_scale");
  s = {};
  REQUIRE(s.set("dead_band_width_a", 0.2, 5));  // above I_max
  CHECK(std::string(s.valid_for(nominal).field) == "hysteresis.dead_band_width_a");
  s = {};
  REQUIRE(s.set("friction.coulomb_n", 0.5, 1.0));  // above the nominal stiction 0.8
  CHECK(std::string(s.valid_for(nominal).field) == "friction.stiction_n");
  s = {};
  CHECK_FALSE(s.set("friction", 1.0, 1.0));
  CHECK_FALSE(s.set("substeps", 1.0, 2.0));  // a count, not a real number
  CHECK_FALSE(s.set("sensor.ripple_amplitude_v[3]", 0, 0));
  CHECK(s.ranges.size() == 13);
  REQUIRE(s.set("lag_time_constant_s", -1e-3, 1e-3));
  CHECK(std::string(s.valid_for(nominal).field) == "hysteresis.lag_time_constant_s");
}

TEST_CASE("a run's plan holds every experiment Table 3 names and the report's points to 100 Hz",
          "[montecarlo]") {
  const MonteCarloPlan plan = requirement_plan();
  for (const Requirement& r : requirements) {
    bool found = false;
    for (const ExperimentSpec& e : plan.experiments) found = found || e.name == r.experiment;
    for (const SweepSpec& s : plan.sweeps) found = found || s.name == r.experiment;
    INFO(r.id);
    CHECK(found);
  }
  for (const SweepSpec& s : plan.sweeps) {
    bool found = false;
    for (const ExperimentSpec& e : plan.experiments) found = found || e.name == s.delay_experiment;
    CHECK(found);
  }
  const std::vector<double> report = log_frequencies(1.0, 300.0, 30);
  REQUIRE(!plan.sweep_frequencies_hz.empty());
  REQUIRE(plan.sweep_frequencies_hz.size() < report.size());
  for (std::size_t i = 0; i < plan.sweep_frequencies_hz.size(); ++i) {
    CHECK(!(plan.sweep_frequencies_hz[i] < report[i]));
    CHECK(!(plan.sweep_frequencies_hz[i] > report[i]));
  }
  CHECK(plan.sweep_frequencies_hz.back() <= small_signal_band_hz);
  CHECK(report[plan.sweep_frequencies_hz.size()] > small_signal_band_hz);
}

TEST_CASE("the summary counts passes and finds the worst figure on hand-made runs",
          "[montecarlo]") {
  // Three runs judged from hand-made rows: delays 1, 6, 6 ms at 100 % (limit 5 ms), slews 0.3,
  // 0.2 m/s and none (limit 0.25 m/s, the goal).
  const auto rows = [](double delay_s, std::optional<double> slew) {
    return std::vector<Row>{
        {ControllerKind::digital, 20, "triangle_100", {{"delay_s", delay_s}}, {}},
        {ControllerKind::digital, 20, "square_50", {{"slew_rate_m_per_s", slew}}, {}}};
  };
  const std::vector<MonteCarloRun> runs = {judge(rows(1e-3, 0.3)), judge(rows(6e-3, 0.2)),
                                           judge(rows(6e-3, std::nullopt))};
  const std::size_t delay = requirement_index("delay_100"), slew = requirement_index("slew_goal"),
                    slew_paper = requirement_index("slew_paper"),
                    rms = requirement_index("residual_rms");
  REQUIRE(rms < requirements.size());
  // judge() is evaluate() on the row the requirement names.
  for (const MonteCarloRun& r : runs) {
    for (std::size_t k = 0; k < requirements.size(); ++k) {
      const Row* row = find_row(r.rows, ControllerKind::digital, 20, requirements[k].experiment);
      const Verdict v = evaluate(requirements[k], row);
      CHECK(r.verdicts[k].met == v.met);
      CHECK(same_value(r.verdicts[k].value, v.value));
    }
    CHECK_FALSE(r.all_met);  // the residual rows are missing
  }
  const MonteCarloSummary s = summarise(runs);
  CHECK(s.runs == 3);
  CHECK(s.all_met == 0);
  CHECK(s.by_requirement[delay].met == 1);
  CHECK(s.by_requirement[delay].runs == 3);
  CHECK(s.by_requirement[delay].pass_rate() == Approx(1.0 / 3));
  CHECK(*s.by_requirement[delay].worst_value == Approx(6e-3));
  CHECK(s.by_requirement[delay].worst_run == 1);  // the first of the tie
  CHECK(s.by_requirement[slew].met == 1);
  CHECK(s.by_requirement[slew_paper].met == 2);
  CHECK_FALSE(s.by_requirement[slew].worst_value.has_value());  // the missing figure is the worst
  CHECK(s.by_requirement[slew].worst_run == 2);
  CHECK(s.by_requirement[rms].met == 0);
  CHECK(s.by_requirement[rms].worst_run == 0);

  // Without the missing one the smallest slew is the worst of an at-least bound.
  const MonteCarloSummary two = summarise(std::span<const MonteCarloRun>(runs).first(2));
  CHECK(*two.by_requirement[slew].worst_value == Approx(0.2));
  CHECK(two.by_requirement[slew].worst_run == 1);

  const std::string table = monte_carlo_table(s);
  for (const Requirement& r : requirements) CHECK(occurrences(table, r.label) == 1);
  CHECK(occurrences(table, "1/3") >= 2);
  CHECK(occurrences(table, "all requirements") == 1);
  const std::vector<ValveSample<double>> samples = draw_samples(MonteCarloSpread<double>{}, 1, 3);
  const std::string json = monte_carlo_json(
      MonteCarloSpread<double>{}, requirement_plan(), std::span<const ValveSample<double>>(samples),
      std::span<const MonteCarloRun>(runs), s, [](JsonWriter&) {});
  CHECK(occurrences(json, "\"index\":") == 3);
  CHECK(occurrences(json, "\"pass_rate\":") == requirements.size());
  CHECK(occurrences(json, "\"sample\":{\"lag_time_constant_s\":") == 3);
}

TEST_CASE("runs do not depend on the worker count; the controller is the nominal design",
          "[montecarlo]") {
  // A cheap plan: the 5 % sine and one 50 Hz sweep point, on three valves of the spread.
  MonteCarloPlan plan = requirement_plan();
  std::erase_if(plan.experiments, [](const ExperimentSpec& e) { return e.name != "sine_5"; });
  plan.sweep_frequencies_hz = {50};
  const ValveParams<double> nominal;
  const std::vector<ValveSample<double>> samples = draw_samples(MonteCarloSpread<double>{}, 3, 3);
  std::vector<std::size_t> progress;
  const MonteCarloStudy<double> study;  // the nominal valve, the nominal design
  const auto one = run_monte_carlo(plan, study, std::span<const ValveSample<double>>(samples), 1, 1,
                                   [&](std::size_t done, std::size_t total) {
                                     CHECK(total == 3);
                                     progress.push_back(done);
                                   });
  const auto three = run_monte_carlo(plan, study, std::span<const ValveSample<double>>(samples), 1,
                                     3, [](std::size_t, std::size_t) {});
  CHECK(progress == std::vector<std::size_t>{1, 2, 3});
  REQUIRE(one.size() == 3);
  REQUIRE(three.size() == 3);
  for (std::size_t i = 0; i < 3; ++i) CHECK(same_runs(one[i], three[i]));

  // Sample 0 by hand: the plant of the sample, the controller of the nominal valve at 20 bar
  // (the sampled dp stays unknown to the design).
  const ValveParams<double> valve = sampled_valve(nominal, study.spread, samples[0]);
  const double bar = sample_pressure_bar(study.spread, samples[0], nominal);
  CHECK(bar > 20);
  const ExperimentSetup<double> e{
      valve, Reference<double>::from_stroke(Waveform::sine, 0.05, 10, valve.spool.max_position_m),
      0.5, report_noise_seed(1, bar, "sine_5")};
  DigitalController<double> fixed = make_digital_controller(nominal);
  const Metrics by_hand = analyse_run(run_closed_loop(fixed, e), e.reference, valve.tick_s).metrics;
  REQUIRE(one[0].rows.front().experiment == "sine_5");
  CHECK(same_metrics(one[0].rows.front().metrics, by_hand));
  // --design-per-sample: the sample's own valve designs the controller.
  MonteCarloStudy<double> own = study;
  own.design.reset();
  const auto per_sample =
      run_monte_carlo(plan, own, std::span<const ValveSample<double>>(samples).first(1), 1, 1,
                      [](std::size_t, std::size_t) {});
  DigitalController<double> exact = make_digital_controller(valve);
  const Metrics redesigned =
      analyse_run(run_closed_loop(exact, e), e.reference, valve.tick_s).metrics;
  CHECK(same_metrics(per_sample[0].rows.front().metrics, redesigned));
  CHECK_FALSE(same_metrics(redesigned, by_hand));
  // Each per-sample run records its own design's verdict; a fixed design records none.
  for (const MonteCarloRun& r : one) CHECK_FALSE(r.design.has_value());
  REQUIRE(per_sample[0].design.has_value());
  DigitalDesignVerdict<double> own_verdict;
  (void)design_digital_controller_params(valve, &own_verdict);
  CHECK(per_sample[0].design->validation.ok());
  CHECK(per_sample[0].design->margins_kept == own_verdict.margins_kept);
  CHECK(per_sample[0].design->target.natural_frequency_hz ==
        Approx(own_verdict.target.natural_frequency_hz).epsilon(0));
  CHECK(per_sample[0].design->margins.phase_margin_deg ==
        Approx(own_verdict.margins.phase_margin_deg).epsilon(0));
  const std::string json = monte_carlo_json(
      MonteCarloSpread<double>{}, plan, std::span<const ValveSample<double>>(samples).first(1),
      std::span<const MonteCarloRun>(per_sample), summarise(per_sample), [](JsonWriter&) {});
  CHECK(json.find(R"("design":{"validation":"ok","natural_frequency_hz":)") != std::string::npos);
}

TEST_CASE("a zero-width spread at the nominal valve reproduces the nominal experiments",
          "[montecarlo]") {
  const ValveParams<double> nominal;
  const MonteCarloPlan plan = requirement_plan();
  MonteCarloStudy<double> study;
  study.spread.ranges.resize(6);
  study.spread = study.spread.at(
      {{nominal.hysteresis.lag_time_constant_s, nominal.hysteresis.dead_band_width_a,
        nominal.sensor.gain_error, 1, 1, 20}});
  const std::vector<ValveSample<double>> samples = draw_samples(study.spread, 5, 2);
  const std::vector<MonteCarloRun> runs =
      run_monte_carlo(plan, study, std::span<const ValveSample<double>>(samples), 1, 2,
                      [](std::size_t, std::size_t) {});
  REQUIRE(runs.size() == 2);

  // The same experiments through experiments.hpp alone, seeded as the report seeds 20 bar.
  std::vector<Row> expected;
  for (const ExperimentSpec& spec : plan.experiments) {
    const ExperimentSetup<double> e{
        nominal,
        Reference<double>::from_stroke(spec.waveform, spec.stroke, spec.frequency_hz,
                                       nominal.spool.max_position_m),
        spec.duration_s, report_noise_seed(1, 20, spec.name)};
    expected.push_back(
        {ControllerKind::digital,
         20,
         std::string(spec.name),
         analyse_run(run_experiment(ControllerKind::digital, e), e.reference, nominal.tick_s)
             .metrics,
         {}});
  }
  for (const SweepSpec& sweep_spec : plan.sweeps) {
    Sweep<double> sweep;
    for (std::size_t k = 0; k < plan.sweep_frequencies_hz.size(); ++k) {
      const auto e = frequency_point_setup(
          nominal, sweep_spec.stroke, plan.sweep_frequencies_hz[k],
          report_noise_seed(1, 20, std::string(sweep_spec.name) + " " + std::to_string(k)));
      sweep.points.push_back(
          measure_frequency_point(run_experiment(ControllerKind::digital, e), e));
    }
    sweep.delay_s = find_metric(
        find_row(expected, ControllerKind::digital, 20, sweep_spec.delay_experiment)->metrics,
        "delay_s");
    expected.push_back(
        {ControllerKind::digital, 20, std::string(sweep_spec.name), sweep_metrics(sweep), {}});
  }
  for (const MonteCarloRun& run : runs) {
    REQUIRE(run.rows.size() == expected.size());
    for (std::size_t r = 0; r < expected.size(); ++r) {
      INFO(expected[r].experiment);
      CHECK(run.rows[r].experiment == expected[r].experiment);
      CHECK(same_metrics(run.rows[r].metrics, expected[r].metrics));
    }
    for (std::size_t k = 0; k < requirements.size(); ++k) {
      const Verdict v = evaluate(requirements[k], find_row(expected, ControllerKind::digital, 20,
                                                           requirements[k].experiment));
      CHECK(run.verdicts[k].met == v.met);
      CHECK(same_value(run.verdicts[k].value, v.value));
    }
  }
  const MonteCarloSummary s = summarise(runs);
  for (const RequirementSummary& r : s.by_requirement) CHECK((r.met == 0 || r.met == 2));
}
