// Seeded, reproducible noise for the plant models: xoshiro256** seeded by splitmix64, with
// uniform and Gaussian draws. The integer stream and the uniforms are bit-identical on every
// platform; the Gaussians (a ziggurat) also rely on std::exp and std::log for their tables and
// rare slow path, so they match where libm rounds alike (glibc, musl, Apple: in practice).
#pragma once
#include <array>
#include <cmath>
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <limits>

namespace ehvalve {

// splitmix64 (Steele, Lea, Flood 2014): one step of the sequence that seeds xoshiro.
[[nodiscard]] constexpr std::uint64_t splitmix64(std::uint64_t& state) noexcept {
  state += 0x9E3779B97F4A7C15ULL;
  std::uint64_t z = state;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

// xoshiro256** 1.0 (Blackman, Vigna 2018): 256-bit state, period 2^256 - 1.
class Xoshiro256StarStar {
 public:
  constexpr explicit Xoshiro256StarStar(std::uint64_t seed = 1) noexcept { reseed(seed); }

  constexpr void reseed(std::uint64_t seed) noexcept {
    for (auto& word : state_) word = splitmix64(seed);  // never all zero
  }

  constexpr std::uint64_t next() noexcept {
    const std::uint64_t result = rotl(state_[1] * 5, 7) * 9;
    const std::uint64_t t = state_[1] << 17;
    state_[2] ^= state_[0];
    state_[3] ^= state_[1];
    state_[1] ^= state_[2];
    state_[0] ^= state_[3];
    state_[2] ^= t;
    state_[3] = rotl(state_[3], 45);
    return result;
  }

 private:
  static constexpr std::uint64_t rotl(std::uint64_t x, int k) noexcept {
    return (x << k) | (x >> (64 - k));
  }
  std::array<std::uint64_t, 4> state_{};
};

// The seed of an independent stream `stream` derived from a plant seed (one per noise source).
[[nodiscard]] constexpr std::uint64_t stream_seed(std::uint64_t seed,
                                                  std::uint64_t stream) noexcept {
  std::uint64_t state = seed ^ (stream * 0xD1B54A32D192ED03ULL);
  return splitmix64(state);
}

// The 128-layer ziggurat of the standard normal (Marsaglia and Tsang 2000): layer i spans
// |x| < x_i with f(x_i) = e^{-x_i^2/2}; threshold[i] = 2^31*x_{i-1}/x_i decides acceptance in the
// layer's rectangle from a 31-bit magnitude alone, width[i] = x_i/2^31 scales it.
struct NormalZiggurat {
  static constexpr int layers = 128;
  static constexpr double tail_start = 3.442619855899;       // x_127 = r
  static constexpr double layer_area = 9.91256303526217e-3;  // v
  std::array<std::uint32_t, layers> threshold{};
  std::array<double, layers> width{};
  std::array<double, layers> density{};

  NormalZiggurat() noexcept {
    constexpr double m = 2147483648.0;  // 2^31
    double x = tail_start, previous = tail_start;
    const double base = layer_area / std::exp(-0.5 * x * x);  // layer 0's width, tail included
    threshold[0] = static_cast<std::uint32_t>(x / base * m);
    threshold[1] = 0;
    width[0] = base / m;
    width[layers - 1] = x / m;
    density[0] = 1;
    density[layers - 1] = std::exp(-0.5 * x * x);
    for (int i = layers - 2; i >= 1; --i) {
      x = std::sqrt(-2 * std::log(layer_area / x + std::exp(-0.5 * x * x)));
      const auto u = static_cast<std::size_t>(i);
      threshold[u + 1] = static_cast<std::uint32_t>(x / previous * m);
      previous = x;
      density[u] = std::exp(-0.5 * x * x);
      width[u] = x / m;
    }
  }

  // The one table of the program (built on first use; no heap).
  static const NormalZiggurat& instance() noexcept {
    static const NormalZiggurat table;
    return table;
  }
};

// Uniform and standard-normal draws of type S from one xoshiro256** stream.
template <std::floating_point S>
class Noise {
 public:
  explicit Noise(std::uint64_t seed = 1) noexcept
      : rng_(seed), ziggurat_(&NormalZiggurat::instance()) {}

  constexpr void reseed(std::uint64_t seed) noexcept { rng_.reseed(seed); }

  // Uniform on [0, 1): the top `digits` bits of one draw, so every value is exact in S.
  constexpr S uniform() noexcept {
    constexpr int digits = std::numeric_limits<S>::digits;
    constexpr S scale = S(1) / static_cast<S>(std::uint64_t{1} << digits);
    return static_cast<S>(rng_.next() >> (64 - digits)) * scale;
  }

  // Uniform on [low, high).
  constexpr S uniform(S low, S high) noexcept { return low + (high - low) * uniform(); }

  // Standard normal from the ziggurat: one draw and one compare 99 % of the time. The layer
  // comes from the low 7 bits and the signed value from the top 32, so they are independent
  // (the flaw of the original, which shared bits, noted by Doornik 2005). Computed in double:
  // a float and a double stream with the same seed give the same normals, rounded.
  S gaussian() noexcept {
    const NormalZiggurat& z = *ziggurat_;
    for (;;) {
      const std::uint64_t bits = rng_.next();
      const auto layer = static_cast<std::size_t>(bits & 127U);
      const auto value = static_cast<std::int32_t>(bits >> 32);
      const auto magnitude =
          static_cast<std::uint32_t>(value < 0 ? -static_cast<std::int64_t>(value) : value);
      const double x = static_cast<double>(value) * z.width[layer];
      if (magnitude < z.threshold[layer]) return static_cast<S>(x);
      if (layer == 0) return static_cast<S>(tail(value < 0));
      // The wedge between the layer's rectangle and the curve: accept under the density.
      const double y =
          z.density[layer] + open_uniform() * (z.density[layer - 1] - z.density[layer]);
      if (y < std::exp(-0.5 * x * x)) return static_cast<S>(x);
    }
  }

 private:
  // Uniform on (0, 1), never 0, for the logarithms.
  double open_uniform() noexcept {
    return (static_cast<double>(rng_.next() >> 11) + 0.5) * (1.0 / 9007199254740992.0);
  }
  // Beyond r (Marsaglia 1964): x = r + e1/r with e1, e2 exponential, accepted if 2*e2 > e1^2/r^2.
  double tail(bool negative) noexcept {
    constexpr double r = NormalZiggurat::tail_start;
    double x{}, y{};
    do {
      x = -std::log(open_uniform()) / r;
      y = -std::log(open_uniform());
    } while (y + y < x * x);
    return negative ? -(r + x) : r + x;
  }

  Xoshiro256StarStar rng_;
  const NormalZiggurat* ziggurat_;
};

}  // namespace ehvalve
