// The report's experiment set (docs/MODEL.md §6) at each controller and pressure, the requirements
// of Table 3 with their verdicts, and the report's tables and report.json. Host-side.
#pragma once
#include <algorithm>
#include <array>
#include <atomic>
#include <charconv>
#include <cmath>
#include <complex>
#include <concepts>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <system_error>
#include <thread>
#include <type_traits>
#include <vector>

#include <ehvalve/baseline/analog_design.hpp>
#include <ehvalve/baseline/analog_pidd2.hpp>
#include <ehvalve/baseline/tustin_pidd2.hpp>
#include <ehvalve/design/digital_response.hpp>
#include <ehvalve/design/gain_design.hpp>
#include <ehvalve/plant/valve.hpp>
#include <ehvalve/sim/closed_loop.hpp>
#include <ehvalve/sim/host_io.hpp>
#include <ehvalve/sim/json.hpp>
#include <ehvalve/sim/metrics.hpp>
#include <ehvalve/sim/reference.hpp>

namespace ehvalve {

// ---------------------------------------------------------------------------------------------
// The report's experiment set (docs/MODEL.md §6) at each controller and pressure, and Table 3.

// A time-domain experiment at 10 Hz; `spectrum` keeps the residual's Welch PSD (Fig. 13).
struct ExperimentSpec {
  std::string_view name;
  Waveform waveform;
  double stroke;  // fraction of 2·X_max peak to peak (amplitude stroke·X_max)
  double frequency_hz;
  double duration_s;
  bool spectrum;
};

// Fig. 9 (square_50), Fig. 10 (triangle_70), Table 3's 100 % delay (triangle_100) and 5 % sine
// delay (sine_5), the delays the sweeps' phase is compared with (sine_5, sine_90), and Fig. 13's
// shapes (square_50, triangle_70, sine_70) over 1 s after the first period for the PSD.
inline constexpr std::array<ExperimentSpec, 6> report_experiments = {{
    {"square_50", Waveform::square, 0.5, 10, 1.1, true},
    {"triangle_70", Waveform::triangle, 0.7, 10, 1.1, true},
    {"sine_70", Waveform::sine, 0.7, 10, 1.1, true},
    {"triangle_100", Waveform::triangle, 1.0, 10, 0.5, false},
    {"sine_5", Waveform::sine, 0.05, 10, 0.5, false},
    {"sine_90", Waveform::sine, 0.9, 10, 0.5, false},
}};

// Figs. 11-12: sine responses at 5 % and 90 % stroke; the delay-like phase is judged against the
// delay of the 10 Hz sine at the same stroke.
struct SweepSpec {
  std::string_view name;
  double stroke;
  std::string_view delay_experiment;
};

inline constexpr std::array<SweepSpec, 2> report_sweeps = {
    {{"sweep_5", 0.05, "sine_5"}, {"sweep_90", 0.9, "sine_90"}}};

inline constexpr std::array<double, 2> report_pressures_bar = {20, 100};

// Welch segment for the residual PSDs: 2048 ticks, 4.9 Hz resolution, 8 segments in 1 s.
inline constexpr std::size_t residual_psd_segment = 2048;

// One row of report.json: an experiment's figures on the true and on the measured position.
struct Row {
  ControllerKind controller;
  double pressure_bar;
  std::string experiment;
  Metrics metrics;
  Metrics measured;  // empty for a sweep
};

[[nodiscard]] inline const Row* find_row(std::span<const Row> rows, ControllerKind controller,
                                         double pressure_bar, std::string_view experiment) {
  for (const Row& r : rows) {
    if (r.controller == controller && !(r.pressure_bar < pressure_bar) &&
        !(r.pressure_bar > pressure_bar) && r.experiment == experiment) {
      return &r;
    }
  }
  return nullptr;
}

enum class Bound : std::uint8_t { at_most, at_least };

// A line of Table 3 (docs/MODEL.md §5): `metric` of `experiment` against `limit` (SI), shown times
// `scale` in the label's unit.
struct Requirement {
  std::string_view id;
  std::string_view label;
  std::string_view experiment;
  std::string_view metric;
  Bound bound;
  double limit;
  double scale;
};

inline constexpr std::array<Requirement, 13> requirements = {{
    {"delay_100", "delay, 100 % triangle 10 Hz <= 5 ms", "triangle_100", "delay_s", Bound::at_most,
     5e-3, 1e3},
    {"delay_70", "delay, 70 % triangle 10 Hz <= 3.5 ms", "triangle_70", "delay_s", Bound::at_most,
     3.5e-3, 1e3},
    {"delay_5", "delay, 5 % sine 10 Hz <= 3.5 ms", "sine_5", "delay_s", Bound::at_most, 3.5e-3,
     1e3},
    {"residual_max_goal", "max |eta|, 70 % triangle <= 10 um (goal)", "triangle_70",
     "residual_max_m", Bound::at_most, 10e-6, 1e6},
    {"residual_max_paper", "max |eta|, 70 % triangle <= 40 um (paper hw)", "triangle_70",
     "residual_max_m", Bound::at_most, 40e-6, 1e6},
    {"residual_rms", "RMS eta, 70 % triangle <= 10 um", "triangle_70", "residual_rms_m",
     Bound::at_most, 10e-6, 1e6},
    {"slew_goal", "slew 10-90 %, 50 % square >= 0.25 m/s (goal)", "square_50", "slew_rate_m_per_s",
     Bound::at_least, 0.25, 1},
    {"slew_paper", "slew 10-90 %, 50 % square >= 0.12 m/s (paper hw)", "square_50",
     "slew_rate_m_per_s", Bound::at_least, 0.12, 1},
    {"small_signal_magnitude", "5 % sine |X/R| 1-100 Hz within +-1 dB", "sweep_5",
     "max_magnitude_deviation_db", Bound::at_most, 1, 1},
    {"small_signal_phase", "5 % sine phase delay-like 1-100 Hz (+-10 deg)", "sweep_5", "delay_like",
     Bound::at_least, 1, 1},
    // A current reference a coil can follow (docs/MODEL.md): I_ref less the deliberate dither,
    // less its 1 ms mean.
    {"chatter_70", "chatter, 70 % triangle <= 10 mA RMS", "triangle_70", "current_chatter_a",
     Bound::at_most, 10e-3, 1e3},
    {"chatter_5", "chatter, 5 % sine <= 10 mA RMS", "sine_5", "current_chatter_a", Bound::at_most,
     10e-3, 1e3},
    {"chatter_square", "chatter, 50 % square <= 10 mA RMS", "square_50", "current_chatter_a",
     Bound::at_most, 10e-3, 1e3},
}};

// A measured figure and whether it meets its bound (never met when the figure is missing, nor
// for a delay at the edge of its search interval).
struct Verdict {
  std::optional<double> value;
  bool met = false;
  bool at_bound = false;
};

[[nodiscard]] inline Verdict evaluate(const Requirement& req, const Row* row) {
  Verdict v;
  if (row == nullptr || row->experiment != req.experiment) return v;
  v.value = find_metric(row->metrics, req.metric);
  v.at_bound = req.metric == "delay_s" &&
               find_metric(row->metrics, "delay_at_search_bound").value_or(0) > 0.5;
  if (v.value && !v.at_bound)
    v.met = req.bound == Bound::at_most ? !(*v.value > req.limit) : !(*v.value < req.limit);
  return v;
}

// The comparison with the traditional conversion (docs/MODEL.md §5): `metric` of `experiment` lower
// for the candidate than for the baseline.
struct Comparison {
  std::string_view id;
  std::string_view label;
  std::string_view experiment;
  std::string_view metric;
};

inline constexpr std::array<Comparison, 2> comparisons_with_tustin = {{
    {"delay_below_tustin", "delay, 70 % triangle, below tustin's", "triangle_70", "delay_s"},
    {"residual_below_tustin", "max |eta|, 70 % triangle, below tustin's", "triangle_70",
     "residual_max_m"},
}};

[[nodiscard]] inline Verdict compare(const Comparison& c, const Row* candidate,
                                     const Row* baseline) {
  Verdict v;
  if (candidate == nullptr || baseline == nullptr) return v;
  v.value = find_metric(candidate->metrics, c.metric);
  const std::optional<double> base = find_metric(baseline->metrics, c.metric);
  v.met = v.value && base && *v.value < *base;
  return v;
}

// Figures shown beside the requirements (no verdict), `measured` taken on the measured position.
struct Figure {
  std::string_view label;
  std::string_view experiment;
  std::string_view metric;
  double scale;
  bool measured;
};

inline constexpr std::array<Figure, 20> report_figures = {{
    {"coil voltage RMS, 70 % triangle [V]", "triangle_70", "coil_voltage_rms_v", 1, false},
    {"coil voltage at the supply, 70 % triangle [%]", "triangle_70", "voltage_saturated_share", 100,
     false},
    {"coil voltage at the supply, 50 % square [%]", "square_50", "voltage_saturated_share", 100,
     false},
    {"delay, 50 % square [ms]", "square_50", "delay_s", 1e3, false},
    {"transit 10-90 %, 50 % square [ms]", "square_50", "transit_10_90_s", 1e3, false},
    {"peak |x_dot|, 50 % square [m/s]", "square_50", "peak_velocity_m_per_s", 1, false},
    {"eq. 9 max, 70 % triangle [um]", "triangle_70", "residual_eq9_max_m", 1e6, false},
    {"delay, 70 % triangle, measured x [ms]", "triangle_70", "delay_s", 1e3, true},
    {"max |eta|, 70 % triangle, measured x [um]", "triangle_70", "residual_max_m", 1e6, true},
    {"RMS eta, 70 % sine [um]", "sine_70", "residual_rms_m", 1e6, false},
    {"I_ref min, 70 % triangle [A]", "triangle_70", "i_ref_min_a", 1, false},
    {"I_ref max, 70 % triangle [A]", "triangle_70", "i_ref_max_a", 1, false},
    {"-3 dB, 5 % sine [Hz]", "sweep_5", "bandwidth_3db_hz", 1, false},
    {"-90 deg, 5 % sine [Hz]", "sweep_5", "phase_90_hz", 1, false},
    {"5 % sine phase off the 10 Hz delay, 1-100 Hz [deg]", "sweep_5", "phase_excess_deg", 1, false},
    {"5 % sine phase's nearest delay, 1-100 Hz [ms]", "sweep_5", "phase_fit_delay_s", 1e3, false},
    {"5 % sine phase off that delay [deg]", "sweep_5", "phase_fit_excess_deg", 1, false},
    {"-3 dB, 90 % sine [Hz]", "sweep_90", "bandwidth_3db_hz", 1, false},
    {"-90 deg, 90 % sine [Hz]", "sweep_90", "phase_90_hz", 1, false},
    {"max |dB| 1-100 Hz, 90 % sine [dB]", "sweep_90", "max_magnitude_deviation_db", 1, false},
}};

namespace experiments_detail {
[[nodiscard]] inline std::string number_text(std::optional<double> v, double scale) {
  if (!v) return "n/a";
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.3g", *v * scale);
  return buffer;
}

[[nodiscard]] inline std::string padded(std::string_view s, std::size_t width) {
  std::string out(s);
  // A cell wider than its column still ends in a space, so the next one stays apart.
  out.append(out.size() < width ? width - out.size() : 1, ' ');
  return out;
}

// Rows of cells, the first of each its label, laid out in columns as wide as their widest cell
// and a space (a label column at least `label_width`, the others `cell_width`), so that a figure
// wider than its column ("1.09e+03 not met") moves the column instead of the next cell.
[[nodiscard]] inline std::string laid_out(const std::vector<std::vector<std::string>>& rows,
                                          std::size_t label_width, std::size_t cell_width) {
  std::vector<std::size_t> width;
  for (const auto& row : rows)
    for (std::size_t c = 0; c < row.size(); ++c) {
      if (width.size() <= c) width.push_back(c == 0 ? label_width : cell_width);
      width[c] = std::max(width[c], row[c].size() + 1);
    }
  std::string out;
  for (const auto& row : rows) {
    for (std::size_t c = 0; c < row.size(); ++c) out += padded(row[c], width[c]);
    out += '\n';
  }
  return out;
}

// The two header rows (controller, pressure) of a table titled `title`.
[[nodiscard]] inline std::vector<std::vector<std::string>> table_header(
    std::string_view title, std::span<const ControllerKind> controllers,
    std::span<const double> pressures_bar) {
  std::vector<std::string> line1{std::string(title)}, line2{""};
  for (const ControllerKind c : controllers) {
    for (const double p : pressures_bar) {
      line1.emplace_back(to_string(c));
      char buffer[32];
      std::snprintf(buffer, sizeof buffer, "%g bar", p);
      line2.emplace_back(buffer);
    }
  }
  return {line1, line2};
}
}  // namespace experiments_detail

// Table 3 as text: one line per requirement, one column per controller and
// pressure, each cell the figure on the true position and "met" or "not met"; then the
// comparisons of the digital controller with the Tustin conversion.
[[nodiscard]] inline std::string requirements_table(std::span<const Row> rows,
                                                    std::span<const ControllerKind> controllers,
                                                    std::span<const double> pressures_bar) {
  auto table =
      experiments_detail::table_header("requirement (Table 3)", controllers, pressures_bar);
  for (const Requirement& req : requirements) {
    std::vector<std::string> line{std::string(req.label)};
    for (const ControllerKind c : controllers) {
      for (const double p : pressures_bar) {
        const Verdict v = evaluate(req, find_row(rows, c, p, req.experiment));
        const std::string figure = req.metric == "delay_like"
                                       ? (v.value ? (v.met ? "yes" : "no") : "n/a")
                                       : experiments_detail::number_text(v.value, req.scale);
        line.push_back(figure + (v.met ? " met" : v.at_bound ? " not met (at bound)" : " not met"));
      }
    }
    table.push_back(std::move(line));
  }
  for (const Comparison& cmp : comparisons_with_tustin) {
    std::vector<std::string> line{std::string(cmp.label) + " (digital)"};
    for (const ControllerKind c : controllers) {
      for (const double p : pressures_bar) {
        if (c != ControllerKind::digital) {
          line.emplace_back("-");
          continue;
        }
        const Verdict v = compare(cmp, find_row(rows, c, p, cmp.experiment),
                                  find_row(rows, ControllerKind::tustin, p, cmp.experiment));
        line.emplace_back(v.met ? "met" : "not met");
      }
    }
    table.push_back(std::move(line));
  }
  return experiments_detail::laid_out(table, 52, 14);
}

// The other figures, same columns, numbers only.
[[nodiscard]] inline std::string figures_table(std::span<const Row> rows,
                                               std::span<const ControllerKind> controllers,
                                               std::span<const double> pressures_bar) {
  auto table = experiments_detail::table_header("other figures (true position unless said)",
                                                controllers, pressures_bar);
  for (const Figure& f : report_figures) {
    std::vector<std::string> line{std::string(f.label)};
    for (const ControllerKind c : controllers) {
      for (const double p : pressures_bar) {
        const Row* row = find_row(rows, c, p, f.experiment);
        const std::optional<double> v =
            row ? find_metric(f.measured ? row->measured : row->metrics, f.metric) : std::nullopt;
        line.push_back(experiments_detail::number_text(v, f.scale));
      }
    }
    table.push_back(std::move(line));
  }
  return experiments_detail::laid_out(table, 52, 14);
}

// report.json's rows and verdicts: {"rows": [{controller, pressure_bar, experiment, metrics…,
// "measured": {…}}], "requirements": [{id, label, experiment, metric, bound, limit (SI), results:
// [{controller, pressure_bar, value, met}]}], "comparisons": [...]}; `extra` adds top-level fields
// first.
template <class Extra>
[[nodiscard]] std::string report_json(std::span<const Row> rows,
                                      std::span<const ControllerKind> controllers,
                                      std::span<const double> pressures_bar, Extra&& extra) {
  JsonWriter json;
  json.begin_object();
  extra(json);
  json.key("rows").begin_array();
  for (const Row& r : rows) {
    json.begin_object().key("controller").value(to_string(r.controller));
    json.key("pressure_bar").value(r.pressure_bar).key("experiment").value(r.experiment);
    write_metrics(json, r.metrics);
    if (!r.measured.empty()) {
      json.key("measured").begin_object();
      write_metrics(json, r.measured);
      json.end_object();
    }
    json.end_object();
  }
  json.end_array();
  const auto results = [&](auto&& verdict_of) {
    json.key("results").begin_array();
    for (const ControllerKind c : controllers) {
      for (const double p : pressures_bar) {
        const std::optional<Verdict> v = verdict_of(c, p);
        if (!v) continue;
        json.begin_object().key("controller").value(to_string(c)).key("pressure_bar").value(p);
        json.key("value").value(v->value).key("met").value(v->met).end_object();
      }
    }
    json.end_array();
  };
  json.key("requirements").begin_array();
  for (const Requirement& req : requirements) {
    json.begin_object().key("id").value(req.id).key("label").value(req.label);
    json.key("experiment").value(req.experiment).key("metric").value(req.metric);
    json.key("bound")
        .value(req.bound == Bound::at_most ? "at_most" : "at_least")
        .key("limit")
        .value(req.limit);
    results([&](ControllerKind c, double p) {
      return std::optional<Verdict>(evaluate(req, find_row(rows, c, p, req.experiment)));
    });
    json.end_object();
  }
  json.end_array();
  json.key("comparisons").begin_array();
  for (const Comparison& cmp : comparisons_with_tustin) {
    json.begin_object().key("id").value(cmp.id).key("label").value(cmp.label);
    json.key("experiment").value(cmp.experiment).key("metric").value(cmp.metric);
    results([&](ControllerKind c, double p) {
      if (c != ControllerKind::digital) return std::optional<Verdict>();
      return std::optional<Verdict>(
          compare(cmp, find_row(rows, c, p, cmp.experiment),
                  find_row(rows, ControllerKind::tustin, p, cmp.experiment)));
    });
    json.end_object();
  }
  json.end_array();
  json.end_object();
  return json.str() + "\n";
}

}  // namespace ehvalve
