// The supervision blocks' host cost per tick: the innovation monitor beside a flat hand-written
// version of the same arithmetic (frozen and change tests, the noise estimate), and the whole
// supervised tick beside the bare PositionController tick, in float and double.
#include <array>
#include <cmath>
#include <cstddef>

#include <benchmark/benchmark.h>

#include <ehvalve/control/innovation_monitor.hpp>
#include <ehvalve/control/supervisor.hpp>
#include <ehvalve/design/gain_design.hpp>

namespace {

// A moving reading with a dither and the prediction beside it, records the compiler cannot fold.
template <class S>
struct Readings {
  std::array<S, 1024> y{}, x{}, v{}, r{};
  Readings() {
    for (std::size_t i = 0; i < y.size(); ++i) {
      r[i] = S(0.8e-3) * std::sin(S(6.2831853) * S(i) / S(1024));  // periodic over the record
      // The spool as the loop moves it: the reference about 2 ms late (filter and loop delay).
      x[i] = S(0.8e-3) * std::sin(S(6.2831853) * (S(i) - S(20)) / S(1024));
      y[i] = x[i] + S(0.5e-6) * S(static_cast<int>(i % 8) - 4);
      v[i] = S(5e-3) + S(3300) * y[i];
    }
  }
};

// InnovationMonitor::update written out: the same tests, the same estimate (its steady state).
template <class S>
struct FlatInnovation {
  S freeze2, sig2_third, allowance2, min_noise2, gain;
  unsigned freeze_ticks, persist;
  S noise2 = S(1e-12), last = S(0), last_d1 = S(0), last_e = S(0);
  unsigned still = 0, far_count = 0;
  explicit FlatInnovation(const ehvalve::InnovationMonitorParams<S>& p)
      : freeze2(p.freeze_ratio * p.freeze_ratio),
        sig2_third(p.sigmas * p.sigmas / S(3)),
        allowance2(p.model_change_m * p.model_change_m),
        min_noise2(S(6e-4) * p.noise_m * p.noise_m),
        gain(S(1) / static_cast<S>(p.noise_ticks)),
        freeze_ticks(p.freeze_ticks),
        persist(p.persist_ticks) {}
  int update(S y, S x) {
    const S e = y - x, d1 = y - last, d2 = d1 - last_d1, change = e - last_e;
    last = y;
    last_d1 = d1;
    last_e = e;
    const bool st = noise2 > min_noise2 && d1 * d1 < freeze2 * noise2;
    still = st ? (still < freeze_ticks ? still + 1 : still) : 0U;
    const bool fa = change * change > sig2_third * noise2 + allowance2;
    far_count = fa ? (far_count < persist ? far_count + 1 : far_count) : 0U;
    const int status = still >= freeze_ticks ? 1 : (far_count >= persist ? 2 : 0);
    if (status == 0 && !st && !fa) noise2 += gain * (d2 * d2 - noise2);
    return status;
  }
};

template <class S>
void BM_InnovationMonitorTick(benchmark::State& state) {
  const Readings<S> in;
  ehvalve::InnovationMonitor<S> m(ehvalve::InnovationMonitorParams<S>{});
  for (std::size_t k = 0; k < 4096; ++k) (void)m.update(in.y[k & 1023], in.x[k & 1023]);  // learnt
  std::size_t i = 0;
  for (auto _ : state) {
    const auto s = m.update(in.y[i & 1023], in.x[i & 1023]);
    ++i;
    benchmark::DoNotOptimize(s);
  }
  state.SetItemsProcessed(state.iterations());
}

template <class S>
void BM_InnovationMonitorFlatReference(benchmark::State& state) {
  const Readings<S> in;
  FlatInnovation<S> m(ehvalve::InnovationMonitorParams<S>{});
  std::size_t i = 0;
  for (auto _ : state) {
    const int s = m.update(in.y[i & 1023], in.x[i & 1023]);
    ++i;
    benchmark::DoNotOptimize(s);
  }
  state.SetItemsProcessed(state.iterations());
}

// The whole supervised tick (range checks, innovation, deviation, controller) and, beside it,
// the controller alone: the difference is what supervision costs per tick.
template <class S>
void BM_SupervisedTick(benchmark::State& state) {
  const Readings<S> in;
  ehvalve::Supervisor<S> s(ehvalve::SupervisorParams<S>{},
                           ehvalve::make_digital_controller_params(ehvalve::ValveParams<S>{}));
  s.reset_bumpless(in.r[0], in.v[0], S(1.5));
  std::size_t i = 0;
  for (auto _ : state) {
    const S out = s.step(in.r[i & 1023], in.v[i & 1023]);
    ++i;
    benchmark::DoNotOptimize(out);
  }
  // The figure counts only for the active loop with every monitor judging.
  if (s.state() != ehvalve::DeviceState::active) state.SkipWithError(ehvalve::to_string(s.fault()));
  state.SetItemsProcessed(state.iterations());
}

template <class S>
void BM_UnsupervisedControllerTick(benchmark::State& state) {
  const Readings<S> in;
  ehvalve::DigitalController<S> c(
      ehvalve::make_digital_controller_params(ehvalve::ValveParams<S>{}));
  c.reset_bumpless(in.r[0], in.v[0], S(1.5));
  std::size_t i = 0;
  for (auto _ : state) {
    const S out = c.step(in.r[i & 1023], in.v[i & 1023]);
    ++i;
    benchmark::DoNotOptimize(out);
  }
  state.SetItemsProcessed(state.iterations());
}

}  // namespace

BENCHMARK_TEMPLATE(BM_InnovationMonitorTick, float);
BENCHMARK_TEMPLATE(BM_InnovationMonitorTick, double);
BENCHMARK_TEMPLATE(BM_InnovationMonitorFlatReference, float);
BENCHMARK_TEMPLATE(BM_InnovationMonitorFlatReference, double);
BENCHMARK_TEMPLATE(BM_SupervisedTick, float);
BENCHMARK_TEMPLATE(BM_SupervisedTick, double);
BENCHMARK_TEMPLATE(BM_UnsupervisedControllerTick, float);
BENCHMARK_TEMPLATE(BM_UnsupervisedControllerTick, double);
