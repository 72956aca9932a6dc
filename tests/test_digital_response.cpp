#include <vector>

#include <catch2/catch.hpp>

#include <ehvalve/design/digital_response.hpp>
#include <ehvalve/design/gain_design.hpp>
#include <ehvalve/plant/anti_aliasing.hpp>
#include <ehvalve/plant/lvdt.hpp>
#include <ehvalve/sim/current_metrics.hpp>

namespace {
using S = double;
// The linear feedback alone: the default design without its dither.
using Linear = ehvalve::DigitalController<S, ehvalve::NoDeadBandCompensation<S>>;

// The chatter of controller `p` at rest, fed in the time domain the tick mean of the LVDT plant
// model's noise (no ripple, no gain error), read through the drive's ADC of step q (0: exact).
S chatter_on_lvdt_noise(
    const ehvalve::DigitalControllerParams<S, ehvalve::NoDeadBandCompensation<S>>& p,
    const ehvalve::ValveParams<S>& valve, S q = S(0)) {
  auto sensor = valve.sensor;
  sensor.gain_error = S(0);
  sensor.ripple_amplitude_v.fill(S(0));
  ehvalve::Lvdt<S> lvdt(sensor, valve.step_s(), 11);
  lvdt.reset(S(0));
  ehvalve::IntegrateAndDump<S> mean(lvdt.output_v());
  const auto read = [q](S v) { return q > S(0) ? q * std::round(v / q) : v; };
  Linear c(p);
  S v = read(lvdt.output_v());
  c.reset_bumpless(S(0), v, S(1.5));
  std::vector<S> current;
  for (int k = 0; k < 60000; ++k) {
    current.push_back(c.step(S(0), v));
    for (unsigned j = 0; j < valve.substeps; ++j) mean.accumulate(lvdt.step(S(0)));
    v = read(mean.dump());
  }
  return ehvalve::current_chatter_rms_a<S>(current, {}, 2000);
}
}  // namespace

// noise_to_current (frequency domain: K(z), the LVDT lag, the tick mean and its aliases) against
// the controller itself fed, in the time domain, by the LVDT plant model's noise at rest.
TEST_CASE("the design's noise-to-current figure matches the controller driven by LVDT noise",
          "[digital_response]") {
  ehvalve::ValveParams<S> valve{};
  auto p = ehvalve::make_digital_controller_params<Linear>(valve);
  const auto predicted = ehvalve::noise_to_current(p, valve.sensor.noise_density_m_per_sqrt_hz,
                                                   valve.sensor.bandwidth_hz);
  REQUIRE(predicted.chatter_rms_a > S(1e-3));  // a few mA: the figure is not trivially zero
  REQUIRE(chatter_on_lvdt_noise(p, valve) == Approx(predicted.chatter_rms_a).epsilon(0.04));
  // The default's low-noise predictor against the paper's Table 2 one: several times less.
  auto paper = p;
  paper.predictor = ehvalve::paper_predictor_gains<S>();
  const auto louder = ehvalve::noise_to_current(paper, valve.sensor.noise_density_m_per_sqrt_hz,
                                                valve.sensor.bandwidth_hz);
  REQUIRE(louder.chatter_rms_a > S(4) * predicted.chatter_rms_a);
  REQUIRE(predicted.rms_a >= predicted.chatter_rms_a);
}

// The ADC step's share: the same controller fed the tick mean rounded to 12 bits over +-10 V
// (4.9 mV, 1.5 µm: about the LVDT noise's own 1.1 µm RMS after its lag, so the rounding error is
// close to white), against the figure with q²/12 per tick added.
TEST_CASE("the ADC step's share of the noise-to-current figure matches the rounded readings",
          "[digital_response]") {
  ehvalve::ValveParams<S> valve{};
  const auto p = ehvalve::make_digital_controller_params<Linear>(valve);
  const S q = 20.0 / 4096;
  const auto exact = ehvalve::noise_to_current(p, valve.sensor.noise_density_m_per_sqrt_hz,
                                               valve.sensor.bandwidth_hz);
  const auto predicted = ehvalve::noise_to_current(p, valve.sensor.noise_density_m_per_sqrt_hz,
                                                   valve.sensor.bandwidth_hz, 10, q);
  const S simulated = chatter_on_lvdt_noise(p, valve, q);
  INFO("chatter: exact reading " << exact.chatter_rms_a << " A, rounded " << simulated
                                 << " A, predicted " << predicted.chatter_rms_a << " A");
  REQUIRE(predicted.chatter_rms_a > S(1.15) * exact.chatter_rms_a);  // the step counts
  REQUIRE(simulated == Approx(predicted.chatter_rms_a).epsilon(0.04));
}

// The bound the default design keeps on its noise-to-current gain (ehvalve-design controller
// reports it): A RMS on I_ref per µm/√Hz of white LVDT noise, with the dither and the feedforward
// (which the reference drives) outside the feedback path.
TEMPLATE_TEST_CASE("the default design's noise-to-current gain", "[digital_response]", float,
                   double) {
  using S = TestType;
  const ehvalve::ValveParams<S> valve{};
  const auto p = ehvalve::make_digital_controller_params(valve);
  const auto per_um = ehvalve::noise_to_current(p, S(1e-6), valve.sensor.bandwidth_hz);
  CHECK(per_um.rms_a == Approx(0.1319).epsilon(0.005));
  // Linear in the density: the datasheet's 0.04 µm/√Hz gives 5.3 mA, 4.3 mA less its 1 ms mean.
  const auto at_datasheet = ehvalve::noise_to_current(p, valve.sensor.noise_density_m_per_sqrt_hz,
                                                      valve.sensor.bandwidth_hz);
  CHECK(at_datasheet.rms_a == Approx(per_um.rms_a * S(0.04)).epsilon(1e-4));
  CHECK(at_datasheet.chatter_rms_a == Approx(4.28e-3).epsilon(0.01));
}
