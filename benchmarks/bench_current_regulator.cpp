// The current regulator's tick (CurrentRegulator::step, the default embedded-model law, once per
// PWM period) in float and double beside a flat hand-written version of the same arithmetic, so
// the block's cost reads as a ratio from one run.
#include <array>
#include <cmath>
#include <cstddef>

#include <benchmark/benchmark.h>

#include <ehvalve/control/current_regulator.hpp>

namespace {

// Reference and measured current records the compiler cannot fold: 1.5 A, a 0.1 A sine, 1 mA
// dither.
template <class S>
struct Records {
  std::array<S, 1024> reference{}, measured{};
  Records() {
    for (std::size_t i = 0; i < reference.size(); ++i) {
      reference[i] = S(1.5) + S(0.1) * std::sin(S(0.0123) * S(i));
      measured[i] =
          reference[i] - S(0.01) * std::sin(S(0.0123) * S(i) - S(0.3)) + S(1e-3) * S(i % 7);
    }
  }
};

// The same step written out by hand: feedforward, proportional, the model's prediction and the
// disturbance estimate, the clamps; no validation, no law switch, no velocity term.
template <class S>
struct FlatRegulator {
  S pole, input_gain, estimator_scale, proportional, resistance, supply, max_current;
  S disturbance = S(0), previous = S(1.5), applied = S(5.25), voltage = S(5.25);
  bool saturated = false;

  S step(S reference_a, S measured_a) {
    const S r = reference_a < S(0) ? S(0) : (reference_a > max_current ? max_current : reference_a);
    const S predicted = pole * previous + input_gain * (applied - disturbance);
    const S m = measured_a - measured_a >= S(0) ? measured_a : predicted;
    S d = disturbance - estimator_scale * (m - predicted);
    disturbance = d < -supply ? -supply : (d > supply ? supply : d);
    const S u = resistance * r + proportional * (r - m) + disturbance;
    const S out = u > supply ? supply : (u < -supply ? -supply : u);
    saturated = !(u <= supply && u >= -supply);
    previous = m;
    applied = voltage;
    voltage = out;
    return out;
  }
};

template <class S>
void BM_CurrentRegulatorTick(benchmark::State& state) {
  const Records<S> rec;
  ehvalve::CurrentRegulator<S> reg{};
  reg.reset(S(1.5));
  std::size_t i = 0;
  for (auto _ : state) {
    const std::size_t k = i++ & 1023;
    const S u = reg.step(rec.reference[k], rec.measured[k]);
    benchmark::DoNotOptimize(u);
  }
  state.SetItemsProcessed(state.iterations());
}

template <class S>
void BM_CurrentRegulatorFlatReference(benchmark::State& state) {
  const Records<S> rec;
  const auto d = ehvalve::design_current_regulator(ehvalve::CurrentRegulatorParams<S>{});
  FlatRegulator<S> reg{d.pole,
                       d.input_gain_a_per_v,
                       d.estimator_gain / d.input_gain_a_per_v,
                       d.proportional_v_per_a,
                       d.feedforward_ohm,
                       S(24),
                       S(3)};
  std::size_t i = 0;
  for (auto _ : state) {
    const std::size_t k = i++ & 1023;
    const S u = reg.step(rec.reference[k], rec.measured[k]);
    benchmark::DoNotOptimize(u);
  }
  state.SetItemsProcessed(state.iterations());
}

}  // namespace

BENCHMARK_TEMPLATE(BM_CurrentRegulatorTick, float);
BENCHMARK_TEMPLATE(BM_CurrentRegulatorTick, double);
BENCHMARK_TEMPLATE(BM_CurrentRegulatorFlatReference, float);
BENCHMARK_TEMPLATE(BM_CurrentRegulatorFlatReference, double);
