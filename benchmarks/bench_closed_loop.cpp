// One simulated second of closed loop: the valve plant at N sub-steps per tick
// against the library's default digital controller (make_digital_controller, designed for the
// nominal valve) and, for the plant's share of the cost, against a trivial proportional tick
// controller; the counter realtime_factor is simulated seconds per wall-clock second (goal: at
// least 200 at N = 20).
#include <cstddef>

#include <benchmark/benchmark.h>

#include <ehvalve/design/gain_design.hpp>
#include <ehvalve/plant/valve.hpp>
#include <ehvalve/sim/closed_loop.hpp>
#include <ehvalve/sim/reference.hpp>

namespace {

template <class S>
struct Proportional {
  S bias_a, gain_a_per_m, sensor_gain_v_per_m, sensor_bias_v;
  void reset_bumpless(S, S, S current_a) { bias_a = current_a; }
  S step(S r, S v) {
    return bias_a + gain_a_per_m * (r - (v - sensor_bias_v) / sensor_gain_v_per_m);
  }
};

// Keeps the last sample only, so the loop's cost is measured, not the recording's.
template <class S>
struct LastSample {
  ehvalve::TickSample<S> last{};
  void record(const ehvalve::TickSample<S>& s) { last = s; }
};

// The default digital controller (a fresh copy of one design each second) against the valve plant.
template <class S>
void BM_ClosedLoopSecond(benchmark::State& state) {
  ehvalve::ValveParams<S> p{};
  p.substeps = static_cast<unsigned>(state.range(0));
  ehvalve::ValvePlant<S> plant(p);
  const auto ref = ehvalve::Reference<S>::from_stroke(ehvalve::Waveform::sine, S(0.5), S(10),
                                                      p.spool.max_position_m);
  const auto ticks = static_cast<std::size_t>(S(1) / p.tick_s + S(0.5));
  const ehvalve::DigitalController<S> designed = ehvalve::make_digital_controller(p);
  LastSample<S> sink;
  for (auto _ : state) {
    plant.reset_at(S(0));
    ehvalve::DigitalController<S> controller = designed;
    ehvalve::ClosedLoop<S, ehvalve::ValvePlant<S>, ehvalve::DigitalController<S>> loop(
        plant, controller, ref);
    loop.run(ref, ticks, sink);
    benchmark::DoNotOptimize(sink.last);
    benchmark::ClobberMemory();
  }
  state.counters["realtime_factor"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

// The same second with the proportional controller: the plant's and the loop's cost alone.
template <class S>
void BM_ClosedLoopSecondProportional(benchmark::State& state) {
  ehvalve::ValveParams<S> p{};
  p.substeps = static_cast<unsigned>(state.range(0));
  ehvalve::ValvePlant<S> plant(p);
  const auto ref = ehvalve::Reference<S>::from_stroke(ehvalve::Waveform::sine, S(0.5), S(10),
                                                      p.spool.max_position_m);
  const auto ticks = static_cast<std::size_t>(S(1) / p.tick_s + S(0.5));
  LastSample<S> sink;
  for (auto _ : state) {
    plant.reset_at(S(0));
    Proportional<S> controller{S(0), S(0.5) * p.spool.current_per_position_a_per_m(),
                               p.sensor.gain_v_per_m, p.sensor.bias_v};
    ehvalve::ClosedLoop<S, ehvalve::ValvePlant<S>, Proportional<S>> loop(plant, controller, ref);
    loop.run(ref, ticks, sink);
    benchmark::DoNotOptimize(sink.last);
    benchmark::ClobberMemory();
  }
  state.counters["realtime_factor"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

}  // namespace

BENCHMARK_TEMPLATE(BM_ClosedLoopSecond, float)->Arg(20)->Arg(40)->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_ClosedLoopSecond, double)->Arg(20)->Arg(40)->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_ClosedLoopSecondProportional, float)
    ->Arg(20)
    ->Arg(40)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_ClosedLoopSecondProportional, double)
    ->Arg(20)
    ->Arg(40)
    ->Unit(benchmark::kMillisecond);
