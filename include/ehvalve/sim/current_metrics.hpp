// Figures of the current reference a coil must follow (the chatter bound of docs/MODEL.md):
// host-side, on a recorded trace.
#pragma once
#include <cmath>
#include <concepts>
#include <cstddef>
#include <span>

namespace ehvalve {

// Chatter: the RMS of v(k) = i(k) - d(k) minus its centred mean over `window_ticks` ticks (10 =
// 1 ms at 10 kHz; the trapezoidal mean over k ± window/2, ends weighted 1/2, so that a ramp's mean
// is the ramp itself), over the ticks from `first` on whose window lies in the record. d is the
// deliberate dither (an empty span: none). A ramp or a slow wave gives ~0, a toggle of ±a every
// tick about a. 0 when no window fits; window_ticks must be even.
template <std::floating_point S>
[[nodiscard]] S current_chatter_rms_a(std::span<const S> current_a, std::span<const S> dither_a,
                                      std::size_t first = 0, std::size_t window_ticks = 10) {
  const std::size_t n = current_a.size();
  const std::size_t half = window_ticks / 2;
  const bool dithered = dither_a.size() == n;
  const auto v = [&](std::size_t k) {
    return dithered ? current_a[k] - dither_a[k] : current_a[k];
  };
  if (half == 0 || n <= 2 * half) return S(0);
  S sum = S(0);
  std::size_t count = 0;
  for (std::size_t k = first > half ? first : half; k + half < n; ++k) {
    S mean = S(0.5) * (v(k - half) + v(k + half));
    for (std::size_t j = k - half + 1; j < k + half; ++j) mean += v(j);
    const S e = v(k) - mean / static_cast<S>(2 * half);
    sum += e * e;
    ++count;
  }
  return count ? std::sqrt(sum / static_cast<S>(count)) : S(0);
}

}  // namespace ehvalve
