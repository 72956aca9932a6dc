// The traditional conversion's tick (TustinPidd2::step) in float and double, and the analogue
// controller's plant-step substep for comparison (20 per tick).
#include <benchmark/benchmark.h>

#include <ehvalve/baseline/analog_pidd2.hpp>
#include <ehvalve/baseline/tustin_pidd2.hpp>

namespace {

template <class S>
void BM_TustinPidd2Tick(benchmark::State& state) {
  ehvalve::TustinPidd2<S> c{};
  c.reset_bumpless(S(0), S(0.005), S(1.5));
  S r = S(1e-4), v = S(0.3);
  for (auto _ : state) {
    benchmark::DoNotOptimize(r);
    benchmark::DoNotOptimize(v);
    S i = c.step(r, v);
    benchmark::DoNotOptimize(i);
    benchmark::ClobberMemory();
  }
}

template <class S>
void BM_AnalogPidd2Substep(benchmark::State& state) {
  ehvalve::AnalogPidd2<S> c{};
  c.reset_bumpless(S(0), S(0.005), S(1.5));
  S r = S(1e-4), v = S(0.3);
  for (auto _ : state) {
    benchmark::DoNotOptimize(r);
    benchmark::DoNotOptimize(v);
    S i = c.substep(r, v);
    benchmark::DoNotOptimize(i);
    benchmark::ClobberMemory();
  }
}

}  // namespace

BENCHMARK_TEMPLATE(BM_TustinPidd2Tick, float);
BENCHMARK_TEMPLATE(BM_TustinPidd2Tick, double);
BENCHMARK_TEMPLATE(BM_AnalogPidd2Substep, float);
BENCHMARK_TEMPLATE(BM_AnalogPidd2Substep, double);
