// The experiment layer of ehvalve-sim (sim/experiments.hpp, sim/json.hpp): metrics per reference
// shape on records with a known answer, traces and CSV from short closed-loop runs of every
// controller, the Table 3 verdicts on synthetic figures, determinism of the pool, atomic files.
#include <cmath>
#include <cstddef>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>
#include <string>
#include <unistd.h>
#include <vector>

#include <catch2/catch.hpp>

#include <ehvalve/sim/experiments.hpp>
#include <ehvalve/sim/json.hpp>

namespace {

using namespace ehvalve;

// A record of `ticks` ticks with x(t) = r(t - delay_ticks·T) (+ offset): eq. 8's residual is the
// offset exactly, the delay is delay_ticks·T.
template <class S>
Trace<S> delayed_copy(const Reference<S>& ref, std::size_t ticks, std::size_t delay_ticks, S tick_s,
                      S offset_m = S(0)) {
  Trace<S> t;
  for (std::size_t k = 0; k < ticks; ++k) {
    const S time = static_cast<S>(k) * tick_s;
    const S x =
        (k >= delay_ticks ? ref(static_cast<S>(k - delay_ticks) * tick_s) : S(0)) + offset_m;
    t.record({time, ref(time), x, x, S(1.5), S(1.5), S(0.01), S(0.01)});
  }
  return t;
}

std::vector<std::string_view> keys_of(const Metrics& m) {
  std::vector<std::string_view> k;
  for (const Metric& x : m) k.push_back(x.key);
  return k;
}

bool has_value(const Metrics& m, std::string_view key) { return find_metric(m, key).has_value(); }

}  // namespace

TEMPLATE_TEST_CASE(
    "a run's metrics have every key in order, null where the shape has no such metric",
    "[experiments]", float, double) {
  using S = TestType;
  const S tick = S(1e-4);
  const std::vector<std::string_view> expected(run_metric_keys.begin(), run_metric_keys.end());
  for (const Waveform w : {Waveform::square, Waveform::triangle, Waveform::sine, Waveform::step}) {
    const Reference<S> ref = run_reference(w, S(0.5), S(10), ValveParams<S>{});
    const Trace<S> trace = delayed_copy(ref, 3000, 20, tick);
    const Metrics truth = analyse_run(trace, ref, tick).metrics;
    const Metrics seen = analyse_run(trace, ref, tick, PositionSource::measured).metrics;
    CHECK(keys_of(truth) == expected);
    CHECK(keys_of(seen) == expected);
    const bool periodic = w != Waveform::step,
               smooth = w == Waveform::triangle || w == Waveform::sine;
    CHECK(has_value(truth, "delay_s") == periodic);
    CHECK(has_value(truth, "residual_max_m") == periodic);
    CHECK(has_value(truth, "residual_rms_m") == periodic);
    CHECK(has_value(truth, "residual_eq9_max_m") == smooth);
    CHECK(has_value(truth, "slew_rate_m_per_s") == !smooth);
    CHECK(has_value(truth, "transit_10_90_s") == !smooth);
    CHECK(has_value(truth, "peak_velocity_m_per_s"));
    CHECK_FALSE(has_value(seen, "peak_velocity_m_per_s"));  // the velocity is not measured
    for (const char* k : {"x_min_m", "x_max_m", "i_ref_min_a", "i_ref_max_a"})
      CHECK(has_value(truth, k));
  }
}

TEMPLATE_TEST_CASE("a delayed copy gives its delay and the offset as residual", "[experiments]",
                   float, double) {
  using S = TestType;
  const S tick = S(1e-4), offset = S(3e-6);
  const auto ref = Reference<S>::from_stroke(Waveform::triangle, S(0.7), S(10), S(1.25e-3));
  const Metrics m = analyse_run(delayed_copy(ref, 5000, 30, tick, offset), ref, tick).metrics;
  // Float records the times and the reference to ~1e-7 relative: a nanometre of amplitude.
  const double tol = sizeof(S) < sizeof(double) ? 2e-9 : 1e-12;
  CHECK(*find_metric(m, "delay_s") ==
        Approx(3e-3).margin(sizeof(S) < sizeof(double) ? 1e-7 : 1e-12));
  CHECK(*find_metric(m, "residual_rms_m") == Approx(double(offset)).margin(tol));
  CHECK(*find_metric(m, "residual_max_m") == Approx(double(offset)).margin(tol));
  CHECK(*find_metric(m, "x_max_m") == Approx(0.7 * 1.25e-3 + double(offset)).epsilon(1e-5));
}

TEMPLATE_TEST_CASE("a short closed-loop run of each controller has the trace's columns and length",
                   "[experiments]", float, double) {
  using S = TestType;
  for (const ControllerKind kind : all_controllers) {
    const ValveParams<S> valve;
    const ExperimentSetup<S> e{
        valve, Reference<S>::from_stroke(Waveform::sine, S(0.05), S(50), S(1.25e-3)), S(0.01), 7};
    const Trace<S> trace = run_experiment(kind, e);
    REQUIRE(trace.size() == 100);
    CHECK(trace.t_s[99] == Approx(99e-4).epsilon(1e-5));
    for (const S i : trace.i_ref_a) CHECK((i >= S(0) && i <= valve.current.max_current_a));
    std::istringstream csv(trace_csv(trace));
    std::string line;
    std::getline(csv, line);
    CHECK(line ==
          "t_s,r_m,x_m,y_m,i_ref_a,i_a,v_m_per_s,peak_speed_m_per_s,dither_a,coil_voltage_v");
    std::size_t rows = 0;
    while (std::getline(csv, line)) {
      ++rows;
      CHECK(std::count(line.begin(), line.end(), ',') == 9);
    }
    CHECK(rows == 100);
  }
}

TEST_CASE("the same experiment gives the same trace; another seed another one", "[experiments]") {
  const ValveParams<double> valve;
  ExperimentSetup<double> e{valve,
                            Reference<double>::from_stroke(Waveform::triangle, 0.3, 20, 1.25e-3),
                            0.02, experiment_seed(1, "20bar triangle")};
  const Trace<double> a = run_experiment(ControllerKind::digital, e),
                      b = run_experiment(ControllerKind::digital, e);
  CHECK(a.x_m == b.x_m);
  e.seed = experiment_seed(1, "20bar triangle 2");
  CHECK(run_experiment(ControllerKind::digital, e).y_m != a.y_m);
  CHECK(experiment_seed(1, "a") != experiment_seed(2, "a"));
}

TEST_CASE("the pool's results do not depend on the number of workers", "[experiments]") {
  const ValveParams<double> valve;
  const std::vector<double> f = log_frequencies(20.0, 200.0, 4);
  const auto sweep = [&](unsigned workers) {
    std::vector<FrequencyPoint<double>> out(f.size() * 2);
    parallel_for(out.size(), workers, [&](std::size_t i) {
      const ControllerKind c = i < f.size() ? ControllerKind::tustin : ControllerKind::analog;
      const auto e = frequency_point_setup(valve, 0.05, f[i % f.size()],
                                           experiment_seed(1, std::to_string(i % f.size())));
      out[i] = measure_frequency_point(run_experiment(c, e), e);
    });
    return out;
  };
  const auto one = sweep(1), three = sweep(3);
  for (std::size_t i = 0; i < one.size(); ++i) {
    CHECK(one[i].status == Status::ok);
    CHECK(one[i].magnitude == Approx(three[i].magnitude).epsilon(0).margin(0));
    CHECK(one[i].phase_deg == Approx(three[i].phase_deg).epsilon(0).margin(0));
  }
}

TEST_CASE("a sweep point's record holds the settling time and whole periods", "[experiments]") {
  const double tick = 1e-4;
  for (const double f : {1.0, 7.3, 33.0, 300.0}) {
    const double duration = frequency_point_duration_s(f, tick);
    CHECK(duration >= std::max(0.1, 3 / f) + 1 / f);
    const auto n = static_cast<std::size_t>(std::llround(duration / tick));
    std::vector<double> r(n), x(n);
    for (std::size_t k = 0; k < n; ++k) {
      const double w = 2 * std::numbers::pi * f * static_cast<double>(k) * tick;
      r[k] = std::sin(w);
      x[k] = 0.5 * std::sin(w - 0.3);
    }
    const FrequencyPoint<double> p = frequency_point<double>(r, x, tick, f);
    REQUIRE(p.status == Status::ok);
    CHECK(p.magnitude == Approx(0.5).epsilon(1e-9));
    CHECK(p.phase_deg == Approx(-0.3 * 180 / std::numbers::pi).epsilon(1e-9));
  }
}

TEST_CASE("a pure delay's sweep is flat and delay-like; its crossings are absent",
          "[experiments]") {
  Sweep<double> s;
  const double delay = 2e-3;
  for (const double f : log_frequencies(1.0, 300.0, 40)) {
    s.points.push_back({Status::ok, f, 1.0, std::remainder(-360 * f * delay, 360.0)});
  }
  s.delay_s = delay;
  const Metrics m = sweep_metrics(s);
  CHECK(*find_metric(m, "max_magnitude_deviation_db") == Approx(0).margin(1e-12));
  CHECK(*find_metric(m, "delay_like") > 0.5);
  CHECK(*find_metric(m, "phase_excess_deg") == Approx(0).margin(1e-9));
  CHECK(*find_metric(m, "phase_fit_delay_s") == Approx(delay).margin(1e-12));
  CHECK(*find_metric(m, "phase_fit_excess_deg") == Approx(0).margin(1e-9));
  CHECK_FALSE(find_metric(m, "bandwidth_3db_hz"));
  REQUIRE(find_metric(m, "phase_90_hz"));
  CHECK(*find_metric(m, "phase_90_hz") ==
        Approx(125).epsilon(0.01));  // -90° at 1/(4 tau), interpolated
  s.delay_s = 3e-3;
  CHECK(*find_metric(sweep_metrics(s), "delay_like") < 0.5);
  double top_hz = 0;  // the sweep's last point in the band strays furthest
  for (const auto& q : s.points) top_hz = q.frequency_hz <= 100 ? q.frequency_hz : top_hz;
  CHECK(*find_metric(sweep_metrics(s), "phase_excess_deg") == Approx(360 * top_hz * 1e-3));
  CHECK(*find_metric(sweep_metrics(s), "phase_fit_delay_s") == Approx(delay).margin(1e-12));
  s.delay_s.reset();
  CHECK_FALSE(find_metric(sweep_metrics(s), "delay_like"));
  CHECK_FALSE(find_metric(sweep_metrics(s), "phase_excess_deg"));
  CHECK(find_metric(sweep_metrics(s), "phase_fit_delay_s"));  // needs no 10 Hz run
}

TEST_CASE("the requirement verdicts flip at their limits", "[experiments]") {
  const auto row = [](std::string experiment, Metrics m) {
    return Row{ControllerKind::digital, 20, std::move(experiment), std::move(m), {}};
  };
  const auto by_id = [](std::string_view id) {
    for (const Requirement& r : requirements)
      if (r.id == id) return r;
    FAIL("no requirement " << id);
    return requirements[0];
  };
  const Row fast = row("triangle_70",
                       {{"delay_s", 3.4e-3}, {"residual_max_m", 39e-6}, {"residual_rms_m", 11e-6}});
  const Row slow =
      row("triangle_70",
          {{"delay_s", 3.6e-3}, {"residual_max_m", 9e-6}, {"residual_rms_m", std::nullopt}});
  CHECK(evaluate(by_id("delay_70"), &fast).met);
  CHECK_FALSE(evaluate(by_id("delay_70"), &slow).met);
  CHECK_FALSE(evaluate(by_id("delay_100"), &fast)
                  .value);  // a row of another experiment has no figure for it
  CHECK_FALSE(evaluate(by_id("residual_max_goal"), &fast).met);
  CHECK(evaluate(by_id("residual_max_paper"), &fast).met);
  CHECK(evaluate(by_id("residual_max_goal"), &slow).met);
  CHECK_FALSE(evaluate(by_id("residual_rms"), &fast).met);
  CHECK_FALSE(evaluate(by_id("residual_rms"), &slow).met);  // missing: never met
  CHECK_FALSE(evaluate(by_id("residual_rms"), &slow).value);
  const Row square = row("square_50", {{"slew_rate_m_per_s", 0.2}});
  CHECK_FALSE(evaluate(by_id("slew_goal"), &square).met);
  CHECK(evaluate(by_id("slew_paper"), &square).met);
  const Row flat = row("sweep_5", {{"max_magnitude_deviation_db", 0.9}, {"delay_like", 1.0, true}});
  const Row peaked =
      row("sweep_5", {{"max_magnitude_deviation_db", 1.1}, {"delay_like", 0.0, true}});
  CHECK(evaluate(by_id("small_signal_magnitude"), &flat).met);
  CHECK(evaluate(by_id("small_signal_phase"), &flat).met);
  CHECK_FALSE(evaluate(by_id("small_signal_magnitude"), &peaked).met);
  CHECK_FALSE(evaluate(by_id("small_signal_phase"), &peaked).met);

  Row tustin = slow;
  tustin.controller = ControllerKind::tustin;
  CHECK(compare(comparisons_with_tustin[0], &fast, &tustin).met);
  CHECK_FALSE(compare(comparisons_with_tustin[1], &fast, &tustin).met);

  const std::vector<Row> rows = {fast, square, flat};
  const std::string table = requirements_table(rows, all_controllers, report_pressures_bar);
  for (const Requirement& r : requirements) CHECK(table.find(r.label) != std::string::npos);
  CHECK(table.find("3.4 met") != std::string::npos);
  CHECK(table.find("0.2 not met") != std::string::npos);
  CHECK(table.find("n/a not met") != std::string::npos);  // the other columns have no figures
}

TEST_CASE("report.json has the rows, their measured figures and the verdicts", "[experiments]") {
  std::vector<Row> rows = {
      {ControllerKind::analog, 100, "sine_5", {{"delay_s", 1e-3}}, {{"delay_s", 1.5e-3}}}};
  const std::string json = report_json(rows, all_controllers, report_pressures_bar,
                                       [](JsonWriter& w) { w.key("seed").value(1.0); });
  CHECK(json.starts_with(
      R"({"seed":1,"rows":[{"controller":"analog","pressure_bar":100,"experiment":"sine_5","delay_s":0.001,)"
      R"("measured":{"delay_s":0.0015}}],"requirements":[{"id":"delay_100")"));
  CHECK(json.find(R"({"controller":"analog","pressure_bar":100,"value":0.001,"met":true})") !=
        std::string::npos);
  CHECK(json.find(R"({"controller":"tustin","pressure_bar":20,"value":null,"met":false})") !=
        std::string::npos);
}

TEST_CASE("the JSON writer escapes strings and writes null and booleans", "[experiments]") {
  JsonWriter w;
  w.begin_object().key("a\"b").value("x\\y\n").key("n").value(std::optional<double>());
  w.key("inf")
      .value(INFINITY)
      .key("list")
      .begin_array()
      .value(true)
      .value(0.25)
      .end_array()
      .end_object();
  CHECK(w.str() == R"({"a\"b":"x\\y\u000a","n":null,"inf":null,"list":[true,0.25]})");
  JsonWriter m;
  m.begin_object();
  write_metrics(m, {{"x", 2.0}, {"y", std::nullopt}, {"ok", 1.0, true}, {"no", 0.0, true}});
  m.end_object();
  CHECK(m.str() == R"({"x":2,"y":null,"ok":true,"no":false})");
}

TEST_CASE("files are written whole or not at all; a directory that cannot be made is an error",
          "[experiments]") {
  namespace fs = std::filesystem;
  const fs::path dir =
      fs::temp_directory_path() / ("ehvalve-test-experiments-" + std::to_string(::getpid()));
  std::string error;
  REQUIRE(prepare_directory(dir / "sub", error));
  REQUIRE(write_file_atomically(dir / "sub" / "a.txt", "hello\n", error));
  std::ifstream in(dir / "sub" / "a.txt");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  CHECK(text == "hello\n");
  for (const auto& entry : fs::directory_iterator(dir / "sub"))
    CHECK(entry.path().filename() == "a.txt");
  // A path under a regular file can be neither a directory nor a file's parent.
  CHECK_FALSE(prepare_directory(dir / "sub" / "a.txt" / "deeper", error));
  CHECK(error.find("cannot create directory") != std::string::npos);
  CHECK_FALSE(write_file_atomically(dir / "missing" / "b.txt", "x", error));
  CHECK_FALSE(fs::exists(dir / "missing"));
  fs::remove_all(dir);
}

TEST_CASE("the controller is designed from the design valve, the nominal one by default",
          "[experiments]") {
  ValveParams<double> plant;
  plant.friction.coulomb_n *= 2;
  plant.friction.stiction_n *= 2;
  ExperimentSetup<double> e{
      plant, Reference<double>::from_stroke(Waveform::triangle, 0.7, 10, 1.25e-3), 0.05, 3};
  const Trace<double> nominal_design = run_experiment(ControllerKind::digital, e);
  DigitalController<double> by_hand = make_digital_controller(ValveParams<double>{});
  CHECK(run_closed_loop(by_hand, e).i_ref_a == nominal_design.i_ref_a);
  e.design = plant;
  const Trace<double> own_design = run_experiment(ControllerKind::digital, e);
  DigitalController<double> exact = make_digital_controller(plant);
  CHECK(run_closed_loop(exact, e).i_ref_a == own_design.i_ref_a);
  CHECK(own_design.i_ref_a != nominal_design.i_ref_a);
  // The loop timing is the plant's whatever the design valve says.
  e.design.tick_s = 1e-3;
  e.design.substeps = 3;
  CHECK(e.design_for_loop().tick_s == Approx(plant.tick_s));
  CHECK(e.design_for_loop().substeps == plant.substeps);
}

TEST_CASE("a delay at the edge of the search interval is not met; a band without a point is n/a",
          "[experiments]") {
  const Requirement& delay = requirements[0];
  const Row inside{ControllerKind::digital,
                   20,
                   "triangle_100",
                   {{"delay_s", 1e-3}, {"delay_at_search_bound", 0.0, true}},
                   {}};
  const Row edge{ControllerKind::digital,
                 20,
                 "triangle_100",
                 {{"delay_s", 0.0}, {"delay_at_search_bound", 1.0, true}},
                 {}};
  CHECK(evaluate(delay, &inside).met);
  const Verdict v = evaluate(delay, &edge);
  CHECK_FALSE(v.met);
  CHECK(v.at_bound);
  const std::vector<Row> rows = {edge};
  const std::string table = requirements_table(rows, all_controllers, report_pressures_bar);
  CHECK(table.find("not met (at bound)") != std::string::npos);
  // That cell (digital, 20 bar) is wider than the 14 columns of the others: its column widens,
  // so every line's next column (digital, 100 bar) starts where the header's does.
  std::vector<std::string> lines;
  for (std::size_t at = 0, end; (end = table.find('\n', at)) != std::string::npos; at = end + 1)
    lines.push_back(table.substr(at, end - at));
  REQUIRE(lines.size() > 3);
  const std::size_t start = lines[0].rfind("digital");
  REQUIRE(start != std::string::npos);
  CHECK(lines[0].find("digital") + 14 < start);  // widened
  for (const std::string& line : lines) {
    INFO(line);
    CHECK(line.size() > start);
    CHECK(line[start - 1] == ' ');
    CHECK(line[start] != ' ');
  }
  // A record that lags by more than the search interval: the fit sits on its edge.
  const auto ref = Reference<double>::from_stroke(Waveform::triangle, 0.7, 10, 1.25e-3);
  const Metrics late = analyse_run(delayed_copy(ref, 5000, 150, 1e-4), ref, 1e-4).metrics;
  CHECK(*find_metric(late, "delay_at_search_bound") > 0.5);
  const Metrics fine = analyse_run(delayed_copy(ref, 5000, 30, 1e-4), ref, 1e-4).metrics;
  CHECK(*find_metric(fine, "delay_at_search_bound") < 0.5);

  Sweep<double> above;  // every point above the 100 Hz band
  for (const double f : {150.0, 200.0}) above.points.push_back({Status::ok, f, 1.0, -10.0});
  above.delay_s = 1e-3;
  const Metrics m = sweep_metrics(above);
  CHECK_FALSE(find_metric(m, "max_magnitude_deviation_db").has_value());
  CHECK_FALSE(find_metric(m, "delay_like").has_value());
}

TEST_CASE(
    "the nominal digital loop keeps the report's figures (bounds near them, not at the limits)",
    "[experiments]") {
  // The report's 70 % triangle and 50 % square at 20 bar, seeded as the report seeds them
  // (README, the regulated coil: delay 2.43 ms, max |eta| 29.4 um, RMS 8.92 um, slew 0.303 m/s,
  // chatter 5.4 mA on the triangle and 8.8 mA on the square: the coil-shaped reference, the
  // 1-55 Hz feedforward fit and the small-signal jerk lead of docs/MODEL.md §4.3 moved them from
  // 1.68 ms, 47.7 um, 18.0 um, 0.343 m/s, 7.8 and 60.7 mA).
  const ValveParams<double> valve;
  const auto run = [&](const ExperimentSpec& spec) {
    const ExperimentSetup<double> e{
        valve,
        Reference<double>::from_stroke(spec.waveform, spec.stroke, spec.frequency_hz,
                                       valve.spool.max_position_m),
        spec.duration_s, report_noise_seed(1, 20, spec.name)};
    return analyse_run(run_experiment(ControllerKind::digital, e), e.reference, valve.tick_s)
        .metrics;
  };
  const Metrics triangle = run(report_experiments[1]);
  const Metrics square = run(report_experiments[0]);
  REQUIRE(report_experiments[1].name == "triangle_70");
  REQUIRE(report_experiments[0].name == "square_50");
  CHECK(*find_metric(triangle, "delay_s") == Approx(2.43e-3).epsilon(0.05));
  CHECK(*find_metric(triangle, "residual_max_m") == Approx(29.4e-6).epsilon(0.08));
  CHECK(*find_metric(triangle, "residual_rms_m") == Approx(8.92e-6).epsilon(0.08));
  CHECK(*find_metric(triangle, "delay_at_search_bound") < 0.5);
  CHECK(*find_metric(triangle, "current_chatter_a") < 6e-3);
  CHECK(*find_metric(triangle, "voltage_saturated_share") < 1e-3);
  CHECK(*find_metric(square, "slew_rate_m_per_s") == Approx(0.303).epsilon(0.05));
  CHECK(*find_metric(square, "current_chatter_a") < 9.6e-3);  // a coil follows the steps too
  CHECK(*find_metric(square, "current_chatter_a") > 8.2e-3);
}
