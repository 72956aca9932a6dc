// The metrics of SPEC.md §5 (eq. 8-9, Table 3) on uniformly sampled records (t_k = k*dt, the
// harness's ticks): delay and residual, slew rate, frequency response, and Welch's PSD.
// Host-side: allocates, uses libm; sums over a record accumulate in at least double.
#pragma once
#include <algorithm>
#include <cmath>
#include <complex>
#include <concepts>
#include <cstddef>
#include <numbers>
#include <span>
#include <type_traits>
#include <vector>

#include <ehvalve/status.hpp>

namespace ehvalve {

namespace metrics_detail {
template <class S>
using Wide = std::common_type_t<S, double>;

// r(k*dt - shift*dt) by linear interpolation; shift >= 0, k - shift >= 0.
template <std::floating_point S>
[[nodiscard]] Wide<S> delayed(std::span<const S> r, std::size_t k, Wide<S> shift) {
  const auto whole = static_cast<std::size_t>(shift);
  const Wide<S> frac = shift - static_cast<Wide<S>>(whole);
  const std::size_t i = k - whole;
  const Wide<S> r0 = r[i];
  return frac > Wide<S>(0) ? r0 + frac * (Wide<S>(r[i - 1]) - r0) : r0;
}

// The first sample at or after t_s; a thousandth of a sample of rounding in t_s/dt (a float t_s) is
// forgiven.
template <class W>
[[nodiscard]] std::size_t first_sample_at(W t_s, W dt_s) {
  return static_cast<std::size_t>(std::max(W(0), std::ceil(t_s / dt_s - W(1e-3))));
}

template <class T>
[[nodiscard]] T median(std::vector<T> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : (v[n / 2 - 1] + v[n / 2]) / T(2);
}
}  // namespace metrics_detail

// ---------------------------------------------------------------------------------------------
// Delay and residual (eq. 8)

// tau_x and the offset o minimising sum (x(t) - r(t - tau) - o)^2 for tau in [0, max_delay_s],
// over the samples from `first` to the end (r linearly interpolated between samples).
template <std::floating_point S>
struct DelayFit {
  Status status = Status::out_of_range;  // out_of_range: the window is empty
  S delay_s = S(0);
  S offset_m = S(0);
  std::size_t first = 0;  // first sample of the window (at or after window_start_s and max_delay_s)
};

// SPEC §5's delay, with window_start_s the end of the reference's first period. With r linear
// between samples, tau = (m + alpha)*dt makes every sample interpolate with the same alpha, so the
// cost is an exact quadratic in alpha on each tick interval m: minimised in closed form on each,
// the global least-squares minimum is found to sub-tick resolution without a search.
template <std::floating_point S>
[[nodiscard]] DelayFit<S> fit_delay(std::span<const S> reference_m, std::span<const S> position_m,
                                    S dt_s, S window_start_s, S max_delay_s = S(10e-3)) {
  using W = metrics_detail::Wide<S>;
  DelayFit<S> fit;
  const std::size_t n = std::min(reference_m.size(), position_m.size());
  const W max_shift = W(max_delay_s) / W(dt_s);
  if (!(dt_s > S(0)) || !(max_delay_s >= S(0))) return fit;
  const std::size_t intervals = metrics_detail::first_sample_at(W(max_delay_s), W(dt_s));
  fit.first = std::max(metrics_detail::first_sample_at(W(window_start_s), W(dt_s)), intervals + 1);
  if (fit.first >= n) return fit;
  const auto count = static_cast<W>(n - fit.first);
  W best_cost = W(0), best_shift = W(0), best_offset = W(0);
  bool found = false;
  // The window sums of x and of r shifted by m, by prefix sums: the means cost nothing per m.
  std::vector<W> prefix(n + 1, W(0));
  for (std::size_t k = 0; k < n; ++k) prefix[k + 1] = prefix[k] + W(reference_m[k]);
  W sum_x = W(0);
  for (std::size_t k = fit.first; k < n; ++k) sum_x += W(position_m[k]);
  // d_k(alpha) = a_k + alpha*b_k with a_k = x_k - r[k-m], b_k = r[k-m] - r[k-m-1].
  for (std::size_t m = 0; m <= intervals; ++m) {
    const W alpha_max = std::min(W(1), max_shift - static_cast<W>(m));
    if (alpha_max < W(0)) break;
    const W sum_r = prefix[n - m] - prefix[fit.first - m];
    W mean_a = (sum_x - sum_r) / count;
    // b telescopes: the sum is r[n-1-m] - r[first-1-m].
    W mean_b = (W(reference_m[n - 1 - m]) - W(reference_m[fit.first - 1 - m])) / count;
    W saa = W(0), sab = W(0), sbb = W(0);
    for (std::size_t k = fit.first; k < n; ++k) {
      const W a = W(position_m[k]) - W(reference_m[k - m]) - mean_a;
      const W b = W(reference_m[k - m]) - W(reference_m[k - m - 1]) - mean_b;
      saa += a * a;
      sab += a * b;
      sbb += b * b;
    }
    const W alpha = sbb > W(0) ? std::clamp(-sab / sbb, W(0), alpha_max) : W(0);
    const W cost = saa + alpha * (W(2) * sab + alpha * sbb);
    if (!found || cost < best_cost) {
      found = true;
      best_cost = cost;
      best_shift = static_cast<W>(m) + alpha;
      best_offset = mean_a + alpha * mean_b;
    }
  }
  fit.status = Status::ok;
  fit.delay_s = static_cast<S>(best_shift * W(dt_s));
  fit.offset_m = static_cast<S>(best_offset);
  return fit;
}

// eta_x(t_k) = x(t_k) - r(t_k - tau_x) over the fit's window (eq. 8; the offset counts as error).
template <std::floating_point S>
[[nodiscard]] std::vector<S> delay_residual(std::span<const S> reference_m,
                                            std::span<const S> position_m, S dt_s,
                                            const DelayFit<S>& fit) {
  using W = metrics_detail::Wide<S>;
  std::vector<S> eta;
  if (fit.status != Status::ok) return eta;
  const std::size_t n = std::min(reference_m.size(), position_m.size());
  const W shift = W(fit.delay_s) / W(dt_s);
  eta.reserve(n - fit.first);
  for (std::size_t k = fit.first; k < n; ++k) {
    eta.push_back(
        static_cast<S>(W(position_m[k]) - metrics_detail::delayed(reference_m, k, shift)));
  }
  return eta;
}

// Eq. 9's first-order form e_x - r_dot*tau_x = r - x - r_dot*tau_x (about -eta_x) over the fit's
// window, r_dot by central differences; it spikes by 2 r_dot tau_x at a triangle's corners.
template <std::floating_point S>
[[nodiscard]] std::vector<S> eq9_residual(std::span<const S> reference_m,
                                          std::span<const S> position_m, S dt_s,
                                          const DelayFit<S>& fit) {
  using W = metrics_detail::Wide<S>;
  std::vector<S> e;
  if (fit.status != Status::ok) return e;
  const std::size_t n = std::min(reference_m.size(), position_m.size());
  e.reserve(n - fit.first);
  for (std::size_t k = fit.first; k < n; ++k) {
    const std::size_t hi = k + 1 < n ? k + 1 : k;
    const W rate =
        (W(reference_m[hi]) - W(reference_m[k - 1])) / (static_cast<W>(hi - k + 1) * W(dt_s));
    e.push_back(static_cast<S>(W(reference_m[k]) - W(position_m[k]) - rate * W(fit.delay_s)));
  }
  return e;
}

// RMS and maximum of |e| (mean and absolute accuracy, SPEC §5).
template <std::floating_point S>
struct Accuracy {
  S rms = S(0);
  S max_abs = S(0);
};

template <std::floating_point S>
[[nodiscard]] Accuracy<S> accuracy(std::span<const S> e) {
  using W = metrics_detail::Wide<S>;
  W sum = W(0), peak = W(0);
  for (const S v : e) {
    sum += W(v) * W(v);
    peak = std::max(peak, std::abs(W(v)));
  }
  return {static_cast<S>(e.empty() ? W(0) : std::sqrt(sum / static_cast<W>(e.size()))),
          static_cast<S>(peak)};
}

// The delay, eq. 8's residual and eq. 9's beside it, as SPEC §5 reports them.
template <std::floating_point S>
struct Tracking {
  DelayFit<S> delay;
  Accuracy<S> residual;  // eta_x, eq. 8
  Accuracy<S> eq9;       // e_x - r_dot*tau_x, the second figure
};

template <std::floating_point S>
[[nodiscard]] Tracking<S> tracking(std::span<const S> reference_m, std::span<const S> position_m,
                                   S dt_s, S window_start_s, S max_delay_s = S(10e-3)) {
  Tracking<S> t;
  t.delay = fit_delay(reference_m, position_m, dt_s, window_start_s, max_delay_s);
  const std::vector<S> eta = delay_residual(reference_m, position_m, dt_s, t.delay);
  const std::vector<S> e9 = eq9_residual(reference_m, position_m, dt_s, t.delay);
  t.residual = accuracy(std::span<const S>(eta));
  t.eq9 = accuracy(std::span<const S>(e9));
  return t;
}

// ---------------------------------------------------------------------------------------------
// Slew rate

// The 10-90 % transit of a square-wave response, SPEC §5. A transition is a jump between two
// samples of more than 3/4 of the reference's range (a square's full transitions, a step; not the
// half-size start of a square from rest, SPEC's "first"). With x_0 = x just before the jump,
// t_10 and t_90 (from the jump's sample) are the first crossings of x_0 + 0.1 dr and x_0 + 0.9 dr
// before the next jump, interpolated linearly; a transition that misses either is not counted.
template <std::floating_point S>
struct SlewRate {
  Status status = Status::out_of_range;  // out_of_range: no transition reached 90 %
  std::size_t transitions = 0;           // counted
  S slew_rate_m_per_s = S(0);            // median of 0.8 |dr|/(t_90 - t_10)
  S transit_10_90_s = S(0);              // median of t_90 - t_10
  S t10_s = S(0), t90_s = S(0);          // medians, from the jump
  S peak_speed_m_per_s = S(0);           // max |speed| over the record
};

template <std::floating_point S>
[[nodiscard]] SlewRate<S> slew_rate(std::span<const S> reference_m, std::span<const S> position_m,
                                    std::span<const S> speed_m_per_s, S dt_s) {
  using W = metrics_detail::Wide<S>;
  SlewRate<S> out;
  for (const S v : speed_m_per_s)
    out.peak_speed_m_per_s = std::max(out.peak_speed_m_per_s, std::abs(v));
  const std::size_t n = std::min(reference_m.size(), position_m.size());
  if (n < 2) return out;
  const auto [lo, hi] = std::minmax_element(reference_m.begin(),
                                            reference_m.begin() + static_cast<std::ptrdiff_t>(n));
  const W threshold = W(0.75) * (W(*hi) - W(*lo));
  if (!(threshold > W(0))) return out;
  std::vector<std::size_t> jumps;
  for (std::size_t k = 1; k < n; ++k) {
    if (std::abs(W(reference_m[k]) - W(reference_m[k - 1])) > threshold) jumps.push_back(k);
  }
  std::vector<W> slews, transits, t10s, t90s;
  for (std::size_t j = 0; j < jumps.size(); ++j) {
    const std::size_t k = jumps[j];
    const std::size_t end = j + 1 < jumps.size() ? jumps[j + 1] : n;
    const W x0 = position_m[k - 1];
    const W dr = W(reference_m[k]) - W(reference_m[k - 1]);
    const W sign = dr > W(0) ? W(1) : W(-1);
    // First crossing of x0 + level*dr, in samples (fractional) after sample k - 1; < 0 if none.
    const auto crossing = [&](W level) {
      const W target = sign * level * dr;
      for (std::size_t i = k; i < end; ++i) {
        const W before = sign * (W(position_m[i - 1]) - x0), after = sign * (W(position_m[i]) - x0);
        if (after >= target) {
          const W frac = after > before ? (target - before) / (after - before) : W(1);
          return static_cast<W>(i - k) + std::clamp(frac, W(0), W(1));
        }
      }
      return W(-1);
    };
    const W c10 = crossing(W(0.1)), c90 = crossing(W(0.9));
    if (c10 < W(0) || c90 < W(0) || !(c90 > c10)) continue;
    const W transit = (c90 - c10) * W(dt_s);
    slews.push_back(W(0.8) * std::abs(dr) / transit);
    transits.push_back(transit);
    t10s.push_back((c10 - W(1)) * W(dt_s));
    t90s.push_back((c90 - W(1)) * W(dt_s));
  }
  if (slews.empty()) return out;
  out.status = Status::ok;
  out.transitions = slews.size();
  out.slew_rate_m_per_s = static_cast<S>(metrics_detail::median(slews));
  out.transit_10_90_s = static_cast<S>(metrics_detail::median(transits));
  out.t10_s = static_cast<S>(metrics_detail::median(t10s));
  out.t90_s = static_cast<S>(metrics_detail::median(t90s));
  return out;
}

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

// SPEC §5: the fundamental of x over r, fitted over the whole periods that fit between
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

// SPEC §5's "delay-like" phase: within ±tolerance_deg of -360° f tau_x at every sweep point up to
// max_frequency_hz (compared modulo 360°).
template <std::floating_point S>
[[nodiscard]] bool delay_like(std::span<const FrequencyPoint<S>> sweep, S delay_s,
                              S max_frequency_hz = S(100), S tolerance_deg = S(10)) {
  for (const FrequencyPoint<S>& p : sweep) {
    if (p.frequency_hz > max_frequency_hz) continue;
    const S d = std::remainder(p.phase_deg + S(360) * p.frequency_hz * delay_s, S(360));
    if (p.status != Status::ok || std::abs(d) > tolerance_deg) return false;
  }
  return true;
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
