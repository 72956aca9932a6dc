// `ehvalve-design controller`: the feedback transfer function of a position controller (Fig. 6,
// docs/MODEL.md §4.4), from the measured position in volts to I_ref, with every parameter it uses.
#pragma once
#include <cmath>
#include <complex>
#include <cstdio>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include <ehvalve/design/digital_response.hpp>
#include <ehvalve/sim/experiments.hpp>
#include <ehvalve/sim/json.hpp>

#include "sim_common.hpp"
#include "valve_file.hpp"

namespace ehvalve::cli {

namespace detail {

// Every parameter of a controller as (name, value) pairs, SI units.
using Parameters = std::vector<std::pair<std::string, double>>;

inline void add_analog(Parameters& out, const AnalogPidd2Params<double>& p,
                       const std::string& prefix) {
  const std::pair<const char*, double> fields[] = {
      {"feedforward_gain", p.feedforward_gain},
      {"proportional.inner_slope", p.proportional.inner_slope},
      {"proportional.outer_slope", p.proportional.outer_slope},
      {"proportional.knee_v", p.proportional.knee_v},
      {"integral_gain", p.integral_gain},
      {"derivative_gain", p.derivative_gain},
      {"measurement_gain", p.measurement_gain},
      {"resistance_ohm", p.resistance_ohm},
      {"output_limit_v", p.output_limit_v},
      {"integral_time_s", p.integral_time_s},
      {"derivative_lag_s", p.derivative_lag_s},
      {"derivative_lag1_s", p.derivative_lag1_s},
      {"derivative_lag2_s", p.derivative_lag2_s},
      {"derivative_lead1_s", p.derivative_lead1_s},
      {"derivative_lead2_s", p.derivative_lead2_s},
      {"measurement_lag_s", p.measurement_lag_s},
      {"bias_current_a", p.bias_current_a},
      {"max_current_a", p.max_current_a},
      {"sensor_gain_v_per_m", p.sensor_gain_v_per_m},
      {"sensor_bias_v", p.sensor_bias_v},
  };
  for (const auto& [name, value] : fields) out.emplace_back(prefix + name, value);
}

inline void add_digital(Parameters& out, const DigitalControllerParams<double>& p) {
  const auto& g = p.predictor;
  const auto& l = p.law;
  const std::pair<const char*, double> fields[] = {
      {"tick_s", p.tick_s},
      {"input.sensor_gain_v_per_m", p.input.sensor_gain_v_per_m},
      {"input.sensor_bias_v", p.input.sensor_bias_v},
      {"predictor.beta", g.beta},
      {"predictor.l_a", g.l_a},
      {"predictor.l_d", g.l_d[0]},
      {"predictor.m_a", g.m_a},
      {"predictor.m_d", g.m_d[0]},
      {"reference.natural_frequency_hz", p.reference.natural_frequency_hz},
      {"reference.damping_ratio", p.reference.damping_ratio},
      {"reference.max_rate_m_per_s", p.reference.max_rate_m_per_s},
      {"reference.input_time_constant_s", p.reference.input_time_constant_s},
      {"law.bias_current_a", l.bias_current_a},
      {"law.max_current_a", l.max_current_a},
      {"law.length_to_current_a_per_m", l.length_to_current_a_per_m},
      {"law.feedforward", l.feedforward},
      {"law.reference_rate", l.reference_rate},
      {"law.reference_acceleration", l.reference_acceleration},
      {"law.reference_jerk", l.reference_jerk},
      {"law.error_delay_s", l.error_delay_s},
      {"law.integral", l.integral},
      {"law.rate", l.rate},
      {"law.acceleration", l.acceleration},
      {"law.proportional.inner_slope", l.proportional.inner_slope},
      {"law.proportional.outer_slope", l.proportional.outer_slope},
      {"law.proportional.knee_v", l.proportional.knee_v},
      {"law.dead_band.dead_band_width_a", l.dead_band.dead_band_width_a},
      {"law.dead_band.dither.period_ticks", static_cast<double>(l.dead_band.dither.period_ticks)},
      {"law.dead_band.dither.amplitude_a", l.dead_band.dither.amplitude_a},
      {"law.friction.current_a", l.friction.current_a},
      {"law.friction.breakaway_current_a", l.friction.breakaway_current_a},
      {"law.friction.stribeck_velocity_m_per_s", l.friction.stribeck_velocity_m_per_s},
      {"law.friction.velocity_scale_m_per_s", l.friction.velocity_scale_m_per_s},
      {"law.friction.lead_s", l.friction.lead_s},
      {"law.flow_force.current_per_position_a_per_m", l.flow_force.current_per_position_a_per_m},
      {"law.flow_force.lap_m", l.flow_force.lap_m},
      {"law.flow_force.max_opening_m", l.flow_force.max_opening_m},
  };
  for (const auto& [name, value] : fields) out.emplace_back(name, value);
}

}  // namespace detail

struct ControllerCommand {
  ControllerKind kind{};
  std::vector<double> frequencies;
  std::string valve_file;
  double pressure_bar = 0;
  bool json = false;
  CLI::Option *freq_option = nullptr, *pressure_option = nullptr;
  int result = 0;

  void add(CLI::App& app) {
    CLI::App* c = app.add_subcommand(
        "controller",
        "feedback transfer function of the analog, tustin or digital controller (Fig. 6)");
    c->footer(R"(
The feedback transfer function K = -dI_ref/dV_m of a position controller (Fig. 6), in A/V, with
K_p / K_dp linearised at their outer slope, for the nominal valve (plant/valve_params.hpp) or
--valve FILE:
  analog    the analogue PIDD2 of eq. 10, continuous time;
  tustin    the same discretised at T by Tustin (the traditional conversion);
  digital   the EMC digital controller (predictor + eq. 31 law), as designed by
            design_digital_controller_params for the valve at the given pressure.
--json keys: controller, parameters (every value used, SI units, names as in the library's
Params structs), response [{frequency_hz, magnitude (A/V), phase_deg}]; for digital also
sensor_noise {density_m_per_sqrt_hz (the valve's LVDT), current_rms_a and chatter_rms_a (what
that noise puts on I_ref through K, whole and less its 1 ms mean), a_rms_per_um_per_sqrt_hz
(the noise-to-current gain: current_rms_a per µm/√Hz)}.
)");
    add_controller(*c, kind);
    freq_option = c->add_option("--freq", frequencies,
                                "frequencies, Hz, in (0, 1e6], below f_max = 5 kHz for tustin and "
                                "digital; default 20 log-spaced from 1 Hz to f_max")
                      ->check(real(0, 1e6, true, "Hz"));
    c->add_option("--valve", valve_file,
                  "the valve to design for (a JSON valve file, see ehvalve-design valve); "
                  "default the nominal valve")
        ->check(CLI::ExistingFile);
    pressure_option = c->add_option("--pressure-bar", pressure_bar,
                                    "pressure drop the digital design assumes (flow-force "
                                    "feedforward), bar; default the valve's (20)")
                          ->check(real(0, 500, false, "bar"));
    c->add_flag("--json", json, "JSON instead of a table");
    c->callback([this] { result = run(); });
  }

  [[nodiscard]] int run() const {
    constexpr std::string_view tool = design_tool;
    std::string error;
    ValveParams<double> valve;
    TypedValues file_typed;
    if (!valve_file.empty() && !read_valve_file(valve_file, valve, error, &file_typed))
      return fail(tool, error);
    if (pressure_option->count() > 0 && kind != ControllerKind::digital)
      return fail(tool, typed(pressure_option) +
                            ": only the digital design uses the pressure (flow-force feedforward)");
    if (pressure_option->count() > 0) valve = valve.at_pressure_bar(pressure_bar);
    const double f_max = 0.5 / valve.tick_s;
    const bool sampled = kind != ControllerKind::analog;

    std::vector<double> f = frequencies;
    if (freq_option->count() == 0) {
      const double f_top = sampled ? 0.98 * f_max : f_max;
      for (int i = 0; i < 20; ++i) f.push_back(std::pow(f_top, i / 19.0));
    }
    for (std::size_t i = 0; i < f.size(); ++i)
      if (sampled && !(f[i] < f_max))
        return fail(tool, "--freq: value " + freq_option->results()[i] +
                              " is at or above f_max = " + format(f_max) +
                              " Hz of a sampled controller");

    detail::Parameters parameters;
    std::optional<NoiseCurrent<double>> noise;
    double noise_gain = 0;  // A RMS per µm/√Hz
    if (kind == ControllerKind::analog) {
      detail::add_analog(parameters, analog_params_for(valve), "");
    } else if (kind == ControllerKind::tustin) {
      const auto p = tustin_params_for(valve);
      detail::add_analog(parameters, p.analog, "analog.");
      parameters.emplace_back("tick_s", p.tick_s);
      parameters.emplace_back("prewarp_hz", p.prewarp_hz);
    } else {
      if (!check_digital_design(valve, error, &file_typed)) return fail(tool, error);
      DigitalDesignVerdict<double> verdict;
      const auto p = designed_digital_params(valve, &verdict);
      detail::add_digital(parameters, p);
      parameters.emplace_back("pressure_drop_pa", valve.flow.pressure_drop_pa);
      // The gain target the design took on this valve and its sampled loop's margins (the worse
      // of inside and beyond the lap).
      parameters.emplace_back("design.natural_frequency_hz", verdict.target.natural_frequency_hz);
      parameters.emplace_back("design.predictor_speed", verdict.target.predictor_speed);
      parameters.emplace_back("design.gain_margin_db", verdict.margins.gain_margin_db);
      parameters.emplace_back("design.phase_margin_deg", verdict.margins.phase_margin_deg);
      noise = noise_to_current(p, valve.sensor);
      noise_gain = noise_to_current(p, 1e-6, valve.sensor.bandwidth_hz).rms_a;
    }

    for (const auto& [key, value] : parameters)
      if (!std::isfinite(value)) return fail(tool, "the design gives a non-finite " + key);
    struct Point {
      double f, magnitude, phase_deg;
    };
    std::vector<Point> response;
    for (const double x : f) {
      const auto k = feedback_response(kind, valve, x);
      if (!k || !std::isfinite(k->real()) || !std::isfinite(k->imag()))
        return fail(tool, "--freq: value " + format(x) + ": the response is not finite there");
      response.push_back({x, std::abs(*k), std::arg(*k) * 180.0 / std::numbers::pi});
    }

    if (json) {
      JsonWriter j;
      j.begin_object().key("controller").value(to_string(kind)).key("parameters").begin_object();
      for (const auto& [key, value] : parameters) j.key(key).value(value);
      j.end_object().key("response").begin_array();
      for (const auto& p : response)
        j.begin_object()
            .key("frequency_hz")
            .value(p.f)
            .key("magnitude")
            .value(p.magnitude)
            .key("phase_deg")
            .value(p.phase_deg)
            .end_object();
      j.end_array();
      if (noise) {
        const double density = valve.sensor.noise_density_m_per_sqrt_hz;
        j.key("sensor_noise")
            .begin_object()
            .key("density_m_per_sqrt_hz")
            .value(density)
            .key("resolution_v")
            .value(valve.sensor.resolution_v)
            .key("current_rms_a")
            .value(noise->rms_a)
            .key("chatter_rms_a")
            .value(noise->chatter_rms_a)
            .key("a_rms_per_um_per_sqrt_hz")
            .value(noise_gain)
            .end_object();
      }
      j.end_object();
      std::printf("%s\n", j.str().c_str());
      return 0;
    }
    std::printf("Feedback transfer function of the %s controller, K = -dI_ref/dV_m (Fig. 6)\n\n",
                to_string(kind));
    std::printf("  %-12s %14s %12s\n", "f [Hz]", "|K| [A/V]", "phase [deg]");
    for (const auto& p : response)
      std::printf("  %-12s %14s %12s\n", format(p.f, 5).c_str(), format(p.magnitude, 5).c_str(),
                  format(p.phase_deg, 4).c_str());
    if (noise) {
      const double density = valve.sensor.noise_density_m_per_sqrt_hz;
      const double q = valve.sensor.resolution_v;
      std::printf(
          "\nSensor noise %s m/sqrt(Hz)%s on I_ref: %s A RMS (%s A RMS less its 1 ms mean), "
          "%s A RMS per um/sqrt(Hz)\n",
          format(density).c_str(),
          q > 0 ? (" and its reading's step " + format(q) + " V").c_str() : "",
          format(noise->rms_a, 4).c_str(), format(noise->chatter_rms_a, 4).c_str(),
          format(noise_gain, 4).c_str());
    }
    std::printf("\nParameters (SI):\n");
    for (const auto& [key, value] : parameters)
      std::printf("  %-44s %s\n", key.c_str(), format(value).c_str());
    return 0;
  }
};

}  // namespace ehvalve::cli
