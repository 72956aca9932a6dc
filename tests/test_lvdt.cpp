#include <algorithm>
#include <cmath>
#include <complex>
#include <cstring>
#include <numbers>
#include <support/allocation_counter.hpp>
#include <vector>

#include <catch2/catch.hpp>

#include <ehvalve/plant/lvdt.hpp>

// Bit-identical: what "reproducible" and "exactly" mean here (and no -Wfloat-equal).
template <class S>
bool identical(S a, S b) {
  return std::memcmp(&a, &b, sizeof(S)) == 0;
}

using ehvalve::Lvdt;
using ehvalve::SensorParams;

namespace {
constexpr double step_s = 5e-6;
constexpr double pi = std::numbers::pi;

template <class S>
SensorParams<S> quiet() {
  SensorParams<S> p{};
  p.noise_density_m_per_sqrt_hz = S(0);
  p.ripple_amplitude_v = {};
  return p;
}

// |H_d| of the exact discretisation y+ = y + g*(u - y): g/|1 - (1 - g)*e^{-jwh}|.
double filter_magnitude(double filter_gain, double frequency_hz) {
  const std::complex<double> z = std::polar(1.0, -2 * pi * frequency_hz * step_s);
  return filter_gain / std::abs(1.0 - (1.0 - filter_gain) * z);
}

// The amplitude and phase of the component at `frequency_hz` of y (whole periods in y).
std::complex<double> fundamental(const std::vector<double>& y, double frequency_hz) {
  std::complex<double> sum{};
  for (std::size_t n = 0; n < y.size(); ++n)
    sum += y[n] * std::polar(1.0, -2 * pi * frequency_hz * step_s * static_cast<double>(n));
  return 2.0 * sum / static_cast<double>(y.size());
}

// Test-local Welch estimate: Hann-windowed segments of 2^bits, half overlap, one-sided PSD.
std::vector<double> welch_psd(const std::vector<double>& y, int bits) {
  const std::size_t length = std::size_t{1} << bits;
  std::vector<double> window(length), psd(length / 2 + 1, 0.0);
  double window_power = 0;
  for (std::size_t n = 0; n < length; ++n) {
    window[n] = 0.5 - 0.5 * std::cos(2 * pi * static_cast<double>(n) / static_cast<double>(length));
    window_power += window[n] * window[n];
  }
  std::vector<std::complex<double>> buffer(length);
  int segments = 0;
  for (std::size_t start = 0; start + length <= y.size(); start += length / 2, ++segments) {
    for (std::size_t n = 0; n < length; ++n) {  // bit-reversed load for an in-place radix-2 FFT
      std::size_t r = 0;
      for (int b = 0; b < bits; ++b) r |= ((n >> b) & 1U) << (bits - 1 - b);
      buffer[r] = y[start + n] * window[n];
    }
    for (std::size_t half = 1; half < length; half *= 2) {
      const std::complex<double> root = std::polar(1.0, -pi / static_cast<double>(half));
      for (std::size_t block = 0; block < length; block += 2 * half) {
        std::complex<double> twiddle = 1.0;
        for (std::size_t k = 0; k < half; ++k, twiddle *= root) {
          const std::complex<double> odd = twiddle * buffer[block + k + half];
          buffer[block + k + half] = buffer[block + k] - odd;
          buffer[block + k] += odd;
        }
      }
    }
    for (std::size_t k = 0; k < psd.size(); ++k)
      psd[k] +=
          (k == 0 || k == length / 2 ? 1.0 : 2.0) * std::norm(buffer[k]) * step_s / window_power;
  }
  for (double& v : psd) v /= segments;
  return psd;
}
}  // namespace

TEMPLATE_TEST_CASE("LVDT DC gain is K_s(1 + dK_s) plus the bias, saturating at V_max", "[lvdt]",
                   float, double) {
  using S = TestType;
  const SensorParams<S> p = quiet<S>();
  Lvdt<S> sensor(p, S(step_s), 1);
  const double gain = 3300 * 1.005;
  for (const double x : {0.0, 1e-3, -2.5e-3}) {
    sensor.reset(S(x));
    REQUIRE(static_cast<double>(sensor.output_v()) == Approx(gain * x + 5e-3).epsilon(1e-6));
    for (int n = 0; n < 100; ++n) sensor.step(S(x));
    REQUIRE(static_cast<double>(sensor.output_v()) == Approx(gain * x + 5e-3).epsilon(1e-6));
  }
  sensor.reset(S(0));
  for (int n = 0; n < 4000; ++n) sensor.step(S(5e-3));  // 16.6 V unsaturated
  REQUIRE(identical(sensor.output_v(), S(10)));
  for (int n = 0; n < 4000; ++n) sensor.step(S(-5e-3));
  REQUIRE(identical(sensor.output_v(), S(-10)));
}

TEMPLATE_TEST_CASE("LVDT is -3 dB and -45 degrees at 500 Hz", "[lvdt]", float, double) {
  using S = TestType;
  Lvdt<S> sensor(quiet<S>(), S(step_s), 1);
  const double amplitude_m = 0.5e-3, f = 500;
  std::vector<double> y;
  for (int n = 0; n < 60000; ++n) {       // 0.3 s; keep the last 0.2 s = 100 periods of 400 steps
    const double t = (n + 0.5) * step_s;  // the input held over a step is its midpoint value
    const S v = sensor.step(S(amplitude_m * std::sin(2 * pi * f * t)));
    if (n >= 20000) y.push_back(static_cast<double>(v) - 5e-3);
  }
  const std::complex<double> c = fundamental(y, f);
  // The response to sin(wt) is |H|*sin(wt + arg H): the DFT term is -j*|H|*e^{j(arg H + w t0)}.
  const double t0 = 20001 * step_s;  // the first kept sample is the output at the end of step 20000
  const std::complex<double> h = c * std::complex<double>(0, 1) *
                                 std::polar(1.0, -2 * pi * f * t0) / (3300 * 1.005 * amplitude_m);
  REQUIRE(std::abs(h) == Approx(1 / std::sqrt(2.0)).epsilon(1e-3));
  REQUIRE(std::arg(h) * 180 / pi == Approx(-45).margin(0.2));
}

TEMPLATE_TEST_CASE("LVDT white noise has the one-sided density set (Welch)", "[lvdt]", float,
                   double) {
  using S = TestType;
  SensorParams<S> p{};
  p.ripple_amplitude_v = {};
  Lvdt<S> sensor(p, S(step_s), 9);
  std::vector<double> y(1 << 20);  // 5.2 s
  const std::size_t allocations = ehvalve::test::allocations_during([&] {
    for (double& v : y) v = static_cast<double>(sensor.step(S(0))) - 5e-3;
  });
  REQUIRE(allocations == 0);
  const auto psd = welch_psd(y, 12);  // 48.8 Hz bins, 511 segments
  const double bin_hz = 1 / (step_s * 4096), expected = 0.04e-6 * 3300;  // A_n*K_s, V/sqrt(Hz)
  // Between 100 Hz and 2 kHz, undo the 500 Hz filter and average: about 10^4 degrees of freedom.
  double sum = 0;
  int bins = 0;
  for (std::size_t k = 2; static_cast<double>(k) * bin_hz <= 2000; ++k, ++bins) {
    const double magnitude = filter_magnitude(static_cast<double>(sensor.filter_gain()),
                                              static_cast<double>(k) * bin_hz);
    sum += psd[k] / (magnitude * magnitude);
  }
  REQUIRE(std::sqrt(sum / bins) == Approx(expected).epsilon(0.1));
  REQUIRE(std::sqrt(sum / bins) == Approx(expected).epsilon(0.02));
}

TEMPLATE_TEST_CASE("LVDT ripple sits at k*f_s with E_k through the filter", "[lvdt]", float,
                   double) {
  using S = TestType;
  SensorParams<S> p = quiet<S>();
  p.ripple_amplitude_v = {S(10e-3), S(3e-3), S(1e-3)};
  Lvdt<S> sensor(p, S(step_s), 4);
  std::vector<double> y;
  for (int n = 0; n < 40000; ++n) {  // keep 0.1 s: 480 periods of 4.8 kHz in 20000 steps
    const S v = sensor.step(S(0));
    if (n >= 20000) y.push_back(static_cast<double>(v) - 5e-3);
  }
  const double g = static_cast<double>(sensor.filter_gain());
  for (int k = 1; k <= 3; ++k) {
    const double f = 4800.0 * k;
    const double expected =
        static_cast<double>(p.ripple_amplitude_v[static_cast<std::size_t>(k - 1)]) *
        filter_magnitude(g, f);
    REQUIRE(std::abs(fundamental(y, f)) == Approx(expected).epsilon(1e-3));
  }
  // Nothing between the harmonics or at DC.
  for (const double f : {2400.0, 7200.0, 12000.0, 50.0})
    REQUIRE(std::abs(fundamental(y, f)) < 1e-3 * 10e-3 * filter_magnitude(g, 4800));
  REQUIRE(std::abs(fundamental(y, 0.0)) < 1e-6);
}

TEMPLATE_TEST_CASE("LVDT noise and ripple phases are reproducible from the seed", "[lvdt]", float,
                   double) {
  using S = TestType;
  const SensorParams<S> p{};
  Lvdt<S> a(p, S(step_s), 21), b(p, S(step_s), 21), c(p, S(step_s), 22);
  bool same = true, differs = false;
  for (int n = 0; n < 10000; ++n) {
    const S va = a.step(S(1e-4)), vb = b.step(S(1e-4)), vc = c.step(S(1e-4));
    same = same && identical(va, vb);
    differs = differs || !identical(va, vc);
  }
  REQUIRE(same);
  REQUIRE(differs);
  // The ripple alone differs with the seed too (its phases are drawn from it).
  SensorParams<S> ripple_only = p;
  ripple_only.noise_density_m_per_sqrt_hz = S(0);
  Lvdt<S> d(ripple_only, S(step_s), 21), e(ripple_only, S(step_s), 22);
  double largest = 0;
  for (int n = 0; n < 2000; ++n)
    largest = std::max(largest, std::abs(static_cast<double>(d.step(S(0)) - e.step(S(0)))));
  REQUIRE(largest > 1e-4);
}
