// The controller catalogue of the simulations: the analogue PIDD² (docs/MODEL.md §3), its Tustin
// conversion and the EMC digital controller (docs/MODEL.md §4.4) behind one seam, each built from
// the valve it is designed for, and their feedback transfer functions. Host-side.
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
#include <cstring>
#include <filesystem>
#include <fstream>
#include <mutex>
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
#include <ehvalve/sim/json.hpp>
#include <ehvalve/sim/metrics.hpp>
#include <ehvalve/sim/reference.hpp>

namespace ehvalve {

// ---------------------------------------------------------------------------------------------
// The controllers: analogue PIDD² (docs/MODEL.md §3), its Tustin conversion and the EMC digital
// controller (docs/MODEL.md §4.4), each built for a given valve.

enum class ControllerKind : std::uint8_t { analog, tustin, digital };

inline constexpr std::array<ControllerKind, 3> all_controllers = {
    ControllerKind::analog, ControllerKind::tustin, ControllerKind::digital};

[[nodiscard]] constexpr const char* to_string(ControllerKind kind) noexcept {
  switch (kind) {
    case ControllerKind::analog:
      return "analog";
    case ControllerKind::tustin:
      return "tustin";
    case ControllerKind::digital:
      return "digital";
  }
  return "unknown";
}

// Reads "analog", "tustin" or "digital"; an unknown name gives Status::not_supported.
[[nodiscard]] constexpr Status parse_controller(std::string_view name,
                                                ControllerKind& kind) noexcept {
  for (const ControllerKind k : all_controllers) {
    if (name == to_string(k)) {
      kind = k;
      return Status::ok;
    }
  }
  return Status::not_supported;
}

// The analogue design (Table 1 and baseline/analog_design.hpp's time constants) with the valve's
// I_0, the drive's I_max and the nominal sensor K_s, b_0.
template <std::floating_point S>
[[nodiscard]] AnalogPidd2Params<S> analog_params_for(const ValveParams<S>& valve) noexcept {
  AnalogPidd2Params<S> p;
  p.bias_current_a = valve.spool.bias_current_a;
  p.max_current_a = valve.drive_max_current_a();
  p.sensor_gain_v_per_m = valve.sensor.gain_v_per_m;
  p.sensor_bias_v = valve.sensor.bias_v;
  return p;
}

// The same design converted at the valve's tick.
template <std::floating_point S>
[[nodiscard]] TustinPidd2Params<S> tustin_params_for(const ValveParams<S>& valve) noexcept {
  TustinPidd2Params<S> p;
  p.analog = analog_params_for(valve);
  p.tick_s = valve.tick_s;
  return p;
}

// The digital design for `valve` (design_digital_controller_params) and its verdict, kept for the
// last few design valves asked for: a report or a Monte Carlo study designs the same valve for
// each of its hundreds of runs, on several threads, and a valve on which the default misses the
// margins costs a scan of ω_n. A hit needs the same bytes, so every field is the same; the design
// is made under the lock, so that threads asking for one valve wait for it instead of repeating it.
template <std::floating_point S>
[[nodiscard]] typename DigitalController<S>::Params designed_digital_params(
    const ValveParams<S>& valve, DigitalDesignVerdict<S>* verdict = nullptr) {
  static_assert(std::is_trivially_copyable_v<ValveParams<S>>);
  struct Entry {
    ValveParams<S> valve;
    typename DigitalController<S>::Params params;
    DigitalDesignVerdict<S> verdict;
  };
  constexpr std::size_t size = 8;
  static std::mutex lock;
  static std::array<std::optional<Entry>, size> cache;
  static std::size_t next = 0;
  const std::lock_guard<std::mutex> guard(lock);
  for (const std::optional<Entry>& e : cache) {
    if (e && std::memcmp(&e->valve, &valve, sizeof valve) == 0) {
      if (verdict) *verdict = e->verdict;
      return e->params;
    }
  }
  DigitalDesignVerdict<S> v;
  const auto params = design_digital_controller_params(valve, &v);
  cache[next] = Entry{valve, params, v};
  next = (next + 1) % size;
  if (verdict) *verdict = v;
  return params;
}

// The seam: builds controller `kind` from `valve`, the valve the controller is DESIGNED for (the
// digital one by design/gain_design.hpp's factory; never pass the simulated plant unless the
// drive is meant to know it exactly), and returns f(controller&); f is called with each type.
template <std::floating_point S, class F>
[[nodiscard]] std::invoke_result_t<F, AnalogPidd2<S>&> with_controller(ControllerKind kind,
                                                                       const ValveParams<S>& valve,
                                                                       F&& f) {
  if (kind == ControllerKind::analog) {
    AnalogPidd2<S> c(analog_params_for(valve), valve.step_s());
    return f(c);
  }
  if (kind == ControllerKind::tustin) {
    TustinPidd2<S> c(tustin_params_for(valve));
    return f(c);
  }
  DigitalController<S> c(designed_digital_params(valve));
  return f(c);
}

// The dead-band policies of the digital controller by name, for the tools: a run-time choice on
// the host among the compile-time types of control/dead_band_compensation.hpp.
enum class DeadBandPolicy : std::uint8_t { none, paper_literal, play_inverse, dither };

inline constexpr std::array<DeadBandPolicy, 4> all_dead_band_policies = {
    DeadBandPolicy::none, DeadBandPolicy::paper_literal, DeadBandPolicy::play_inverse,
    DeadBandPolicy::dither};

[[nodiscard]] constexpr const char* to_string(DeadBandPolicy p) noexcept {
  switch (p) {
    case DeadBandPolicy::none:
      return "none";
    case DeadBandPolicy::paper_literal:
      return "paper_literal";
    case DeadBandPolicy::play_inverse:
      return "play_inverse";
    case DeadBandPolicy::dither:
      return "dither";
  }
  return "unknown";
}

// Reads a policy's name; an unknown name gives Status::not_supported.
[[nodiscard]] constexpr Status parse_dead_band_policy(std::string_view name,
                                                      DeadBandPolicy& policy) noexcept {
  for (const DeadBandPolicy p : all_dead_band_policies) {
    if (name == to_string(p)) {
      policy = p;
      return Status::ok;
    }
  }
  return Status::not_supported;
}

// Calls f(std::type_identity<D>{}) with the dead-band compensator type D of `policy`
// (NoDeadBandCompensation, SteepProportionalGain, PlayInverse or DitherCompensation of S); each
// call instantiates its own controller, so the firmware tick never tests the policy.
template <std::floating_point S, class F>
decltype(auto) with_dead_band_policy(DeadBandPolicy policy, F&& f) {
  switch (policy) {
    case DeadBandPolicy::none:
      return f(std::type_identity<NoDeadBandCompensation<S>>{});
    case DeadBandPolicy::paper_literal:
      return f(std::type_identity<SteepProportionalGain<S>>{});
    case DeadBandPolicy::play_inverse:
      return f(std::type_identity<PlayInverse<S>>{});
    case DeadBandPolicy::dither:
      break;
  }
  return f(std::type_identity<DitherCompensation<S>>{});
}

// The feedback transfer function -dI_ref/dV_m of controller `kind` (Fig. 6, docs/MODEL.md §4.4),
// A/V, K_p or K_dp at the outer slope; nothing for the sampled controllers at or above the Nyquist
// frequency.
template <std::floating_point S>
[[nodiscard]] std::optional<std::complex<S>> feedback_response(ControllerKind kind,
                                                               const ValveParams<S>& valve,
                                                               S frequency_hz) {
  if (kind == ControllerKind::analog)
    return analog_feedback_response(analog_params_for(valve), frequency_hz);
  if (!(frequency_hz * valve.tick_s < S(0.5))) return std::nullopt;
  if (kind == ControllerKind::tustin)
    return tustin_feedback_response(tustin_params_for(valve), frequency_hz);
  return digital_feedback_response(designed_digital_params(valve), frequency_hz);
}

}  // namespace ehvalve
