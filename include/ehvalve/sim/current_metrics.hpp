// Figures of the current reference a coil must follow (the chatter bound of docs/MODEL.md):
// host-side, on a recorded trace.
#pragma once
#include <cmath>
#include <concepts>
#include <cstddef>
#include <span>

namespace ehvalve {

// Chatter: the RMS of i(k) - d(k) minus its centred mean over `window_ticks` ticks (10 = 1 ms at
// 10 kHz), over the ticks from `first` on whose whole window lies in the record; d is the
// deliberate dither (empty: none). A ramp or a slow wave gives ~0; a toggle of ±w/2 every few
// ticks gives ~w/2. 0 when no window fits.
template <std::floating_point S>
[[nodiscard]] S current_chatter_rms_a(std::span<const S> current_a, std::span<const S> dither_a,
                                      std::size_t first = 0, std::size_t window_ticks = 10) {
  const std::size_t n = current_a.size();
  const std::size_t half = window_ticks / 2;
  const bool dithered = dither_a.size() == n;
  const auto value = [&](std::size_t k) { return dithered ? current_a[k] - dither_a[k] : current_a[k]; };
  if (window_ticks == 0 || n < window_ticks) return S(0);
  const std::size_t begin = first > half ? first : half;
  S sum = S(0);
  std::size_t count = 0;
  for (std::size_t k = begin; k + window_ticks - half <= n; ++k) {
    S mean = S(0);
    for (std::size_t j = k - half; j < k - half + window_ticks; ++j) mean += value(j);
    mean /= static_cast<S>(window_ticks);
    const S e = value(k) - mean;
    sum += e * e;
    ++count;
  }
  return count ? std::sqrt(sum / static_cast<S>(count)) : S(0);
}

}  // namespace ehvalve
