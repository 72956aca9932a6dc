// The time-domain metrics of Table 3 (eqs. 8-9) on uniformly sampled records (t_k = k*dt, the
// harness's ticks): delay and residual, accuracy, slew rate. Host-side: allocates, uses libm;
// sums over a record accumulate in at least double.
#pragma once
#include <algorithm>
#include <cmath>
#include <concepts>
#include <cstddef>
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

// docs/MODEL.md §5's delay, with window_start_s the end of the reference's first period. With r
// linear between samples, tau = (m + alpha)*dt makes every sample interpolate with the same alpha,
// so the cost is an exact quadratic in alpha on each tick interval m: minimised in closed form on
// each, the global least-squares minimum is found to sub-tick resolution without a search.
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

// RMS and maximum of |e| (mean and absolute accuracy, docs/MODEL.md §5).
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

// The delay, eq. 8's residual and eq. 9's beside it, as docs/MODEL.md §5 reports them.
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

// The 10-90 % transit of a square-wave response, docs/MODEL.md §5. A transition is a jump between
// two samples of more than 3/4 of the reference's range (a square's full transitions, a step; not
// the half-size start of a square from rest, docs/MODEL.md §5's "first"). With x_0 = x just before
// the jump, t_10 and t_90 (from the jump's sample) are the first crossings of x_0 + 0.1 dr and x_0
// + 0.9 dr before the next jump, interpolated linearly; a transition that misses either is not
// counted.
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

}  // namespace ehvalve
