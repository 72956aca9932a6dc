// The predictor tick (eqs. 13-17) in float and double beside a flat hand-written version of the
// same order-4 recursion, so the cost of the generic template reads as a ratio from one run.
#include <array>
#include <cmath>
#include <cstddef>

#include <benchmark/benchmark.h>

#include <ehvalve/control/emc_predictor.hpp>
#include <ehvalve/design/predictor_design.hpp>

namespace {

// A measured-position record that the compiler cannot fold: 1 mm sine plus a small dither.
template <class S>
std::array<S, 1024> measurements() {
  std::array<S, 1024> y{};
  for (std::size_t i = 0; i < y.size(); ++i)
    y[i] = S(1e-3) * std::sin(S(0.0123) * S(i)) + S(1e-6) * S(i % 7);
  return y;
}

// The paper's order-4 predictor written out by hand, no arrays, no templates on the order.
template <class S>
struct FlatPredictor {
  S beta, l_a, l_d, m_a, m_d;
  S x = S(0), v = S(0), d = S(0), q = S(0);

  S update(S y, S& rate, S& acceleration) {
    const S e = y - x;
    const S a = d + l_a * e + m_a * q;
    const S out = x;
    rate = v;
    acceleration = a;
    x += v;
    v += a;
    d += l_d * e + m_d * q;
    q = (S(1) - beta) * q + e;
    return out;
  }
};

template <class S>
void BM_PredictorTick(benchmark::State& state) {
  const auto y = measurements<S>();
  ehvalve::EmcPredictor<S> p(ehvalve::paper_predictor_gains<S>());
  p.reset(S(0));
  std::size_t i = 0;
  for (auto _ : state) {
    const auto out = p.update(y[i++ & 1023]);
    benchmark::DoNotOptimize(out);
  }
  state.SetItemsProcessed(state.iterations());
}

template <class S>
void BM_PredictorFlatReference(benchmark::State& state) {
  const auto y = measurements<S>();
  const auto g = ehvalve::paper_predictor_gains<S>();
  FlatPredictor<S> p{g.beta, g.l_a, g.l_d[0], g.m_a, g.m_d[0]};
  std::size_t i = 0;
  for (auto _ : state) {
    S rate, acceleration;
    const S position = p.update(y[i++ & 1023], rate, acceleration);
    benchmark::DoNotOptimize(position);
    benchmark::DoNotOptimize(rate);
    benchmark::DoNotOptimize(acceleration);
  }
  state.SetItemsProcessed(state.iterations());
}

// A longer drift chain (order 6) for the cost of the generic form.
template <class S>
void BM_PredictorTickOrder6(benchmark::State& state) {
  const auto y = measurements<S>();
  ehvalve::EmcPredictor<S, 6> p(
      ehvalve::design_predictor<S, 6>({S(0.8), S(0.46), S(0.26), S(0.15), S(0.087), S(0.05)})
          .gains);
  p.reset(S(0));
  std::size_t i = 0;
  for (auto _ : state) {
    const auto out = p.update(y[i++ & 1023]);
    benchmark::DoNotOptimize(out);
  }
  state.SetItemsProcessed(state.iterations());
}

}  // namespace

BENCHMARK_TEMPLATE(BM_PredictorTick, float);
BENCHMARK_TEMPLATE(BM_PredictorTick, double);
BENCHMARK_TEMPLATE(BM_PredictorFlatReference, float);
BENCHMARK_TEMPLATE(BM_PredictorFlatReference, double);
BENCHMARK_TEMPLATE(BM_PredictorTickOrder6, float);
BENCHMARK_TEMPLATE(BM_PredictorTickOrder6, double);
