// Fault injection for closed-loop runs (docs/SUPERVISION.md): the entry point, which includes the
// faults and their syntax (sim/fault_spec.hpp) and the valve that suffers them
// (sim/faulty_valve.hpp); here the recorder of the supervisor's transitions and of when each
// fault was seen, one faulted experiment, and its fields in metrics.json. Host-side (allocates,
// libm).
#pragma once
#include <concepts>
#include <cstddef>
#include <limits>
#include <optional>
#include <span>
#include <vector>

#include <ehvalve/control/supervisor.hpp>
#include <ehvalve/sim/closed_loop.hpp>
#include <ehvalve/sim/experiments.hpp>
#include <ehvalve/sim/fault_spec.hpp>
#include <ehvalve/sim/faulty_valve.hpp>
#include <ehvalve/sim/json.hpp>
#include <ehvalve/status.hpp>

namespace ehvalve {

// A change of the supervisor's state at a tick.
struct Transition {
  double t_s;
  DeviceState from, to;
  Fault fault;  // the fault latched (none unless `to` is fault)
};

// When one fault was seen: the first tick at or after its onset at which any monitor reported
// something (a measurement or innovation status other than ok, a distrusted reading, the
// deviation's RMS above half its following window, the spool warning, or a latched fault), and the
// first transition into fault.
struct FaultTiming {
  double onset_s = 0;
  std::optional<double> first_sign_s;
  std::optional<double> latch_s;
};

// Runs a Supervisor as the harness's TickController and records its transitions, its state per
// tick, and per onset time in `onsets_s` the FaultTiming of that fault.
template <std::floating_point S, class C = DigitalController<S>>
class SupervisorRecorder {
 public:
  SupervisorRecorder(Supervisor<S, C>& supervisor, S tick_s, std::span<const double> onsets_s)
      : supervisor_(supervisor), tick_s_(tick_s) {
    for (const double t : onsets_s) timings.push_back({t, std::nullopt, std::nullopt});
  }
  SupervisorRecorder(Supervisor<S, C>& supervisor, S tick_s, double watch_from_s)
      : SupervisorRecorder(supervisor, tick_s, std::span<const double>(&watch_from_s, 1)) {}

  S step(S reference_m, S measurement_v) {
    const DeviceState before = supervisor_.state();
    const S i = supervisor_.step(reference_m, measurement_v);
    const double t = static_cast<double>(tick_) * static_cast<double>(tick_s_);
    note(t, before);
    const bool seen = supervisor_.measurement_status() != MeasurementStatus::ok ||
                      supervisor_.innovation_status() != InnovationStatus::ok ||
                      supervisor_.distrusted() ||
                      supervisor_.deviation().mean_square_ratio() > 0.25 ||
                      supervisor_.spool_warning() || supervisor_.state() == DeviceState::fault;
    // Half a tick of slack: the onset and the tick times are both multiples of T in double.
    for (FaultTiming& f : timings)
      if (seen && !f.first_sign_s && t + 0.5 * static_cast<double>(tick_s_) >= f.onset_s)
        f.first_sign_s = t;
    if (!timings.empty() && timings.front().first_sign_s && !detected_s)
      detected_s = timings.front().first_sign_s;
    states.push_back(supervisor_.state());
    ++tick_;
    return i;
  }

  void reset_bumpless(S reference_m, S measurement_v, S current_a) {
    const DeviceState before = supervisor_.state();
    supervisor_.reset_bumpless(reference_m, measurement_v, current_a);
    note(static_cast<double>(tick_) * static_cast<double>(tick_s_), before);
  }

  // The supervisor's commands, recorded at the time of the next tick.
  bool enable() {
    return command([&] { return supervisor_.enable(); });
  }
  bool hold() {
    return command([&] { return supervisor_.hold(); });
  }
  bool disable() {
    return command([&] { return supervisor_.disable(); });
  }
  bool clear_fault() {
    return command([&] { return supervisor_.clear_fault(); });
  }

  std::vector<Transition> transitions;
  std::vector<DeviceState> states;   // after each tick
  std::vector<FaultTiming> timings;  // one per onset, in the given order
  std::optional<double> detected_s;  // the first onset's first sign

 private:
  template <class F>
  bool command(F&& f) {
    const DeviceState before = supervisor_.state();
    const bool accepted = f();
    note(static_cast<double>(tick_) * static_cast<double>(tick_s_), before);
    return accepted;
  }

  void note(double t, DeviceState before) {
    if (supervisor_.state() == before) return;
    transitions.push_back({t, before, supervisor_.state(), supervisor_.fault()});
    if (supervisor_.state() != DeviceState::fault) return;
    for (FaultTiming& f : timings)
      if (!f.latch_s && t + 0.5 * static_cast<double>(tick_s_) >= f.onset_s) f.latch_s = t;
  }

  Supervisor<S, C>& supervisor_;
  S tick_s_;
  std::size_t tick_ = 0;
};

// One experiment (sim/experiments.hpp's setup: the valve at rest at the hydraulic zero) with the
// digital controller under the supervisor, active from t = 0, and `faults` injected.
template <std::floating_point S>
struct FaultedRun {
  Trace<S> trace;
  std::vector<Transition> transitions;
  std::vector<FaultTiming> timings;  // per fault of the list, in its order
  std::optional<double> detected_s;  // the earliest first sign at or after the first onset
  DeviceState final_state = DeviceState::init;
  Fault fault = Fault::none;
};

template <std::floating_point S>
[[nodiscard]] FaultedRun<S> run_faulted_experiment(const ExperimentSetup<S>& e,
                                                   std::span<const FaultSpec> faults,
                                                   const SupervisorParams<S>& supervision = {}) {
  std::vector<double> onsets;
  for (const FaultSpec& f : faults) onsets.push_back(f.time_s);
  FaultyValve<S> plant(e.valve, e.seed, faults);
  plant.reset_at(S(0));
  Supervisor<S> supervisor(supervision,
                           designed_digital_params(e.design_for_loop()));  // what the drive knows
  SupervisorRecorder<S> recorder(supervisor, e.valve.tick_s, std::span<const double>(onsets));
  FaultedRun<S> out;
  out.trace = simulate<S>(plant, recorder, e.reference, e.ticks());
  out.transitions = recorder.transitions;
  out.timings = recorder.timings;
  for (const FaultTiming& f : out.timings)
    if (f.first_sign_s && (!out.detected_s || *f.first_sign_s < *out.detected_s))
      out.detected_s = f.first_sign_s;
  out.final_state = supervisor.state();
  out.fault = supervisor.fault();
  return out;
}

// metrics.json's fault fields: faults [{kind, value, time_s, duration_s, first_sign_s, latch_s}],
// fault_detected_s, transitions [{t_s, from, to, fault}], final_state, fault.
template <std::floating_point S>
void write_fault_fields(JsonWriter& json, std::span<const FaultSpec> faults,
                        const FaultedRun<S>& run) {
  json.key("faults").begin_array();
  for (std::size_t k = 0; k < faults.size(); ++k) {
    const FaultSpec& f = faults[k];
    json.begin_object().key("kind").value(to_string(f.kind)).key("value").value(f.value);
    json.key("time_s").value(f.time_s).key("duration_s");
    if (f.duration_s < std::numeric_limits<double>::infinity())
      json.value(f.duration_s);
    else
      json.null();
    const FaultTiming timing = k < run.timings.size() ? run.timings[k] : FaultTiming{};
    json.key("first_sign_s").value(timing.first_sign_s).key("latch_s").value(timing.latch_s);
    json.end_object();
  }
  json.end_array();
  json.key("fault_detected_s").value(run.detected_s);  // the first sign of any fault
  std::optional<double> latched;
  for (const FaultTiming& t : run.timings)
    if (t.latch_s && (!latched || *t.latch_s < *latched)) latched = t.latch_s;
  json.key("fault_latched_s").value(latched);
  json.key("transitions").begin_array();
  for (const Transition& t : run.transitions) {
    json.begin_object().key("t_s").value(t.t_s).key("from").value(to_string(t.from));
    json.key("to").value(to_string(t.to)).key("fault").value(to_string(t.fault)).end_object();
  }
  json.end_array();
  json.key("final_state")
      .value(to_string(run.final_state))
      .key("fault")
      .value(to_string(run.fault));
}

}  // namespace ehvalve
