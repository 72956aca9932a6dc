#include "scenario.hpp"

#include <cstdint>

#include <ehvalve/design/gain_design.hpp>
#include <ehvalve/plant/valve.hpp>
#include <ehvalve/sim/closed_loop.hpp>
#include <ehvalve/sim/reference.hpp>

#include "commissioning_tick.hpp"
#include "controller_tick.hpp"
#include "drift_tick.hpp"
#include "innovation_tick.hpp"
#include "regulator_tick.hpp"
#include "supervisor_tick.hpp"
#include "text_line.hpp"

// The plant's inner loop: 1, the coil under the measured current regulator (the default); 0,
// eq. 1's ideal delay line (CMake: -DEHVALVE_FW_INNER_LOOP=ideal).
#ifndef EHVALVE_FW_REGULATED_COIL
#define EHVALVE_FW_REGULATED_COIL 1
#endif

namespace fw {
namespace {

// 0.3 s of a 50 % stroke square wave at 30 Hz (its edges fall between ticks, so that the rounding
// of t·f cannot move an edge by a tick between the two builds), noise seed 6.
constexpr unsigned ticks = 3000;
constexpr unsigned print_every = 250;
constexpr std::uint64_t seed = 6;
constexpr float stroke = 0.5f;
constexpr float frequency_hz = 30.0f;
constexpr float nm = 1e9f;  // metres to printed nanometres
constexpr float ua = 1e6f;  // amperes to printed microamperes

// The harness's view of the measured ticks (a BumplessController of sim/closed_loop.hpp): each
// tick the innovation monitor judges the reading y_x against the controller's prediction x̂, as
// the supervisor does before the controller's step, then the controller runs on the reading and
// the drift monitor takes its integral current and filtered reference, as the supervisor does
// after it. The innovation verdicts other than ok and the ticks the drift monitor is tripped are
// counted (a nominal run has none; the summary prints the counts and firmware_matches_host
// compares them exactly); the loop does not act on them.
class MeasuredController {
 public:
  float step(float reference_m, float measurement_v) noexcept {
    const auto verdict = innovation_tick(controller_measured_position_m(measurement_v),
                                         controller_predicted_position_m());
    if (verdict != ehvalve::InnovationStatus::ok) ++innovation_alarms_;
    const float current_a = controller_tick(reference_m, measurement_v);
    if (drift_tick(controller_integral_current_a(), controller_filtered_reference_m()))
      ++drift_alarms_;
    return current_a;
  }
  void reset_bumpless(float reference_m, float measurement_v, float current_a) noexcept {
    controller_reset(reference_m, measurement_v, current_a);
    innovation_reset();
    drift_reset();
    innovation_alarms_ = 0;
    drift_alarms_ = 0;
  }
  [[nodiscard]] unsigned innovation_alarms() const noexcept { return innovation_alarms_; }
  [[nodiscard]] unsigned drift_alarms() const noexcept { return drift_alarms_; }

 private:
  unsigned innovation_alarms_ = 0;
  unsigned drift_alarms_ = 0;
};

// A TickSink: a few samples as text, and whole-run figures (the checksums of the trajectory).
class Report {
 public:
  explicit Report(Write write) noexcept : write_(write) {}

  // Positions are printed as sampled; currents as their mean over the print window, because the
  // play-inverse compensation toggles I_ref by up to w = 0.3 A with the sensor noise, so one
  // tick's current is chaotic in the last bits of the measurement while its mean is not.
  void record(const ehvalve::TickSample<float>& s) noexcept {
    const float error = s.x_m - s.r_m;
    sum_square_error_ += error * error;
    sum_position_ += s.x_m;
    sum_current_ += s.i_ref_a;
    window_reference_a_ += s.i_ref_a;
    window_coil_a_ += s.i_a;
    if (++count_ % print_every == 0) {
      const float n = static_cast<float>(print_every);
      write_(line_.text("tick=")
                 .integer(static_cast<std::int32_t>(count_ - 1))
                 .field("reference_nm", s.r_m, nm)
                 .field("position_nm", s.x_m, nm)
                 .field("measured_nm", s.y_m, nm)
                 .field("window_mean_current_reference_ua", window_reference_a_ / n, ua)
                 .field("window_mean_coil_current_ua", window_coil_a_ / n, ua)
                 .finish());
      window_reference_a_ = 0.0f;
      window_coil_a_ = 0.0f;
    }
  }

  void summary(unsigned innovation_alarms, unsigned drift_alarms) noexcept {
    const auto n = static_cast<float>(count_);
    write_(line_.text("summary ticks=")
               .integer(static_cast<std::int32_t>(count_))
               .field("rms_error_nm", std::sqrt(sum_square_error_ / n), nm)
               .field("mean_position_nm", sum_position_ / n, nm)
               .field("mean_current_reference_ua", sum_current_ / n, ua)
               .text(" innovation_alarms=")
               .integer(static_cast<std::int32_t>(innovation_alarms))
               .text(" drift_alarms=")
               .integer(static_cast<std::int32_t>(drift_alarms))
               .finish());
  }

 private:
  Write write_;
  TextLine line_;
  unsigned count_ = 0;
  float sum_square_error_ = 0.0f;
  float sum_position_ = 0.0f;
  float sum_current_ = 0.0f;
  float window_reference_a_ = 0.0f;
  float window_coil_a_ = 0.0f;
};

// One run of the scenario: the plant (it always carries the measured regulator and commissioning
// test; they run only with the regulated coil: the test at construction, the regulator in the
// loop), the reference, and `controller` in closed loop, its samples to `report`. A frame of its
// own, so that two runs' plants are never on the stack together. False if the plant is rejected.
template <class Controller>
[[gnu::noinline]] bool run_loop(const ehvalve::ValveParams<float>& valve, Controller& controller,
                                Report& report, Write write) noexcept {
  using Plant = ehvalve::ValvePlant<float, MeasuredRegulator, MeasuredCommissioning>;
  Plant plant(valve, seed);
  if (const auto v = plant.validation(); !v) {
    TextLine line;
    write(line.text("plant rejected: ").text(v.field).finish());
    return false;
  }
  plant.reset_at(0.0f);
  const auto reference = ehvalve::Reference<float>::from_stroke(
      ehvalve::Waveform::square, stroke, frequency_hz, valve.spool.max_position_m);
  ehvalve::ClosedLoop<float, Plant, Controller> loop(plant, controller, reference);
  loop.run(reference, ticks, report);
  return true;
}

}  // namespace

int run_scenario(Write write) noexcept {
  TextLine line;
  ehvalve::ValveParams<float> valve{};
  constexpr bool regulated = EHVALVE_FW_REGULATED_COIL != 0;
  valve.inner_loop = regulated ? ehvalve::InnerLoop::regulated_coil : ehvalve::InnerLoop::ideal;
  // The library's default design for the nominal valve, computed on the target in float.
  const auto params = ehvalve::make_digital_controller_params(valve);
  if (const auto v = params.validate(); !v) {
    write(line.text("controller design rejected: ").text(v.field).finish());
    return 1;
  }
  controller_configure(params);

  write(line.text("scenario: EMC position controller, valve plant at 20 bar, 50 % square at 30 Hz, "
                  "inner loop ")
            .text(regulated ? "regulated coil" : "ideal")
            .text(", seed=")
            .integer(static_cast<std::int32_t>(seed))
            .finish());
  MeasuredController controller;
  Report report(write);
  if (!run_loop(valve, controller, report, write)) return 1;
  report.summary(controller.innovation_alarms(), controller.drift_alarms());

  // The same run (plant, reference, noise seed) with the whole supervised tick (supervisor_tick)
  // in the controller's place; the same samples, and the fault it latched (none).
  supervisor_configure(params);
  write(line.text("scenario: the same under the supervisor (every monitor on)").finish());
  MeasuredSupervisor supervised;
  Report supervised_report(write);
  if (!run_loop(valve, supervised, supervised_report, write)) return 1;
  supervised_report.summary(0, 0);
  const ehvalve::Fault fault = supervisor_fault();
  write(line.text("supervisor_faulted=")
            .integer(fault == ehvalve::Fault::none ? 0 : 1)
            .text(" fault=")
            .text(ehvalve::to_string(fault))
            .finish());
  return 0;
}

}  // namespace fw
