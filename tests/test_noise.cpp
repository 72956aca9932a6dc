#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <support/allocation_counter.hpp>

#include <catch2/catch.hpp>

#include <ehvalve/plant/noise.hpp>

// Bit-identical: what "reproducible" and "exactly" mean here (and no -Wfloat-equal).
template <class S>
bool identical(S a, S b) {
  return std::memcmp(&a, &b, sizeof(S)) == 0;
}

using ehvalve::Noise;
using ehvalve::Xoshiro256StarStar;

TEST_CASE("xoshiro256** seeded by splitmix64 matches the reference algorithm", "[noise]") {
  // Golden values from a Python transcription of the authors' reference C (seed 1).
  constexpr std::array<std::uint64_t, 5> golden = {0xb3f2af6d0fc710c5ULL, 0x853b559647364ceaULL,
                                                   0x92f89756082a4514ULL, 0x642e1c7bc266a3a7ULL,
                                                   0xb27a48e29a233673ULL};
  Xoshiro256StarStar rng(1);
  for (const std::uint64_t expected : golden) REQUIRE(rng.next() == expected);
  // constexpr: the same stream at compile time.
  constexpr std::uint64_t first = [] {
    Xoshiro256StarStar r(1);
    return r.next();
  }();
  STATIC_REQUIRE(first == golden[0]);
}

TEMPLATE_TEST_CASE("same seed, same sequence; another seed, another one", "[noise]", float,
                   double) {
  using S = TestType;
  Noise<S> a(42), b(42), c(43);
  bool differs = false;
  for (int i = 0; i < 1000; ++i) {
    const S ua = a.uniform(), ub = b.uniform(), uc = c.uniform();
    REQUIRE(identical(ua, ub));
    differs = differs || !identical(ua, uc);
    const S ga = a.gaussian(), gb = b.gaussian();
    REQUIRE(identical(ga, gb));
    (void)c.gaussian();
  }
  REQUIRE(differs);
  a.reseed(42);
  Noise<S> fresh(42);
  REQUIRE(identical(a.uniform(), fresh.uniform()));
  REQUIRE(ehvalve::stream_seed(7, 1) != ehvalve::stream_seed(7, 2));
}

TEMPLATE_TEST_CASE("uniform draws fill [low, high) with the uniform moments", "[noise]", float,
                   double) {
  using S = TestType;
  Noise<S> noise(3);
  constexpr int n = 200000;
  double sum = 0, sum2 = 0, lowest = 1, highest = 0;
  for (int i = 0; i < n; ++i) {
    const double u = static_cast<double>(noise.uniform());
    REQUIRE(u >= 0.0);
    REQUIRE(u < 1.0);
    sum += u;
    sum2 += u * u;
    lowest = std::min(lowest, u);
    highest = std::max(highest, u);
  }
  const double mean = sum / n, variance = sum2 / n - mean * mean;
  // Five standard errors: sqrt(1/12/n) = 6.5e-4 for the mean, about 2e-4 for the variance.
  REQUIRE(mean == Approx(0.5).margin(5 * 6.5e-4));
  REQUIRE(variance == Approx(1.0 / 12).margin(5 * 2e-4));
  REQUIRE(lowest < 1e-4);
  REQUIRE(highest > 1 - 1e-4);
  for (int i = 0; i < 1000; ++i) {
    const S v = noise.uniform(S(-1.5e-3), S(1.5e-3));
    REQUIRE(v >= S(-1.5e-3));
    REQUIRE(v < S(1.5e-3));
  }
}

TEMPLATE_TEST_CASE("gaussian draws have mean 0, variance 1 and kurtosis 3", "[noise]", float,
                   double) {
  using S = TestType;
  Noise<S> noise(11);
  constexpr int n = 400000;
  double m1 = 0, m2 = 0, m4 = 0;
  std::size_t allocations = ehvalve::test::allocations_during([&] {
    for (int i = 0; i < n; ++i) {
      const double g = static_cast<double>(noise.gaussian());
      m1 += g;
      m2 += g * g;
      m4 += g * g * g * g;
    }
  });
  REQUIRE(allocations == 0);
  m1 /= n;
  m2 /= n;
  m4 /= n;
  // Five standard errors: 1/sqrt(n), sqrt(2/n), sqrt(96/n) for mean, variance and m4.
  REQUIRE(m1 == Approx(0).margin(5 * 1.6e-3));
  REQUIRE(m2 == Approx(1).margin(5 * 2.3e-3));
  REQUIRE(m4 == Approx(3).margin(5 * 1.6e-2));
}

TEMPLATE_TEST_CASE("gaussian draws follow the normal CDF, tails included", "[noise]", float,
                   double) {
  using S = TestType;
  Noise<S> noise(17);
  constexpr int n = 1000000;
  // Counts below each point, against Phi(x) = erfc(-x/sqrt 2)/2; 3.5 and 4 lie beyond the
  // ziggurat's base layer (r = 3.44), so its tail sampler is checked too.
  constexpr std::array<double, 9> points = {-4.0, -3.5, -2.0, -1.0, 0.0, 0.5, 1.5, 3.5, 4.0};
  std::array<int, points.size()> below{};
  for (int i = 0; i < n; ++i) {
    const double g = static_cast<double>(noise.gaussian());
    for (std::size_t k = 0; k < points.size(); ++k) below[k] += g < points[k] ? 1 : 0;
  }
  for (std::size_t k = 0; k < points.size(); ++k) {
    const double p = 0.5 * std::erfc(-points[k] / std::sqrt(2.0));
    const double standard_error = std::sqrt(p * (1 - p) / n);
    REQUIRE(static_cast<double>(below[k]) / n == Approx(p).margin(5 * standard_error + 1e-7));
  }
  // The same seed gives the same normals in float and in double (computed in double, rounded).
  Noise<float> single(99);
  Noise<double> twice(99);
  for (int i = 0; i < 1000; ++i)
    REQUIRE(identical(single.gaussian(), static_cast<float>(twice.gaussian())));
}
