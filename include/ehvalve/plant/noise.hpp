// Seeded, reproducible noise for the plant models: xoshiro256** seeded by splitmix64, with
// uniform and Gaussian draws. The integer stream and the uniforms are bit-identical on every
// platform; the Gaussians (Marsaglia's polar method) also rely on std::log and std::sqrt.
#pragma once
#include <array>
#include <cmath>
#include <concepts>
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
[[nodiscard]] constexpr std::uint64_t stream_seed(std::uint64_t seed, std::uint64_t stream) noexcept {
  std::uint64_t state = seed ^ (stream * 0xD1B54A32D192ED03ULL);
  return splitmix64(state);
}

// Uniform and standard-normal draws of type S from one xoshiro256** stream.
template <std::floating_point S>
class Noise {
 public:
  constexpr explicit Noise(std::uint64_t seed = 1) noexcept : rng_(seed) {}

  constexpr void reseed(std::uint64_t seed) noexcept {
    rng_.reseed(seed);
    has_spare_ = false;
  }

  // Uniform on [0, 1): the top `digits` bits of one draw, so every value is exact in S.
  constexpr S uniform() noexcept {
    constexpr int digits = std::numeric_limits<S>::digits;
    constexpr S scale = S(1) / static_cast<S>(std::uint64_t{1} << digits);
    return static_cast<S>(rng_.next() >> (64 - digits)) * scale;
  }

  // Uniform on [low, high).
  constexpr S uniform(S low, S high) noexcept { return low + (high - low) * uniform(); }

  // Standard normal (Marsaglia polar method; the second value of each pair is kept).
  S gaussian() noexcept {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    S u{}, v{}, s{};
    do {
      u = uniform(S(-1), S(1));
      v = uniform(S(-1), S(1));
      s = u * u + v * v;
    } while (s >= S(1) || !(s > S(0)));
    const S factor = std::sqrt(S(-2) * std::log(s) / s);
    spare_ = v * factor;
    has_spare_ = true;
    return u * factor;
  }

 private:
  Xoshiro256StarStar rng_;
  S spare_ = S(0);
  bool has_spare_ = false;
};

}  // namespace ehvalve
