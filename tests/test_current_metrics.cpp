#include <cmath>
#include <numbers>
#include <span>
#include <vector>

#include <catch2/catch.hpp>

#include <ehvalve/sim/current_metrics.hpp>

using ehvalve::current_chatter_rms_a;

TEMPLATE_TEST_CASE("a ramp and a constant have no chatter", "[current_metrics]", float, double) {
  using S = TestType;
  std::vector<S> i(500);
  for (std::size_t k = 0; k < i.size(); ++k) i[k] = S(1.2) + S(1e-3) * static_cast<S>(k);
  REQUIRE(current_chatter_rms_a<S>(i, {}) == Approx(0).margin(sizeof(S) == 4 ? 2e-6 : 1e-12));
}

TEMPLATE_TEST_CASE("a sine's chatter is its amplitude times |1 - M(f)| over sqrt 2",
                   "[current_metrics]", float, double) {
  using S = TestType;
  // M(f) of the trapezoidal 10-tick mean: (1 + 2·Σ_{j=1}^{4} cos(jθ) + cos(5θ))/10, θ = 2πfT.
  for (const double f : {50.0, 500.0, 2000.0, 4500.0}) {
    const double theta = 2 * std::numbers::pi * f * 1e-4;
    double m = 1 + std::cos(5 * theta);
    for (int j = 1; j <= 4; ++j) m += 2 * std::cos(j * theta);
    m /= 10;
    std::vector<S> i(20000);
    for (std::size_t k = 0; k < i.size(); ++k)
      i[k] = static_cast<S>(1.5 + 0.1 * std::sin(theta * static_cast<double>(k)));
    const double expected = 0.1 * std::abs(1 - m) / std::sqrt(2.0);
    REQUIRE(current_chatter_rms_a<S>(i, {}) == Approx(expected).epsilon(2e-3).margin(1e-6));
  }
}

TEMPLATE_TEST_CASE("a deliberate dither given beside the current is left out", "[current_metrics]",
                   float, double) {
  using S = TestType;
  std::vector<S> i(4000), d(4000);
  for (std::size_t k = 0; k < i.size(); ++k) {
    d[k] =
        static_cast<S>(0.26 * std::sin(2 * std::numbers::pi * 500 * 1e-4 * static_cast<double>(k)));
    i[k] = S(1.5) + d[k];
  }
  REQUIRE(current_chatter_rms_a<S>(i, {}) > S(0.06));  // 0.26·|1 - M(500 Hz)|/√2 = 0.068 A
  REQUIRE(current_chatter_rms_a<S>(i, d) == Approx(0).margin(1e-6));
  // A record shorter than a window has no figure; `first` skips the start.
  REQUIRE(current_chatter_rms_a<S>(std::span<const S>(i).first(10), {}) == Approx(0).margin(0));
  std::vector<S> jump(1000, S(1));
  for (std::size_t k = 500; k < jump.size(); ++k) jump[k] = S(2);
  REQUIRE(current_chatter_rms_a<S>(jump, {}, 600) == Approx(0).margin(1e-6));
  REQUIRE(current_chatter_rms_a<S>(jump, {}) > S(0.01));
}
