// One plant sub-step of the nominal valve (everything on: friction, flow force, jitter, noise,
// ripple) and the same without the random and periodic disturbances. The counter
// "rt_factor_N20" is simulated seconds per wall-clock second for the plant alone at N = 20
// (1 s = 200 000 sub-steps); the closed loop adds the controller's tick on top.
#include <benchmark/benchmark.h>

#include <ehvalve/plant/valve.hpp>

namespace {

template <class S>
void run_substeps(benchmark::State& state, const ehvalve::PlantOptions& options) {
  const ehvalve::ValveParams<S> params{};
  ehvalve::ValvePlant<S> plant(params, options, 1);
  plant.reset_at(S(0));
  const S hold = plant.equilibrium_current_a();
  // A 50 Hz square of ±0.3 A about the holding current: the spool moves, sticks and reverses.
  unsigned substep = 0;
  for (auto _ : state) {
    const S reference = (substep++ / 2000U) % 2U == 0 ? hold + S(0.3) : hold - S(0.3);
    benchmark::DoNotOptimize(plant.substep(reference));
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()));
  const double substeps_per_simulated_second = 1.0 / static_cast<double>(params.step_s());
  state.counters["rt_factor_N20"] =
      benchmark::Counter(static_cast<double>(state.iterations()) / substeps_per_simulated_second,
                         benchmark::Counter::kIsRate);
}

template <class S>
void BM_ValvePlantSubstep(benchmark::State& state) {
  run_substeps<S>(state, ehvalve::PlantOptions{});
}
template <class S>
void BM_ValvePlantSubstepNoiseless(benchmark::State& state) {
  run_substeps<S>(state, ehvalve::PlantOptions::noiseless());
}

}  // namespace

BENCHMARK_TEMPLATE(BM_ValvePlantSubstep, float);
BENCHMARK_TEMPLATE(BM_ValvePlantSubstep, double);
BENCHMARK_TEMPLATE(BM_ValvePlantSubstepNoiseless, float);
BENCHMARK_TEMPLATE(BM_ValvePlantSubstepNoiseless, double);
