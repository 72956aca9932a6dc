// The coil's commissioning test (CoilIdentification, one step per PWM period, run once at
// power-up) in float and double: one whole test per iteration on a recorded current, beside a
// flat hand-written version of the same arithmetic (checked to give the same voltages, bit for
// bit). Items are PWM periods, so a step's cost reads from one run.
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>

#include <benchmark/benchmark.h>

#include <ehvalve/control/coil_identification.hpp>
#include <ehvalve/plant/coil.hpp>

namespace {

// A sensed current the compiler cannot fold: 0.4 A with a 1 kHz triangle of ±75 mA and 1 mA of
// pseudo-noise.
template <class S>
struct CurrentRecord {
  std::array<S, 1024> sample{};
  CurrentRecord() {
    for (std::size_t i = 0; i < sample.size(); ++i) {
      const S phase = S(i % 20) / S(20);
      const S triangle = phase < S(0.5) ? S(4) * phase - S(1) : S(3) - S(4) * phase;
      sample[i] = S(0.4) + S(0.075) * triangle + S(1e-3) * std::sin(S(1.7) * S(i));
    }
  }
};

// The test written out by hand with the block's default parameters: the bridge off (the offset
// over its second half), the settling time, then the sums over whole squares.
template <class S>
struct FlatCoilTest {
  S dc_v, square_v, cos_step, sin_step;
  unsigned offset_periods, settle_periods, half_period, measured_periods;
  unsigned period = 0, offset_count = 0, measured = 0;
  S offset_sum = S(0), current_sum = S(0), voltage_sum = S(0);
  S current_cos = S(0), current_sin = S(0), voltage_cos = S(0), voltage_sin = S(0);
  S c = S(1), s = S(0), last_v = S(0);

  [[nodiscard]] bool done() const { return measured >= measured_periods; }

  S step(S i) {
    if (done()) return S(0);
    const unsigned square = 2 * half_period;
    if (period < offset_periods) {
      if (2 * period >= offset_periods) {
        offset_sum += i;
        ++offset_count;
      }
    } else if (period > offset_periods) {
      const unsigned k = period - offset_periods - 1, j = k % square;
      if (k >= settle_periods && (measured > 0 || j == 0)) {
        if (j == 0) {
          c = S(1);
          s = S(0);
        }
        current_sum += i;
        voltage_sum += last_v;
        current_cos += i * c;
        current_sin += i * s;
        voltage_cos += last_v * c;
        voltage_sin += last_v * s;
        ++measured;
        const S next_c = c * cos_step - s * sin_step;
        s = s * cos_step + c * sin_step;
        c = next_c;
      }
    }
    ++period;
    S out = S(0);
    if (period > offset_periods && !done()) {
      const unsigned k = period - offset_periods - 1;
      out = (k % square) < half_period ? dc_v + square_v : dc_v - square_v;
    }
    last_v = out;
    return out;
  }
};

template <class S>
FlatCoilTest<S> flat_test(const ehvalve::CurrentRegulatorParams<S>& drive) {
  const ehvalve::CoilIdentificationParams<S> p{};
  S c{}, s{};
  ehvalve::detail::series_cos_sin(S(3.141592653589793) / static_cast<S>(p.half_period), c, s);
  return {drive.resistance_ohm * p.test_current_a,
          p.square_v,
          c,
          s,
          p.offset_periods,
          p.settle_periods,
          p.half_period,
          p.measured_squares * 2 * p.half_period};
}

// The flat version's L̂ from its sums, the block's estimate() written out (no checks).
template <class S>
S flat_inductance_h(const FlatCoilTest<S>& f, S period_s) {
  const S n = static_cast<S>(f.measured);
  const S offset = f.offset_sum / static_cast<S>(f.offset_count);
  const S r = (f.voltage_sum / n) / (f.current_sum / n - offset);
  const S ir = f.current_cos, ii = -f.current_sin, ur = f.voltage_cos, ui = -f.voltage_sin;
  const S b = f.sin_step / ((ui * ir - ur * ii) / (ir * ir + ii * ii));
  const S y = b * r;
  S term = y, log_sum = S(0);
  for (int k = 1; k <= 40; ++k) {
    log_sum += term / static_cast<S>(k);
    term *= y;
  }
  return period_s * r / log_sum;
}

// The block and the flat version agree on every voltage of a whole test and on the L̂ of its
// sums, bit for bit.
template <class S>
bool flat_matches_block() {
  const ehvalve::CurrentRegulatorParams<S> drive{};
  ehvalve::CoilIdentification<S> id({}, drive);
  FlatCoilTest<S> flat = flat_test(drive);
  // Each on its own copy of the plant's coil model (noiseless, 10 steps of 5 µs per period), the
  // voltage of one period applied over the next.
  ehvalve::CoilParams<S> coil{};
  coil.sense_noise_a = S(0);
  ehvalve::Coil<S> block_coil(coil, S(0), S(5e-6), 1), flat_coil(coil, S(0), S(5e-6), 1);
  S block_applied = S(0), flat_applied = S(0);
  while (!id.done() || !flat.done()) {
    const S block_v = id.step(block_coil.sense()), flat_v = flat.step(flat_coil.sense());
    if (std::memcmp(&block_v, &flat_v, sizeof(S)) != 0 || id.done() != flat.done()) return false;
    for (int j = 0; j < 10; ++j) {
      block_coil.step(block_applied, S(0));
      flat_coil.step(flat_applied, S(0));
    }
    block_applied = block_v;
    flat_applied = flat_v;
  }
  const S block_l = id.estimate().inductance_h, flat_l = flat_inductance_h(flat, drive.period_s());
  return id.estimate().validation.ok() && std::memcmp(&block_l, &flat_l, sizeof(S)) == 0;
}

template <class S>
void BM_CoilIdentificationTest(benchmark::State& state) {
  const CurrentRecord<S> rec;
  const ehvalve::CurrentRegulatorParams<S> drive{};
  std::size_t periods = 0;
  for (auto _ : state) {
    ehvalve::CoilIdentification<S> id({}, drive);
    std::size_t k = 0;
    while (!id.done()) benchmark::DoNotOptimize(id.step(rec.sample[k++ & 1023]));
    benchmark::DoNotOptimize(id.estimate());
    periods += k;
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(periods));
}

template <class S>
void BM_CoilIdentificationFlatReference(benchmark::State& state) {
  if (!flat_matches_block<S>()) {
    state.SkipWithError("the flat reference differs from CoilIdentification");
    return;
  }
  const CurrentRecord<S> rec;
  const ehvalve::CurrentRegulatorParams<S> drive{};
  std::size_t periods = 0;
  for (auto _ : state) {
    FlatCoilTest<S> flat = flat_test(drive);
    std::size_t k = 0;
    while (!flat.done()) benchmark::DoNotOptimize(flat.step(rec.sample[k++ & 1023]));
    benchmark::DoNotOptimize(flat.current_cos + flat.voltage_sin);
    periods += k;
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(periods));
}

}  // namespace

BENCHMARK_TEMPLATE(BM_CoilIdentificationTest, float);
BENCHMARK_TEMPLATE(BM_CoilIdentificationTest, double);
BENCHMARK_TEMPLATE(BM_CoilIdentificationFlatReference, float);
BENCHMARK_TEMPLATE(BM_CoilIdentificationFlatReference, double);
