// Fault injection for closed-loop runs (docs/SUPERVISION.md): a valve plant wrapper that breaks the
// sensor, the supply pressure, the friction or the current driver at given times, and a recorder
// of the supervisor's transitions. Host-side (allocates, libm).
#pragma once
#include <algorithm>
#include <charconv>
#include <concepts>
#include <cstdint>
#include <limits>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <ehvalve/control/supervisor.hpp>
#include <ehvalve/plant/valve.hpp>
#include <ehvalve/sim/closed_loop.hpp>
#include <ehvalve/sim/experiments.hpp>
#include <ehvalve/sim/json.hpp>
#include <ehvalve/status.hpp>

namespace ehvalve {

// sensor-nan: V_m = NaN (a bad ADC read); sensor-open: V_m at the positive saturation (an open
// LVDT winding); sensor-stuck: V_m frozen at its value at the onset; pressure-step:BAR: Δp becomes
// BAR; friction-x10: F_c, F_st and σ2 ten times larger; current-limit:A: the driver delivers at
// most A; sensor-drift:V_PER_S: V_m creeps away at V_PER_S from the onset (a demodulator's offset
// drifting); sensor-jump:V: V_m stepped by V (a connector, an offset jump); spool-jam: the spool
// held where it is at the onset (contamination), its reading still live with the sensor's noise.
enum class FaultKind : std::uint8_t {
  sensor_nan,
  sensor_open,
  sensor_stuck,
  pressure_step,
  friction_x10,
  current_limit,
  sensor_drift,
  sensor_jump,
  spool_jam
};

inline constexpr std::string_view fault_names[] = {"sensor-nan",    "sensor-open",  "sensor-stuck",
                                                   "pressure-step", "friction-x10", "current-limit",
                                                   "sensor-drift",  "sensor-jump",  "spool-jam"};

[[nodiscard]] constexpr std::string_view to_string(FaultKind k) noexcept {
  return fault_names[static_cast<std::size_t>(k)];
}

[[nodiscard]] constexpr bool fault_takes_value(FaultKind k) noexcept {
  return k == FaultKind::pressure_step || k == FaultKind::current_limit ||
         k == FaultKind::sensor_drift || k == FaultKind::sensor_jump;
}

// One fault: KIND[:VALUE]@TIME[+DURATION] on the command line, times in s; permanent by default.
struct FaultSpec {
  FaultKind kind = FaultKind::sensor_nan;
  double value =
      0;  // bar for pressure-step, A for current-limit, V/s for sensor-drift, V for sensor-jump
  double time_s = 0;
  double duration_s = std::numeric_limits<double>::infinity();

  [[nodiscard]] bool active_at(double t_s) const noexcept {
    return t_s >= time_s && t_s < time_s + duration_s;
  }
  [[nodiscard]] bool changes_plant() const noexcept {
    return kind == FaultKind::pressure_step || kind == FaultKind::friction_x10;
  }
};

namespace faults_detail {
[[nodiscard]] inline bool number(std::string_view s, double& v) noexcept {
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  return ec == std::errc() && end == s.data() + s.size() && v >= 0 && v < 1e9;
}
// A signed value (sensor-drift, sensor-jump): |v| < 1e9.
[[nodiscard]] inline bool signed_number(std::string_view s, double& v) noexcept {
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  return ec == std::errc() && end == s.data() + s.size() && v > -1e9 && v < 1e9;
}
// 'text' (built by appending: GCC 12 at -O3 warns falsely on "'" + std::string(literal)).
[[nodiscard]] inline std::string quoted(std::string_view text) {
  std::string s;
  s.reserve(text.size() + 2);
  s += '\'';
  s.append(text.data(), text.size());
  s += '\'';
  return s;
}
}  // namespace faults_detail

// Parses KIND[:VALUE]@TIME[+DURATION]; `error` says what is wrong in one line.
[[nodiscard]] inline bool parse_fault(std::string_view text, FaultSpec& out, std::string& error) {
  const auto at = text.find('@');
  if (at == std::string_view::npos) {
    error = faults_detail::quoted(text) + ": expected KIND@TIME";
    return false;
  }
  std::string_view kind = text.substr(0, at), when = text.substr(at + 1), value;
  if (const auto colon = kind.find(':'); colon != std::string_view::npos) {
    value = kind.substr(colon + 1);
    kind = kind.substr(0, colon);
  }
  FaultSpec f;
  bool known = false;
  for (std::size_t k = 0; k < std::size(fault_names); ++k)
    if (kind == fault_names[k]) {
      f.kind = static_cast<FaultKind>(k);
      known = true;
    }
  if (!known) {
    error = "unknown fault " + faults_detail::quoted(kind) +
            " (sensor-nan, sensor-open, sensor-stuck, pressure-step:BAR, friction-x10, "
            "current-limit:A, "
            "sensor-drift:V_PER_S, sensor-jump:V, spool-jam)";
    return false;
  }
  const bool needs_value = fault_takes_value(f.kind);
  const bool is_signed = f.kind == FaultKind::sensor_drift || f.kind == FaultKind::sensor_jump;
  const bool read = is_signed ? faults_detail::signed_number(value, f.value)
                              : faults_detail::number(value, f.value);
  if (needs_value != !value.empty() || (needs_value && !read)) {
    error =
        faults_detail::quoted(text) + ": " + std::string(kind) +
        (needs_value ? (is_signed ? " needs a number after ':'" : " needs a value ≥ 0 after ':'")
                     : " takes no value");
    return false;
  }
  if (f.kind == FaultKind::pressure_step && f.value > 500) {
    error = faults_detail::quoted(text) + ": pressure above 500 bar";
    return false;
  }
  std::string_view duration;
  if (const auto plus = when.find('+'); plus != std::string_view::npos) {
    duration = when.substr(plus + 1);
    when = when.substr(0, plus);
  }
  if (!faults_detail::number(when, f.time_s) ||
      (!duration.empty() && !faults_detail::number(duration, f.duration_s))) {
    error = faults_detail::quoted(text) + ": TIME and DURATION are seconds ≥ 0";
    return false;
  }
  out = f;
  return true;
}

// The valve with faults injected (a Plant for sim/closed_loop.hpp). Sensor faults replace the
// returned voltage; the current limit clamps the reference entering the current loop (the same
// as the driver's own clamp up to its ±1.5 mA jitter). Pressure and friction faults change the
// plant's parameters at the tick boundary where they start or end (ValvePlant's setters), the
// motion carrying over.
template <std::floating_point S>
class FaultyValve {
 public:
  FaultyValve(const ValveParams<S>& params, std::uint64_t seed, std::span<const FaultSpec> faults,
              const PlantOptions& options = {})
      : nominal_(params),
        faults_(faults.begin(), faults.end()),
        plant_(params, options, seed),
        sensor_v_(plant_.sensor_voltage_v()) {}

  void reset_at(S position_m) {
    plant_.reset_at(position_m);
    sensor_v_ = plant_.sensor_voltage_v();
    jam_m_.reset();
    stuck_v_.reset();
  }

  // One plant step. The step's time is its start, so a fault from T + D covers the steps that
  // start in [T, T + D): D = one tick freezes exactly one tick's readings.
  S substep(S current_reference_a) {
    const double t = static_cast<double>(substep_) * static_cast<double>(nominal_.step_s());
    if (substep_ % nominal_.substeps == 0) apply_operating_condition(t);
    ++substep_;
    S i = current_reference_a;
    for (const FaultSpec& f : faults_)
      if (f.kind == FaultKind::current_limit && f.active_at(t))
        i = std::min(i, static_cast<S>(f.value));
    const S v = plant_.substep(i);
    // A jammed spool stays at jam_m_: the plant's motion behind it is hidden, its reading shifted
    // back by what the LVDT's gain makes of that motion, so the noise and ripple stay live.
    const bool jammed = any_active(FaultKind::spool_jam, t);
    if (jammed && !jam_m_) jam_m_ = plant_.position_m();
    if (!jammed) jam_m_.reset();
    sensor_v_ = jam_m_ ? v - sensor_gain_v_per_m() * (plant_.position_m() - *jam_m_) : v;
    for (const FaultSpec& f : faults_) {
      if (!f.active_at(t)) continue;
      if (f.kind == FaultKind::sensor_nan) sensor_v_ = std::numeric_limits<S>::quiet_NaN();
      if (f.kind == FaultKind::sensor_open) sensor_v_ = nominal_.sensor.saturation_v;
      if (f.kind == FaultKind::sensor_drift) sensor_v_ += static_cast<S>(f.value * (t - f.time_s));
      if (f.kind == FaultKind::sensor_jump) sensor_v_ += static_cast<S>(f.value);
      if (f.kind == FaultKind::sensor_stuck) {
        if (!stuck_v_) stuck_v_ = sensor_v_;
        sensor_v_ = *stuck_v_;
      }
    }
    if (stuck_v_ && !any_active(FaultKind::sensor_stuck, t)) stuck_v_.reset();
    return sensor_v_;
  }

  [[nodiscard]] S position_m() const noexcept { return jam_m_ ? *jam_m_ : plant_.position_m(); }
  [[nodiscard]] S velocity_m_per_s() const noexcept {
    return jam_m_ ? S(0) : plant_.velocity_m_per_s();
  }
  [[nodiscard]] S coil_current_a() const noexcept { return plant_.coil_current_a(); }
  [[nodiscard]] S sensor_voltage_v() const noexcept { return sensor_v_; }
  [[nodiscard]] S equilibrium_current_a() const noexcept { return plant_.equilibrium_current_a(); }
  [[nodiscard]] const ValveParams<S>& params() const noexcept { return nominal_; }
  [[nodiscard]] const ValvePlant<S>& plant() const noexcept { return plant_; }

 private:
  [[nodiscard]] S sensor_gain_v_per_m() const noexcept {
    return nominal_.sensor.gain_v_per_m * (S(1) + nominal_.sensor.gain_error);
  }

  [[nodiscard]] bool any_active(FaultKind k, double t) const noexcept {
    return std::any_of(faults_.begin(), faults_.end(),
                       [&](const FaultSpec& f) { return f.kind == k && f.active_at(t); });
  }

  void apply_operating_condition(double t) {
    S pressure_drop_pa = nominal_.flow.pressure_drop_pa;
    FrictionParams<S> friction = nominal_.friction;
    for (const FaultSpec& f : faults_) {
      if (!f.active_at(t)) continue;
      if (f.kind == FaultKind::pressure_step) pressure_drop_pa = static_cast<S>(f.value) * S(1e5);
      if (f.kind == FaultKind::friction_x10) {
        friction.coulomb_n *= S(10);
        friction.stiction_n *= S(10);
        friction.viscous_n_s_per_m *= S(10);
      }
    }
    const ValveParams<S>& now = plant_.params();
    if (pressure_drop_pa < now.flow.pressure_drop_pa ||
        pressure_drop_pa > now.flow.pressure_drop_pa)
      plant_.set_pressure_drop_pa(pressure_drop_pa);
    if (friction.coulomb_n < now.friction.coulomb_n || friction.coulomb_n > now.friction.coulomb_n)
      plant_.set_friction(friction);
  }

  ValveParams<S> nominal_;
  std::vector<FaultSpec> faults_;
  ValvePlant<S> plant_;
  S sensor_v_;
  std::optional<S> stuck_v_;
  std::optional<S> jam_m_;
  std::uint64_t substep_ = 0;
};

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
  Supervisor<S> supervisor(
      supervision, make_digital_controller_params(e.design_for_loop()));  // what the drive knows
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
