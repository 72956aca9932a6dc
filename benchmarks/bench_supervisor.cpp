// The supervision blocks' host cost per tick: the innovation monitor beside a flat hand-written
// version of the same arithmetic (frozen and change tests, the noise estimate), and the whole
// supervised tick beside the bare PositionController tick, in float and double.
#include <array>
#include <bit>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <type_traits>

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

// InnovationMonitor::update written out flat, the same arithmetic in the same order: the ring of
// model errors over W ticks, the frozen and change tests with the acceleration allowance (κ·A)²,
// the two quiet ticks after a verdict, the noise estimate (a running mean, then exponential) and
// the held acceleration. Checked against the monitor before it is timed.
template <class S>
struct FlatInnovation {
  S freeze2, sig2_third, allowance2, min_noise2, gain, lag, acc_gain, hold_decay;
  unsigned noise_ticks, freeze_ticks, window, persist;
  std::array<S, ehvalve::InnovationMonitorParams<S>::max_window> errors{};
  S noise2 = S(0), last = S(0), last_d1 = S(0), acc = S(0), held = S(0);
  unsigned learnt = 0, head = 0, history = 0, still = 0, far_count = 0, quiet = 0;
  explicit FlatInnovation(const ehvalve::InnovationMonitorParams<S>& p)
      : freeze2(p.freeze_ratio * p.freeze_ratio),
        sig2_third(p.sigmas * p.sigmas / S(3)),
        allowance2(p.model_change_m * p.model_change_m),
        min_noise2(S(6e-4) * p.noise_m * p.noise_m),
        gain(S(1) / static_cast<S>(p.noise_ticks)),
        lag(p.acceleration_lag_ticks),
        acc_gain(S(1) / static_cast<S>(p.acceleration_ticks)),
        hold_decay(S(1) - S(1) / static_cast<S>(p.acceleration_hold_ticks)),
        noise_ticks(p.noise_ticks),
        freeze_ticks(p.freeze_ticks),
        window(p.window_ticks),
        persist(p.persist_ticks) {}
  int update(S y, S x) {
    const S e = y - x;
    if (history < 2) {  // the first two readings start the differences and fill the ring
      last_d1 = history == 0 ? S(0) : y - last;
      errors.fill(e);
      last = y;
      head = 0;
      ++history;
      return 0;
    }
    const S d1 = y - last, d2 = d1 - last_d1;
    last = y;
    last_d1 = d1;
    const S change = e - errors[head];
    errors[head] = e;
    head = head + 1 == window ? 0 : head + 1;
    const bool st = freeze_ticks > 0 && noise2 > min_noise2 && d1 * d1 < freeze2 * noise2;
    still = st ? (still < freeze_ticks ? still + 1 : still) : 0U;
    const S lagged = lag * held;
    const bool fa = change * change > sig2_third * noise2 + allowance2 + lagged * lagged;
    far_count = fa ? (far_count < persist ? far_count + 1 : far_count) : 0U;
    const int status =
        freeze_ticks > 0 && still >= freeze_ticks ? 1 : (far_count >= persist ? 2 : 0);
    if (status != 0) quiet = 2;
    if (status == 0 && !st && !fa) {
      if (quiet > 0) {
        --quiet;
      } else {
        if (learnt < noise_ticks) {
          ++learnt;
          noise2 += (d2 * d2 - noise2) / static_cast<S>(learnt);
        } else {
          noise2 += gain * (d2 * d2 - noise2);
        }
        acc += acc_gain * (d2 - acc);
        const S a = acc < S(0) ? -acc : acc;
        held = a > hold_decay * held ? a : hold_decay * held;
      }
    }
    return status;
  }
};

// Warms both up on the same readings (past the running mean of the noise estimate) and checks
// that they agree on every verdict and on the noise estimate: otherwise the ratio means nothing.
template <class S>
bool warm_up(const Readings<S>& in, ehvalve::InnovationMonitor<S>& m, FlatInnovation<S>& f) {
  bool same = true;
  for (std::size_t k = 0; k < 4096; ++k) {
    const auto a = m.update(in.y[k & 1023], in.x[k & 1023]);
    same = same && static_cast<int>(a) == f.update(in.y[k & 1023], in.x[k & 1023]);
  }
  const auto equal = [](S a, S b) {  // bit for bit: a NaN in either fails
    using Bits = std::conditional_t<sizeof(S) == 4, std::uint32_t, std::uint64_t>;
    return std::bit_cast<Bits>(a) == std::bit_cast<Bits>(b);
  };
  return same && equal(m.noise_variance_m2(), f.noise2 / S(6)) &&
         equal(m.acceleration_m_per_tick2(), f.held);
}

template <class S>
void BM_InnovationMonitorTick(benchmark::State& state) {
  const Readings<S> in;
  ehvalve::InnovationMonitor<S> m(ehvalve::InnovationMonitorParams<S>{});
  FlatInnovation<S> f(ehvalve::InnovationMonitorParams<S>{});
  if (!warm_up(in, m, f)) state.SkipWithError("the flat reference disagrees with the monitor");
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
  ehvalve::InnovationMonitor<S> m(ehvalve::InnovationMonitorParams<S>{});
  FlatInnovation<S> f(ehvalve::InnovationMonitorParams<S>{});
  if (!warm_up(in, m, f)) state.SkipWithError("the flat reference disagrees with the monitor");
  std::size_t i = 0;
  for (auto _ : state) {
    const int s = f.update(in.y[i & 1023], in.x[i & 1023]);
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

// The drift monitor's tick alone, on a slow ramp of the integral current below its threshold.
template <class S>
void BM_DriftMonitorTick(benchmark::State& state) {
  const Readings<S> in;
  ehvalve::DriftMonitor<S> m(ehvalve::DriftMonitorParams<S>{}, S(100e-6));
  std::size_t i = 0;
  for (auto _ : state) {
    const bool tripped = m.update(S(1.5) + S(1e-6) * static_cast<S>(i & 1023), in.r[i & 1023]);
    ++i;
    benchmark::DoNotOptimize(tripped);
  }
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
BENCHMARK_TEMPLATE(BM_DriftMonitorTick, float);
BENCHMARK_TEMPLATE(BM_DriftMonitorTick, double);
BENCHMARK_TEMPLATE(BM_UnsupervisedControllerTick, float);
BENCHMARK_TEMPLATE(BM_UnsupervisedControllerTick, double);
