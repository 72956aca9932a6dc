// docs/MODEL.md §5's metrics on signals whose answer is known in closed form: delayed copies, pure
// sines, first-order and rate-limited square responses, white noise of known density.
#include <algorithm>
#include <cmath>
#include <complex>
#include <cstddef>
#include <numbers>
#include <random>
#include <span>
#include <vector>

#include <catch2/catch.hpp>

#include <ehvalve/sim/metrics.hpp>
#include <ehvalve/sim/reference.hpp>

#include "support/tolerance.hpp"

using ehvalve::FrequencyPoint;
using ehvalve::Reference;
using ehvalve::Status;
using ehvalve::Waveform;

namespace {

template <class S>
constexpr S dt = S(100e-6);  // the tick

// r(t_k) and x(t_k) = r(t_k - delay) + offset, both from the continuous reference.
template <class S>
void delayed_copy(const Reference<S>& ref, S delay_s, S offset_m, std::size_t n, std::vector<S>& r,
                  std::vector<S>& x) {
  r.resize(n);
  x.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    const double t = static_cast<double>(k) * double(dt<S>);
    r[k] = ref(static_cast<S>(t));
    x[k] = ref(static_cast<S>(t - double(delay_s))) + offset_m;
  }
}

template <class S>
std::span<const S> view(const std::vector<S>& v) {
  return std::span<const S>(v);
}

}  // namespace

TEMPLATE_TEST_CASE("delay of a delayed triangle recovered to sub-tick accuracy, offset fitted",
                   "[metrics][delay]", float, double) {
  using S = TestType;
  const auto ref = Reference<S>::from_stroke(Waveform::triangle, S(0.7), S(10), S(1.25e-3));
  std::vector<S> r, x;
  for (const double delay : {0.0, 0.73e-3, 2.3456e-3, 3.05e-3, 9.87e-3}) {
    for (const double offset : {0.0, 3e-6, -50e-6}) {
      delayed_copy(ref, S(delay), S(offset), 5000, r, x);
      const auto fit = ehvalve::fit_delay(view(r), view(x), dt<S>, ref.period_s());
      REQUIRE(fit.status == Status::ok);
      CHECK(fit.first == 1000);
      // the only model error is the chord across the 10 corners (a 0.5 s record): tiny
      CHECK(std::abs(double(fit.delay_s) - delay) <= 0.002 * double(dt<S>));
      CHECK(std::abs(double(fit.offset_m) - offset) <= 0.02e-6);
    }
  }
}

TEMPLATE_TEST_CASE("the residual counts the offset; eq. 9 spikes by 2 r_dot tau at the corners",
                   "[metrics][delay]", float, double) {
  using S = TestType;
  const auto ref = Reference<S>::from_stroke(Waveform::triangle, S(0.7), S(10), S(1.25e-3));
  const S delay = S(3e-3), offset = S(4e-6);
  std::vector<S> r, x;
  delayed_copy(ref, delay, offset, 5000, r, x);
  const auto t = ehvalve::tracking(view(r), view(x), dt<S>, ref.period_s());
  CHECK(t.delay.delay_s == Approx(3e-3).epsilon(1e-3));
  CHECK(t.residual.rms == Approx(4e-6).epsilon(0.01));
  CHECK(t.residual.max_abs == Approx(4e-6).epsilon(0.05));
  // docs/MODEL.md §5: ≈ 210 µm at 70 %, 10 Hz, 3 ms; sampled, the largest is one tick after the
  // corner.
  const double slope = 4 * 0.875e-3 * 10;
  CHECK(double(t.eq9.max_abs) <= 2 * slope * 3e-3 + 4e-6 + 1e-9);
  CHECK(double(t.eq9.max_abs) >= 2 * slope * (3e-3 - 100e-6) - 4e-6);
}

TEMPLATE_TEST_CASE("delay of a delayed sine; an empty window is reported", "[metrics][delay]",
                   float, double) {
  using S = TestType;
  const Reference<S> ref{Waveform::sine, S(0.0625e-3), S(37), S(0)};
  std::vector<S> r, x;
  delayed_copy(ref, S(1.234e-3), S(1e-6), 4000, r, x);
  const auto fit = ehvalve::fit_delay(view(r), view(x), dt<S>, ref.period_s());
  REQUIRE(fit.status == Status::ok);
  // linear interpolation of a sine at 37 Hz sampled at 10 kHz: bias far below 1 % of a tick
  CHECK(std::abs(double(fit.delay_s) - 1.234e-3) <= 0.01 * double(dt<S>));
  const auto empty = ehvalve::fit_delay(view(r), view(x), dt<S>, S(1));
  CHECK(empty.status == Status::out_of_range);
  CHECK(ehvalve::delay_residual(view(r), view(x), dt<S>, empty).empty());
}

TEMPLATE_TEST_CASE("fundamental of a pure sine: gain and phase exact, harmonics rejected",
                   "[metrics][frequency]", float, double) {
  using S = TestType;
  const double pi = std::numbers::pi;
  const double f = 40, gain = 0.83, phase = -1.1;  // 250 samples per period
  std::vector<S> r(6000), x(6000);
  for (std::size_t k = 0; k < r.size(); ++k) {
    const double t = static_cast<double>(k) * 100e-6;
    r[k] = static_cast<S>(1e-4 * std::sin(2 * pi * f * t));
    x[k] = static_cast<S>(gain * 1e-4 * std::sin(2 * pi * f * t + phase) + 3e-6 +
                          2e-5 * std::sin(2 * pi * 3 * f * t + 0.4));
  }
  const FrequencyPoint<S> p = ehvalve::frequency_point(view(r), view(x), dt<S>, S(f));
  REQUIRE(p.status == Status::ok);
  const double tol = sizeof(S) >= 8 ? 1e-9 : 2e-4;
  CHECK(p.magnitude == Approx(gain).epsilon(tol));
  CHECK(double(p.phase_deg) == Approx(phase * 180 / pi).margin(tol * 100));
  const auto fx = ehvalve::fit_fundamental(view(x), dt<S>, S(f), 1000, 5000);
  CHECK(double(fx.constant) == Approx(3e-6).margin(tol * 1e-4));
  // too short: no whole period after max(0.1 s, 3 periods)
  CHECK(ehvalve::frequency_point(view(r), view(x), dt<S>, S(2)).status == Status::out_of_range);
}

TEMPLATE_TEST_CASE("sweep of a delayed first-order lag: -3 dB, -90°, delay-like phase",
                   "[metrics][frequency]", float, double) {
  using S = TestType;
  const double pi = std::numbers::pi;
  const auto sweep_of = [&](double delay_s, double corner_hz) {
    std::vector<FrequencyPoint<S>> sweep;
    for (int i = 0; i <= 60; ++i) {
      const double f = std::pow(10.0, 2.5 * i / 60.0);  // 1 Hz to 316 Hz
      const std::complex<double> h = std::exp(std::complex<double>(0, -2 * pi * f * delay_s)) /
                                     std::complex<double>(1, f / corner_hz);
      sweep.push_back(
          {Status::ok, S(f), static_cast<S>(std::abs(h)), static_cast<S>(std::arg(h) * 180 / pi)});
    }
    return sweep;
  };
  const auto lag = sweep_of(1e-3, 150);
  const auto bw = ehvalve::bandwidth_3db(std::span<const FrequencyPoint<S>>(lag));
  REQUIRE(bw.status == Status::ok);
  CHECK(double(bw.frequency_hz) == Approx(150 * std::sqrt(std::pow(10.0, 0.3) - 1)).epsilon(0.01));
  // -90°: 360 f tau + atan(f/fc) = 90°, by bisection
  double lo = 1, hi = 316;
  for (int i = 0; i < 60; ++i) {
    const double mid = 0.5 * (lo + hi);
    (360 * mid * 1e-3 + std::atan(mid / 150) * 180 / pi < 90 ? lo : hi) = mid;
  }
  const auto p90 = ehvalve::phase_90(std::span<const FrequencyPoint<S>>(lag));
  REQUIRE(p90.status == Status::ok);
  CHECK(double(p90.frequency_hz) == Approx(lo).epsilon(0.01));
  CHECK_FALSE(ehvalve::delay_like(std::span<const FrequencyPoint<S>>(lag), S(1e-3)));

  // a pure 10 ms delay: the phase wraps 3 times below 316 Hz; unwrapped it is -360 f tau
  const auto delay = sweep_of(10e-3, 1e12);
  const auto span = std::span<const FrequencyPoint<S>>(delay);
  const std::vector<S> phase = ehvalve::unwrapped_phase_deg(span);
  for (std::size_t i = 0; i < delay.size(); ++i) {
    CHECK(double(phase[i]) == Approx(-360.0 * double(delay[i].frequency_hz) * 10e-3).margin(0.01));
  }
  CHECK(ehvalve::delay_like(span, S(10e-3)));
  CHECK_FALSE(ehvalve::delay_like(span, S(9e-3)));  // 36° off at 100 Hz
  CHECK(ehvalve::bandwidth_3db(span).status == Status::out_of_range);
  CHECK(ehvalve::max_magnitude_deviation_db(span) <= S(1e-3));
  // the lag's worst point up to 100 Hz is 100 Hz itself (a sweep point)
  CHECK(double(ehvalve::max_magnitude_deviation_db(std::span<const FrequencyPoint<S>>(lag))) ==
        Approx(10 * std::log10(1 + (100.0 / 150) * (100.0 / 150))).epsilon(1e-4));
}

TEMPLATE_TEST_CASE("the phase's nearest delay: minimax over the sweep, against the 10 Hz delay",
                   "[metrics][frequency]", float, double) {
  using S = TestType;
  // A 2.5 ms delay with a phase ripple of 7°·cos(π/2·log10 f): +7° at 1 Hz, -7° at 100 Hz, less
  // between. No other delay does better (the error alternates at the ends), so the nearest delay
  // is 2.5 ms, 7° off; one 0.8 ms shorter is 360°·100 Hz·0.8 ms + 7° off, at 100 Hz.
  std::vector<FrequencyPoint<S>> sweep;
  for (int i = 0; i <= 40; ++i) {
    const double f = std::pow(10.0, 2.0 * i / 40.0);
    const double ripple = 7 * std::cos(std::numbers::pi / 2 * std::log10(f));
    sweep.push_back({Status::ok, S(f), S(1), S(std::remainder(-360 * f * 2.5e-3 + ripple, 360.0))});
  }
  sweep.push_back({Status::ok, S(150), S(1), S(120)});  // beyond 100 Hz: left out
  const auto view = std::span<const FrequencyPoint<S>>(sweep);
  const auto fit = ehvalve::fit_phase_delay(view);
  REQUIRE(fit.status == Status::ok);
  CHECK(double(fit.delay_s) == Approx(2.5e-3).margin(2e-6));
  CHECK(double(fit.excess_deg) == Approx(7).margin(0.02));
  // the fit is the minimum: a microsecond either way strays further
  CHECK(ehvalve::phase_excess_deg(view, fit.delay_s) ==
        Approx(double(fit.excess_deg)).margin(1e-3));
  CHECK(ehvalve::phase_excess_deg(view, fit.delay_s + S(2e-6)) > fit.excess_deg);
  CHECK(ehvalve::phase_excess_deg(view, fit.delay_s - S(2e-6)) > fit.excess_deg);
  CHECK(double(ehvalve::phase_excess_deg(view, S(1.7e-3))) ==
        Approx(360 * 100 * 0.8e-3 + 7).margin(0.01));
  CHECK(ehvalve::delay_like(view, fit.delay_s));
  CHECK_FALSE(ehvalve::delay_like(view, fit.delay_s, S(100), S(6.9)));
  CHECK_FALSE(ehvalve::delay_like(view, S(1.7e-3)));

  // the delay stays in [0, max_delay_s]: a phase lead fits best at 0
  std::vector<FrequencyPoint<S>> lead{{Status::ok, S(1), S(1), S(2)},
                                      {Status::ok, S(50), S(1), S(20)}};
  const auto at_zero = ehvalve::fit_phase_delay(std::span<const FrequencyPoint<S>>(lead));
  CHECK(at_zero.delay_s == Approx(0).margin(1e-15));
  CHECK(at_zero.excess_deg == Approx(20));
  // a point not measured in the band: no fit, and no verdict
  sweep[3].status = Status::out_of_range;
  CHECK(ehvalve::fit_phase_delay(view).status == Status::out_of_range);
  CHECK(std::isnan(ehvalve::phase_excess_deg(view, S(2.5e-3))));
  CHECK_FALSE(ehvalve::delay_like(view, S(2.5e-3)));
}

TEMPLATE_TEST_CASE("slew of a first-order square response: t10-90 = tau ln 9", "[metrics][slew]",
                   float, double) {
  using S = TestType;
  // From rest: zero for 5 ms, then a 25 Hz square; the half-size first jump is not counted.
  const Reference<S> ref{Waveform::square, S(0.625e-3), S(25), S(5e-3)};
  const double tau = 0.8e-3, decay = std::exp(-100e-6 / tau);
  const std::size_t n = 4000;  // 0.4 s: 19 full transitions
  std::vector<S> r(n), x(n), speed(n);
  double xk = 0;
  for (std::size_t k = 0; k < n; ++k) {  // exact sampled response to r held from each tick
    r[k] = ref(static_cast<S>(static_cast<double>(k) * 100e-6));
    x[k] = static_cast<S>(xk);
    speed[k] = static_cast<S>(std::abs(double(r[k]) - xk) / tau);
    xk = double(r[k]) + (xk - double(r[k])) * decay;
  }
  const auto s = ehvalve::slew_rate(view(r), view(x), view(speed), dt<S>);
  REQUIRE(s.status == Status::ok);
  CHECK(s.transitions == 19);
  CHECK(double(s.transit_10_90_s) == Approx(tau * std::log(9.0)).epsilon(0.005));
  CHECK(double(s.slew_rate_m_per_s) ==
        Approx(0.8 * 1.25e-3 / (tau * std::log(9.0))).epsilon(0.005));
  CHECK(double(s.t10_s) == Approx(tau * std::log(10.0 / 9)).epsilon(0.02));
  CHECK(double(s.t90_s) == Approx(tau * std::log(10.0)).epsilon(0.005));
  CHECK(double(s.peak_speed_m_per_s) == Approx(1.25e-3 / tau).epsilon(1e-5));
}

TEMPLATE_TEST_CASE("slew of a rate-limited square response is the rate; misses are not counted",
                   "[metrics][slew]", float, double) {
  using S = TestType;
  const Reference<S> ref{Waveform::square, S(0.625e-3), S(50), S(0)};
  const double rate = 0.2;  // m/s: a full transition takes 6.25 ms, inside the 10 ms half period
  std::vector<S> r(3000), x(3000), speed(3000, S(0));
  double xk = 0.625e-3;
  for (std::size_t k = 0; k < r.size(); ++k) {
    r[k] = ref(static_cast<S>(static_cast<double>(k) * 100e-6));
    x[k] = static_cast<S>(xk);
    const double step = std::clamp(double(r[k]) - xk, -rate * 100e-6, rate * 100e-6);
    xk += step;
  }
  const auto s = ehvalve::slew_rate(view(r), view(x), view(speed), dt<S>);
  REQUIRE(s.status == Status::ok);
  CHECK(s.transitions == 29);
  CHECK(double(s.slew_rate_m_per_s) == Approx(rate).epsilon(1e-4));
  CHECK(double(s.transit_10_90_s) == Approx(0.8 * 1.25e-3 / rate).epsilon(1e-4));
  CHECK(double(s.t10_s) == Approx(0.1 * 1.25e-3 / rate).epsilon(1e-3));
  // a response that never reaches 90 % counts nothing
  for (S& v : x) v = S(0.5) * v;
  CHECK(ehvalve::slew_rate(view(r), view(x), view(speed), dt<S>).status == Status::out_of_range);
}

TEST_CASE("radix-2 FFT equals the direct DFT; other lengths are refused", "[metrics][psd]") {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> normal;
  for (const std::size_t n : {1u, 2u, 8u, 64u, 512u}) {
    std::vector<std::complex<double>> x(n);
    for (auto& v : x) v = {normal(rng), normal(rng)};
    std::vector<std::complex<double>> y = x;
    REQUIRE(ehvalve::fft(std::span<std::complex<double>>(y)) == Status::ok);
    for (std::size_t k = 0; k < n; ++k) {
      std::complex<double> direct = 0;
      for (std::size_t i = 0; i < n; ++i) {
        direct += x[i] * std::polar(1.0, -2 * std::numbers::pi * static_cast<double>(k * i % n) /
                                             static_cast<double>(n));
      }
      CHECK(std::abs(y[k] - direct) <= 1e-12 * static_cast<double>(n));
    }
  }
  std::vector<std::complex<double>> odd(12, {1.0, 0.0});
  CHECK(ehvalve::fft(std::span<std::complex<double>>(odd)) == Status::not_supported);
  CHECK(odd[3] == std::complex<double>(1.0, 0.0));
}

TEMPLATE_TEST_CASE("Welch PSD of white noise of known density; a tone's power", "[metrics][psd]",
                   float, double) {
  using S = TestType;
  // sigma per sample at step h is A_n sqrt(1/(2h)) (docs/MODEL.md §2.4): one-sided density A_n^2.
  const double density = 0.04e-6 * 0.04e-6, sigma = std::sqrt(density / (2 * 100e-6));
  std::mt19937_64 rng(42);
  std::normal_distribution<double> normal(0, sigma);
  std::vector<S> noise(std::size_t{1} << 17);
  for (S& v : noise) v = static_cast<S>(normal(rng) + 1e-6);  // a constant does not show
  const auto psd = ehvalve::welch_psd(view(noise), dt<S>, 1024);
  REQUIRE(psd.status == Status::ok);
  REQUIRE(psd.density.size() == 513);
  CHECK(double(psd.frequency_hz[1]) == Approx(10000.0 / 1024));
  CHECK(double(psd.frequency_hz.back()) == Approx(5000.0));
  double mean = 0;
  std::size_t within = 0;
  for (std::size_t k = 1; k < 512; ++k) {
    mean += double(psd.density[k]) / 511;
    within += std::abs(double(psd.density[k]) / density - 1) < 0.2 ? 1u : 0u;
  }
  CHECK(mean == Approx(density).epsilon(0.02));
  CHECK(within >= 500);  // ~255 averaged segments: each bin within ±20 % but for a few

  // A tone off the bin grid: its power A^2/2 is the PSD's integral (Parseval, Hann scaled).
  std::vector<S> tone(std::size_t{1} << 14);
  for (std::size_t k = 0; k < tone.size(); ++k) {
    tone[k] = static_cast<S>(
        2e-6 * std::sin(2 * std::numbers::pi * 1234.5 * static_cast<double>(k) * 100e-6));
  }
  const auto pt = ehvalve::welch_psd(view(tone), dt<S>, 1024);
  double power = 0;
  std::size_t peak = 0;
  for (std::size_t k = 0; k < pt.density.size(); ++k) {
    power += double(pt.density[k]) * 10000.0 / 1024;
    if (pt.density[k] > pt.density[peak]) peak = k;
  }
  CHECK(power == Approx(2e-12).epsilon(0.01));
  CHECK(std::abs(double(pt.frequency_hz[peak]) - 1234.5) <= 10000.0 / 1024);
  CHECK(ehvalve::welch_psd(view(tone), dt<S>, 1000).status == Status::not_supported);
}
