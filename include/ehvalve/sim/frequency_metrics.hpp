// The frequency-domain metrics of Table 3 on uniformly sampled records: the fundamental
// of a sine response, a sweep's -3 dB and -90° frequencies and its delay-like phase, and Welch's
// PSD. Host-side: allocates, uses libm; sums over a record accumulate in at least double.
#pragma once
#include <algorithm>
#include <cmath>
#include <complex>
#include <concepts>
#include <cstddef>
#include <limits>
#include <numbers>
#include <span>
#include <vector>

#include <ehvalve/sim/time_metrics.hpp>
#include <ehvalve/status.hpp>

namespace ehvalve {

// ---------------------------------------------------------------------------------------------
// Frequency response

// s(t_k) ≈ cosine*cos(w t_k) + sine*sin(w t_k) + constant, least squares over samples
// [first, first + count); t_k = k*dt, so phases from two signals of one record compare.
template <std::floating_point S>
struct Fundamental {
  S cosine = S(0), sine = S(0), constant = S(0);
  // The phasor P with s = Re(P e^{jwt}) + constant.
  [[nodiscard]] std::complex<S> phasor() const { return {cosine, -sine}; }
};

template <std::floating_point S>
[[nodiscard]] Fundamental<S> fit_fundamental(std::span<const S> signal, S dt_s, S frequency_hz,
                                             std::size_t first, std::size_t count) {
  using W = metrics_detail::Wide<S>;
  const W w = W(2) * std::numbers::pi_v<W> * W(frequency_hz) * W(dt_s);
  // Normal equations A^T A p = A^T s for the basis (cos, sin, 1).
  W m[3][4] = {};
  for (std::size_t k = first; k < first + count && k < signal.size(); ++k) {
    const W b[3] = {std::cos(w * static_cast<W>(k)), std::sin(w * static_cast<W>(k)), W(1)};
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) m[i][j] += b[i] * b[j];
      m[i][3] += b[i] * W(signal[k]);
    }
  }
  // Gaussian elimination; A^T A is symmetric positive definite over a whole period.
  for (int i = 0; i < 3; ++i) {
    for (int r = i + 1; r < 3; ++r) {
      const W f = m[r][i] / m[i][i];
      for (int c = i; c < 4; ++c) m[r][c] -= f * m[i][c];
    }
  }
  W p[3];
  for (int i = 2; i >= 0; --i) {
    W v = m[i][3];
    for (int c = i + 1; c < 3; ++c) v -= m[i][c] * p[c];
    p[i] = v / m[i][i];
  }
  return {static_cast<S>(p[0]), static_cast<S>(p[1]), static_cast<S>(p[2])};
}

template <std::floating_point S>
struct FrequencyPoint {
  Status status = Status::out_of_range;  // out_of_range: no whole period after the settling time
  S frequency_hz = S(0);
  S magnitude = S(0);  // |X/R| of the fundamentals
  S phase_deg = S(0);  // arg(X/R) in (-180, 180]
};

// docs/MODEL.md §5: the fundamental of x over r, fitted over the whole periods that fit between
// max(0.1 s, 3 periods) and the end of the record.
template <std::floating_point S>
[[nodiscard]] FrequencyPoint<S> frequency_point(std::span<const S> reference_m,
                                                std::span<const S> position_m, S dt_s,
                                                S frequency_hz) {
  using W = metrics_detail::Wide<S>;
  FrequencyPoint<S> out;
  out.frequency_hz = frequency_hz;
  const std::size_t n = std::min(reference_m.size(), position_m.size());
  if (!(frequency_hz > S(0)) || !(dt_s > S(0))) return out;
  const W settle_s = std::max(W(0.1), W(3) / W(frequency_hz));
  const std::size_t first = metrics_detail::first_sample_at(settle_s, W(dt_s));
  if (first >= n) return out;
  const W periods = std::floor(static_cast<W>(n - first) * W(dt_s) * W(frequency_hz));
  const auto count = static_cast<std::size_t>(std::llround(periods / (W(frequency_hz) * W(dt_s))));
  if (periods < W(1) || count > n - first) return out;
  const std::complex<S> r = fit_fundamental(reference_m, dt_s, frequency_hz, first, count).phasor();
  const std::complex<S> x = fit_fundamental(position_m, dt_s, frequency_hz, first, count).phasor();
  if (!(std::abs(r) > S(0))) return out;
  const std::complex<S> h = x / r;
  out.status = Status::ok;
  out.magnitude = std::abs(h);
  out.phase_deg = std::arg(h) * S(180) / std::numbers::pi_v<S>;
  return out;
}

// Phases of a sweep (ascending frequency) made continuous: consecutive differences in (-180, 180].
template <std::floating_point S>
[[nodiscard]] std::vector<S> unwrapped_phase_deg(std::span<const FrequencyPoint<S>> sweep) {
  std::vector<S> phase;
  phase.reserve(sweep.size());
  for (const FrequencyPoint<S>& p : sweep) {
    S v = p.phase_deg;
    if (!phase.empty()) {
      while (v - phase.back() > S(180)) v -= S(360);
      while (v - phase.back() <= S(-180)) v += S(360);
    }
    phase.push_back(v);
  }
  return phase;
}

template <std::floating_point S>
struct Crossing {
  Status status = Status::out_of_range;  // out_of_range: not crossed within the sweep
  S frequency_hz = S(0);
};

namespace metrics_detail {
// First frequency at which value(i) falls to `level`, linear in log f between sweep points.
template <std::floating_point S, class V>
[[nodiscard]] Crossing<S> first_fall(std::span<const FrequencyPoint<S>> sweep, V value, S level) {
  Crossing<S> c;
  for (std::size_t i = 1; i < sweep.size(); ++i) {
    const S a = value(i - 1), b = value(i);
    if (a > level && b <= level) {
      const S la = std::log(sweep[i - 1].frequency_hz), lb = std::log(sweep[i].frequency_hz);
      c.status = Status::ok;
      c.frequency_hz = std::exp(la + (lb - la) * (a - level) / (a - b));
      return c;
    }
  }
  return c;
}
}  // namespace metrics_detail

// The -3 dB frequency of a sweep (ascending frequency): the first fall of the magnitude below
// -3 dB of unity gain, interpolated in dB over log f.
template <std::floating_point S>
[[nodiscard]] Crossing<S> bandwidth_3db(std::span<const FrequencyPoint<S>> sweep) {
  return metrics_detail::first_fall<S>(
      sweep, [&](std::size_t i) { return S(20) * std::log10(sweep[i].magnitude); }, S(-3));
}

// The -90° frequency of a sweep: the first fall of the unwrapped phase below -90°, over log f.
template <std::floating_point S>
[[nodiscard]] Crossing<S> phase_90(std::span<const FrequencyPoint<S>> sweep) {
  const std::vector<S> phase = unwrapped_phase_deg(sweep);
  return metrics_detail::first_fall<S>(
      sweep, [&](std::size_t i) { return phase[i]; }, S(-90));
}

// The largest |phase + 360° f tau| over the sweep points up to max_frequency_hz, compared modulo
// 360°: how far the phase strays from a delay tau's line. NaN if a point there was not measured.
template <std::floating_point S>
[[nodiscard]] S phase_excess_deg(std::span<const FrequencyPoint<S>> sweep, S delay_s,
                                 S max_frequency_hz = S(100)) {
  S worst = S(0);
  for (const FrequencyPoint<S>& p : sweep) {
    if (p.frequency_hz > max_frequency_hz) continue;
    if (p.status != Status::ok) return std::numeric_limits<S>::quiet_NaN();
    worst = std::max(
        worst, std::abs(std::remainder(p.phase_deg + S(360) * p.frequency_hz * delay_s, S(360))));
  }
  return worst;
}

// docs/MODEL.md §5's "delay-like" phase: within ±tolerance_deg of -360° f tau_x at every sweep
// point up to max_frequency_hz (compared modulo 360°).
template <std::floating_point S>
[[nodiscard]] bool delay_like(std::span<const FrequencyPoint<S>> sweep, S delay_s,
                              S max_frequency_hz = S(100), S tolerance_deg = S(10)) {
  return phase_excess_deg(sweep, delay_s, max_frequency_hz) <= tolerance_deg;  // false on NaN
}

// The delay whose line -360° f tau the phase stays closest to, in the minimax sense, over the
// sweep points up to max_frequency_hz, and its phase_excess_deg: which delay the phase is like,
// whatever the 10 Hz delay. out_of_range: no point there, or one not measured.
template <std::floating_point S>
struct PhaseDelayFit {
  Status status = Status::out_of_range;
  S delay_s = S(0);
  S excess_deg = S(0);
};

template <std::floating_point S>
[[nodiscard]] PhaseDelayFit<S> fit_phase_delay(std::span<const FrequencyPoint<S>> sweep,
                                               S max_frequency_hz = S(100),
                                               S max_delay_s = S(10e-3)) {
  PhaseDelayFit<S> out;
  std::size_t n = 0;
  for (const FrequencyPoint<S>& p : sweep) {
    if (p.frequency_hz > max_frequency_hz) break;
    if (p.status != Status::ok) return out;
    ++n;
  }
  if (n == 0) return out;
  const std::vector<S> phase = unwrapped_phase_deg(sweep.first(n));
  // max_i |phase_i + 360 f_i tau| is convex and piecewise linear in tau: its minimum over
  // [0, max_delay_s] lies at an end or where two of the lines ±(phase_i + 360 f_i tau) cross.
  std::vector<S> candidates{S(0), max_delay_s};
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = i; j < n; ++j) {
      const S fi = sweep[i].frequency_hz, fj = sweep[j].frequency_hz;
      candidates.push_back(-(phase[i] + phase[j]) / (S(360) * (fi + fj)));
      if (j != i) candidates.push_back((phase[j] - phase[i]) / (S(360) * (fi - fj)));
    }
  }
  const auto excess = [&](S tau) {
    S worst = S(0);
    for (std::size_t i = 0; i < n; ++i)
      worst = std::max(worst, std::abs(phase[i] + S(360) * sweep[i].frequency_hz * tau));
    return worst;
  };
  out.status = Status::ok;
  out.excess_deg = std::numeric_limits<S>::infinity();
  for (const S c : candidates) {
    if (!(c >= S(0) && c <= max_delay_s)) continue;
    const S e = excess(c);
    if (e < out.excess_deg) {
      out.excess_deg = e;
      out.delay_s = c;
    }
  }
  return out;
}

// The largest |20 log10 |X/R|| over the sweep points up to max_frequency_hz (Table 3's ±1 dB).
template <std::floating_point S>
[[nodiscard]] S max_magnitude_deviation_db(std::span<const FrequencyPoint<S>> sweep,
                                           S max_frequency_hz = S(100)) {
  S worst = S(0);
  for (const FrequencyPoint<S>& p : sweep) {
    if (p.frequency_hz <= max_frequency_hz)
      worst = std::max(worst, std::abs(S(20) * std::log10(p.magnitude)));
  }
  return worst;
}

// ---------------------------------------------------------------------------------------------
// Spectra

// In-place radix-2 decimation-in-time FFT, X_k = sum_n x_n e^{-2 pi j k n / N}; N a power of two
// (else Status::not_supported and the data are untouched).
template <std::floating_point T>
[[nodiscard]] Status fft(std::span<std::complex<T>> data) {
  const std::size_t n = data.size();
  if (n == 0 || (n & (n - 1)) != 0) return Status::not_supported;
  for (std::size_t i = 1, j = 0; i < n; ++i) {  // bit-reversal permutation
    std::size_t bit = n >> 1;
    for (; j & bit; bit >>= 1) j ^= bit;
    j ^= bit;
    if (i < j) std::swap(data[i], data[j]);
  }
  for (std::size_t len = 2; len <= n; len <<= 1) {
    const T angle = -T(2) * std::numbers::pi_v<T> / static_cast<T>(len);
    for (std::size_t k = 0; k < len / 2; ++k) {
      // each twiddle from libm, not by recurrence, so the error does not grow with N
      const std::complex<T> w = std::polar(T(1), angle * static_cast<T>(k));
      for (std::size_t i = k; i < n; i += len) {
        const std::complex<T> u = data[i], v = data[i + len / 2] * w;
        data[i] = u + v;
        data[i + len / 2] = u - v;
      }
    }
  }
  return Status::ok;
}

// A one-sided power spectral density (signal units squared per Hz) at frequency_hz[i].
template <std::floating_point S>
struct Spectrum {
  Status status = Status::not_supported;
  std::vector<S> frequency_hz;
  std::vector<S> density;
};

// Welch's estimate: segments of segment_length samples (a power of two, at most the record),
// 50 % overlap, each with its mean removed and a Hann window, |FFT|^2 averaged and scaled so that
// sum(density)*df is the signal's variance (bins 0 < k < N/2 doubled for one side).
template <std::floating_point S>
[[nodiscard]] Spectrum<S> welch_psd(std::span<const S> signal, S dt_s, std::size_t segment_length) {
  using W = metrics_detail::Wide<S>;
  Spectrum<S> out;
  const std::size_t n = segment_length;
  if (n < 2 || (n & (n - 1)) != 0 || n > signal.size() || !(dt_s > S(0))) return out;
  std::vector<W> window(n);
  W window_power = W(0);
  for (std::size_t i = 0; i < n; ++i) {  // periodic Hann, as scipy.signal.welch
    window[i] = W(0.5) - W(0.5) * std::cos(W(2) * std::numbers::pi_v<W> * static_cast<W>(i) /
                                           static_cast<W>(n));
    window_power += window[i] * window[i];
  }
  std::vector<W> sum(n / 2 + 1, W(0));
  std::vector<std::complex<W>> buffer(n);
  std::size_t segments = 0;
  for (std::size_t start = 0; start + n <= signal.size(); start += n / 2, ++segments) {
    W mean = W(0);
    for (std::size_t i = 0; i < n; ++i) mean += W(signal[start + i]);
    mean /= static_cast<W>(n);
    for (std::size_t i = 0; i < n; ++i)
      buffer[i] = {(W(signal[start + i]) - mean) * window[i], W(0)};
    (void)fft(std::span<std::complex<W>>(buffer));
    for (std::size_t k = 0; k <= n / 2; ++k) sum[k] += std::norm(buffer[k]);
  }
  const W scale = W(dt_s) / (window_power * static_cast<W>(segments));
  out.status = Status::ok;
  out.frequency_hz.resize(n / 2 + 1);
  out.density.resize(n / 2 + 1);
  for (std::size_t k = 0; k <= n / 2; ++k) {
    const W one_side = k == 0 || k == n / 2 ? W(1) : W(2);
    out.frequency_hz[k] = static_cast<S>(static_cast<W>(k) / (static_cast<W>(n) * W(dt_s)));
    out.density[k] = static_cast<S>(one_side * scale * sum[k]);
  }
  return out;
}

}  // namespace ehvalve
