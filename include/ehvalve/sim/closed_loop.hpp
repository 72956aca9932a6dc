// The multi-rate closed loop (docs/MODEL.md §1, §2.5): a controller at the tick T
// against a plant integrated at T/N, recording one TickSample per tick into a caller's sink.
// Host-side: the loop itself neither allocates nor dispatches virtually; a sink may allocate.
#pragma once
#include <algorithm>
#include <cmath>
#include <concepts>
#include <cstddef>
#include <initializer_list>
#include <vector>

#include <ehvalve/numeric.hpp>
#include <ehvalve/plant/anti_aliasing.hpp>

namespace ehvalve {

// A digital controller: step(reference_m, measurement_v) once per tick T, the measurement being
// the tick-mean sensor voltage; the result is I_ref in A, held over the next tick.
template <class C, class S>
concept TickController = std::floating_point<S> && requires(C c, S r, S y) {
  { c.step(r, y) } -> std::convertible_to<S>;
};

// A continuous-time (analogue) controller: substep(reference_m, sensor_voltage_v) once per plant
// step with the raw sensor voltage, returning I_ref in A for that step.
template <class C, class S>
concept SubstepController = std::floating_point<S> && requires(C c, S r, S v) {
  { c.substep(r, v) } -> std::convertible_to<S>;
};

// A controller that says how much of its output is a deliberate dither
// (control/triangle_dither.hpp).
template <class C, class S>
concept DitheringController = requires(const C c) {
  { c.dither_a() } -> std::convertible_to<S>;
};

// A controller that can start so that its first output equals current_a (docs/MODEL.md §4.4).
template <class C, class S>
concept BumplessController = requires(C c, S r, S v, S i) {
  c.reset_bumpless(r, v, i);
};

// A plant seen by the loop (plant/valve.hpp's ValvePlant): substep(I_ref) advances one plant step
// and returns the sensor voltage; the timing and the nominal sensor come from params().
template <class P, class S>
concept Plant = std::floating_point<S> && requires(P p, const P cp, S i) {
  { p.substep(i) } -> std::convertible_to<S>;
  { cp.position_m() } -> std::convertible_to<S>;
  { cp.velocity_m_per_s() } -> std::convertible_to<S>;
  { cp.coil_current_a() } -> std::convertible_to<S>;
  { cp.sensor_voltage_v() } -> std::convertible_to<S>;
  { cp.equilibrium_current_a() } -> std::convertible_to<S>;
  { cp.params().tick_s } -> std::convertible_to<S>;
  { cp.params().substeps } -> std::convertible_to<unsigned>;
  { cp.params().sensor.gain_v_per_m } -> std::convertible_to<S>;
  { cp.params().sensor.bias_v } -> std::convertible_to<S>;
};

// A reference position in metres as a function of the time in seconds (sim/reference.hpp).
template <class R, class S>
concept ReferenceSignal = requires(const R r, S t) {
  { r(t) } -> std::convertible_to<S>;
};

// What the loop records at each tick instant t_k = k*T. Everything but i_ref_a is the state up to
// t_k; i_ref_a is computed at t_k and held over [t_k, t_{k+1}).
template <std::floating_point S>
struct TickSample {
  S t_s;                 // t_k
  S r_m;                 // the reference as given, r(t_k)
  S x_m;                 // true spool position x(t_k)
  S y_m;                 // measured position the controller saw: (V̄ - b_0)/K_s, nominal K_s, b_0
  S i_ref_a;             // current reference from t_k (for a substep controller: its first value)
  S i_a;                 // coil current at t_k
  S v_m_per_s;           // true velocity at t_k
  S peak_speed_m_per_s;  // max |ẋ| over the plant steps of (t_{k-1}, t_k]
  S dither_a = S(0);     // the deliberate dither in i_ref_a (DitheringController), else 0
  S coil_voltage_v = S(0);  // the bridge's mean voltage over (t_{k-1}, t_k] (0 for the ideal loop)
  S voltage_saturated = S(0);  // the share of (t_{k-1}, t_k]'s plant steps at the supply's limit
};

template <class K, class S>
concept TickSink = requires(K k, const TickSample<S>& s) {
  k.record(s);
};

// A sink that keeps every column (struct of arrays, ready for sim/metrics.hpp); reserve() first
// and recording allocates nothing.
template <std::floating_point S>
struct Trace {
  std::vector<S> t_s, r_m, x_m, y_m, i_ref_a, i_a, v_m_per_s, peak_speed_m_per_s, dither_a,
      coil_voltage_v, voltage_saturated;

  void reserve(std::size_t ticks) {
    for (std::vector<S>* c :
         {&t_s, &r_m, &x_m, &y_m, &i_ref_a, &i_a, &v_m_per_s, &peak_speed_m_per_s, &dither_a,
          &coil_voltage_v, &voltage_saturated}) {
      c->reserve(ticks);
    }
  }
  void record(const TickSample<S>& s) {
    t_s.push_back(s.t_s);
    r_m.push_back(s.r_m);
    x_m.push_back(s.x_m);
    y_m.push_back(s.y_m);
    i_ref_a.push_back(s.i_ref_a);
    i_a.push_back(s.i_a);
    v_m_per_s.push_back(s.v_m_per_s);
    peak_speed_m_per_s.push_back(s.peak_speed_m_per_s);
    dither_a.push_back(s.dither_a);
    coil_voltage_v.push_back(s.coil_voltage_v);
    voltage_saturated.push_back(s.voltage_saturated);
  }
  [[nodiscard]] std::size_t size() const noexcept { return t_s.size(); }
};

// Runs controller C against plant P (both referenced, not copied) from the plant's present state,
// which is t = 0. Timing (docs/MODEL.md §1): the measurement of tick k is the mean of V_m over
// [t_{k-1}, t_k) (plant/anti_aliasing.hpp's trapezoidal integrate-and-dump of the plant-step
// samples), rounded to the drive's ADC step where the sensor has one (sensor.resolution_v); at
// k = 0, with no past tick, it is the plant's present sensor voltage (rounded alike). I_ref(k) =
// step(r(t_k), that mean) is held over the N plant steps of [t_k, t_{k+1}). A substep controller is
// instead called before every plant step with r(t) and the latest sensor voltage. A
// BumplessController is reset at construction with r(0), the first measurement and the plant's
// equilibrium current. run() may be called again: the loop continues where it stopped.
template <std::floating_point S, Plant<S> P, class C>
requires TickController<C, S> || SubstepController<C, S>
class ClosedLoop {
 public:
  template <ReferenceSignal<S> R>
  ClosedLoop(P& plant, C& controller, const R& reference)
      : plant_(plant),
        controller_(controller),
        tick_s_(plant.params().tick_s),
        step_s_(plant.params().tick_s / static_cast<S>(plant.params().substeps)),
        substeps_(plant.params().substeps),
        gain_v_per_m_(plant.params().sensor.gain_v_per_m),
        bias_v_(plant.params().sensor.bias_v),
        resolution_v_(resolution_of(plant)),
        anti_aliasing_(static_cast<S>(plant.sensor_voltage_v())),
        measurement_v_(first_reading(plant)),
        peak_speed_m_per_s_(abs_of(plant.velocity_m_per_s())) {
    if constexpr (BumplessController<C, S>) {
      controller_.reset_bumpless(static_cast<S>(reference(S(0))), measurement_v_,
                                 static_cast<S>(plant.equilibrium_current_a()));
    }
  }

  // Advances `ticks` ticks, recording one sample per tick (at its start) into `sink`.
  template <ReferenceSignal<S> R, TickSink<S> K>
  void run(const R& reference, std::size_t ticks, K& sink) {
    for (std::size_t n = 0; n < ticks; ++n, ++tick_) {
      const S t0 = static_cast<S>(tick_) * tick_s_;
      const S r0 = static_cast<S>(reference(t0));
      TickSample<S> sample{t0,
                           r0,
                           static_cast<S>(plant_.position_m()),
                           (measurement_v_ - bias_v_) / gain_v_per_m_,
                           S(0),
                           static_cast<S>(plant_.coil_current_a()),
                           static_cast<S>(plant_.velocity_m_per_s()),
                           peak_speed_m_per_s_};
      sample.coil_voltage_v = voltage_sum_v_;
      sample.voltage_saturated = saturated_share_;
      S peak = S(0);
      if constexpr (TickController<C, S>) {
        const S i_ref = static_cast<S>(controller_.step(r0, measurement_v_));
        sample.i_ref_a = i_ref;
        if constexpr (DitheringController<C, S>)
          sample.dither_a = static_cast<S>(controller_.dither_a());
        for (unsigned j = 0; j < substeps_; ++j) {
          anti_aliasing_.accumulate(static_cast<S>(plant_.substep(i_ref)));
          peak = std::max(peak, abs_of(plant_.velocity_m_per_s()));
          watch_voltage(j);
        }
      } else {
        S v = static_cast<S>(plant_.sensor_voltage_v());
        for (unsigned j = 0; j < substeps_; ++j) {
          const S t = t0 + static_cast<S>(j) * step_s_;
          const S i_ref = static_cast<S>(controller_.substep(static_cast<S>(reference(t)), v));
          if (j == 0) sample.i_ref_a = i_ref;
          v = static_cast<S>(plant_.substep(i_ref));
          anti_aliasing_.accumulate(v);
          peak = std::max(peak, abs_of(plant_.velocity_m_per_s()));
          watch_voltage(j);
        }
      }
      sink.record(sample);
      measurement_v_ = anti_aliasing_.dump();
      if constexpr (TickController<C, S>) measurement_v_ = read(measurement_v_);
      peak_speed_m_per_s_ = peak;
    }
  }

  // Time of the next tick to run, s.
  [[nodiscard]] S time_s() const noexcept { return static_cast<S>(tick_) * tick_s_; }

 private:
  // The drive's ADC step on the tick mean, where the plant's sensor has one (0: exact). A step
  // below the valve's min_resolution_v, which validate() refuses but a Monte Carlo spread from 0
  // may sample, reads exactly too: V/q would overflow near 1e-308 V.
  static S resolution_of(const P& plant) noexcept {
    if constexpr (requires {
                    plant.params().sensor.resolution_v;
                    plant.params().min_resolution_v;
                  }) {
      const auto& p = plant.params();
      const S q = static_cast<S>(p.sensor.resolution_v);
      return q >= static_cast<S>(p.min_resolution_v) ? q : S(0);
    }
    return S(0);
  }
  // What a digital controller reads of the tick mean: one conversion, rounded to the ADC's step.
  // An analogue (substep) controller has no ADC: its measurements are the voltages themselves.
  [[nodiscard]] S read(S mean_v) const noexcept {
    using std::round;
    return resolution_v_ > S(0) ? resolution_v_ * round(mean_v / resolution_v_) : mean_v;
  }
  [[nodiscard]] S first_reading(const P& plant) const noexcept {
    const S v = static_cast<S>(plant.sensor_voltage_v());
    if constexpr (TickController<C, S>) return read(v);
    return v;
  }

  // The coil's voltage and its saturation over this tick's plant steps, where the plant has a coil.
  void watch_voltage(unsigned substep) noexcept {
    if constexpr (requires(const P& p) {
                    p.coil_voltage_v();
                    p.coil_voltage_saturated();
                  }) {
      const S inverse = S(1) / static_cast<S>(substeps_);
      if (substep == 0) next_voltage_v_ = next_saturated_ = S(0);
      next_voltage_v_ += static_cast<S>(plant_.coil_voltage_v()) * inverse;
      if (plant_.coil_voltage_saturated()) next_saturated_ += inverse;
      if (substep + 1 == substeps_) {
        voltage_sum_v_ = next_voltage_v_;
        saturated_share_ = next_saturated_;
      }
    }
  }

  P& plant_;
  C& controller_;
  S tick_s_, step_s_;
  unsigned substeps_;
  S gain_v_per_m_, bias_v_;
  S resolution_v_;
  IntegrateAndDump<S> anti_aliasing_;
  S measurement_v_;       // the tick-mean voltage the next step() receives
  S peak_speed_m_per_s_;  // max |ẋ| over the last tick's plant steps
  std::size_t tick_ = 0;
  S next_voltage_v_ = S(0), next_saturated_ = S(0);
  S voltage_sum_v_ = S(0);    // the last tick's mean coil voltage
  S saturated_share_ = S(0);  // and the share of its plant steps at the limit
};

// Runs `ticks` ticks from the plant's present state and returns the whole trace.
template <std::floating_point S, Plant<S> P, class C, ReferenceSignal<S> R>
requires TickController<C, S> || SubstepController<C, S>
[[nodiscard]] Trace<S> simulate(P& plant, C& controller, const R& reference, std::size_t ticks) {
  Trace<S> trace;
  trace.reserve(ticks);
  ClosedLoop<S, P, C> loop(plant, controller, reference);
  loop.run(reference, ticks, trace);
  return trace;
}

}  // namespace ehvalve
