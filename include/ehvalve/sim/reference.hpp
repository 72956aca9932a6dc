// Reference signals of the paper's experiments (docs/MODEL.md §1, §6): square, triangle, sine and
// step positions around the hydraulic zero, as value types callable with the time in seconds.
#pragma once
#include <cmath>
#include <concepts>
#include <cstdint>
#include <numbers>
#include <string_view>

#include <ehvalve/numeric.hpp>
#include <ehvalve/status.hpp>

namespace ehvalve {

enum class Waveform : std::uint8_t { square, triangle, sine, step };

[[nodiscard]] constexpr const char* to_string(Waveform waveform) noexcept {
  switch (waveform) {
    case Waveform::square:
      return "square";
    case Waveform::triangle:
      return "triangle";
    case Waveform::sine:
      return "sine";
    case Waveform::step:
      return "step";
  }
  return "unknown";
}

// Reads a waveform from its name ("square", "triangle", "sine", "step"); an unknown name gives
// Status::not_supported and leaves `waveform` untouched.
[[nodiscard]] constexpr Status parse_waveform(std::string_view name, Waveform& waveform) noexcept {
  for (const Waveform w : {Waveform::square, Waveform::triangle, Waveform::sine, Waveform::step}) {
    if (name == to_string(w)) {
      waveform = w;
      return Status::ok;
    }
  }
  return Status::not_supported;
}

// A reference position r(t) in metres: zero (the hydraulic zero, x = 0) before `start_s`, then
// the waveform of t - start_s, every shape starting at its upward zero crossing except the
// square (+A for the first half period) and the step (+A from start_s on; frequency unused).
template <std::floating_point S>
struct Reference {
  Waveform waveform = Waveform::sine;
  S amplitude_m =
      S(0);  // A = stroke * X_max (docs/MODEL.md §1: 100 % stroke = 2 X_max peak to peak)
  S frequency_hz = S(10);
  S start_s = S(0);

  // "p % stroke" (stroke = p/100 in (0, 1]) of a valve whose end stop is at max_position_m.
  [[nodiscard]] static constexpr Reference from_stroke(Waveform waveform, S stroke, S frequency_hz,
                                                       S max_position_m) noexcept {
    return Reference{waveform, stroke * max_position_m, frequency_hz, S(0)};
  }

  [[nodiscard]] constexpr S period_s() const noexcept { return S(1) / frequency_hz; }

  // Names the first bad field: a negative or non-finite amplitude or start, a frequency that is
  // not positive (a step accepts any finite frequency, it does not use it).
  [[nodiscard]] constexpr Validation validate() const noexcept {
    if (!is_finite(amplitude_m)) return reject(Status::not_finite, "amplitude_m");
    if (amplitude_m < S(0)) return reject(Status::out_of_range, "amplitude_m");
    if (!is_finite(frequency_hz)) return reject(Status::not_finite, "frequency_hz");
    if (waveform != Waveform::step && !(frequency_hz > S(0))) {
      return reject(Status::out_of_range, "frequency_hz");
    }
    if (!is_finite(start_s)) return reject(Status::not_finite, "start_s");
    if (start_s < S(0)) return reject(Status::out_of_range, "start_s");
    return {};
  }

  [[nodiscard]] S operator()(S t_s) const noexcept {
    using std::floor;
    using std::sin;
    const S t = t_s - start_s;
    if (t < S(0)) return S(0);
    const S cycles = frequency_hz * t;
    switch (waveform) {
      case Waveform::square:
        return cycles - floor(cycles) < S(0.5) ? amplitude_m : -amplitude_m;
      case Waveform::triangle: {
        const S u = cycles + S(0.25) - floor(cycles + S(0.25));  // 0.5 at the positive peak
        return amplitude_m * (S(1) - S(4) * (u > S(0.5) ? u - S(0.5) : S(0.5) - u));
      }
      case Waveform::sine:
        return amplitude_m * sin(S(2) * std::numbers::pi_v<S> * (cycles - floor(cycles)));
      case Waveform::step:
        return amplitude_m;
    }
    return S(0);
  }
};

}  // namespace ehvalve
