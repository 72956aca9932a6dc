#include <algorithm>
#include <cmath>
#include <complex>
#include <numbers>
#include <random>
#include <vector>

#include <catch2/catch.hpp>

#include <ehvalve/control/emc_predictor.hpp>
#include <ehvalve/design/predictor_design.hpp>
#include <ehvalve/plant/valve_params.hpp>

#include "predictor_examples.hpp"
#include "support/allocation_counter.hpp"
#include "support/tolerance.hpp"

using ehvalve::test::example_complementary_eigenvalues;
using ehvalve::test::for_each_predictor_order;

namespace {

constexpr ehvalve::ValveParams<double> valve{};

// Bit-exact comparison that -Wfloat-equal accepts.
Approx exactly(double v) { return Approx(v).epsilon(0).margin(0); }

template <class S, std::size_t N>
ehvalve::PredictorGains<S, N> example_gains() {
  const auto d = ehvalve::design_predictor<S, N>(example_complementary_eigenvalues<S, N>());
  REQUIRE(d.ok());
  return d.gains;
}

// The first `length` samples of the impulse responses of V_px, V_pv, V_pa, by an inverse DFT of
// eq. 23 on M points (the responses decay as 0.95^k, so aliasing is far below rounding).
template <std::size_t N>
std::array<std::vector<double>, 3> impulse_from_transfer_function(
    const ehvalve::PredictorCoefficients<double, N>& c, std::size_t length) {
  constexpr std::size_t M = 8192;
  const double T = valve.tick_s;
  std::vector<ehvalve::PredictorResponse<double>> H(M / 2 + 1);
  for (std::size_t m = 0; m <= M / 2; ++m)
    H[m] = ehvalve::predictor_response(c, double(m) / (double(M) * T), T);
  std::array<std::vector<double>, 3> h;
  for (auto& v : h) v.assign(length, 0.0);
  for (std::size_t k = 0; k < length; ++k) {
    for (std::size_t m = 0; m <= M / 2; ++m) {
      const double w = m == 0 || m == M / 2 ? 1.0 : 2.0;  // the conjugate half of the spectrum
      const auto e = std::polar(1.0, 2.0 * std::numbers::pi * double(m * k % M) / double(M));
      h[0][k] += w * (H[m].position * e).real();
      h[1][k] += w * (H[m].rate * e).real();
      h[2][k] += w * (H[m].acceleration * e).real();
    }
    for (auto& v : h) v[k] /= double(M);
  }
  return h;
}

}  // namespace

TEMPLATE_TEST_CASE("the first update starts from its measurement; reset(x) is at rest",
                   "[predictor]", float, double) {
  using S = TestType;
  ehvalve::EmcPredictor<S> p(ehvalve::paper_predictor_gains<S>());
  const S y = S(0.7e-3);
  auto out = p.update(y);
  REQUIRE(out.position_m == exactly(y));  // x̂ = y_x, v̂ = d̂ = q = 0, so e_m = 0 and â = 0
  REQUIRE(out.rate_m_per_tick == exactly(0));
  REQUIRE(out.acceleration_m_per_tick2 == exactly(0));
  for (int i = 0; i < 100; ++i) out = p.update(y + S(1e-4));
  REQUIRE(out.position_m > y);  // it moved: not at rest any more

  p.reset();
  out = p.update(S(-1e-3));
  REQUIRE(out.position_m == exactly(S(-1e-3)));
  REQUIRE(out.rate_m_per_tick == exactly(0));

  p.reset(S(0.5e-3));  // steady state: a constant measurement there changes nothing, exactly
  for (int i = 0; i < 1000; ++i) {
    out = p.update(S(0.5e-3));
    REQUIRE(out.position_m == exactly(S(0.5e-3)));
    REQUIRE(out.rate_m_per_tick == exactly(0));
    REQUIRE(out.acceleration_m_per_tick2 == exactly(0));
  }
  REQUIRE(p.gains().l_a == exactly(ehvalve::paper_predictor_gains<S>().l_a));
}

TEST_CASE("impulse and step responses equal the transfer functions of eq. 23",
          "[predictor][theorem]") {
  constexpr std::size_t length = 400;
  for_each_predictor_order([&]<std::size_t N>() {
    INFO("order " << N);
    const auto gains = example_gains<double, N>();
    const auto h =
        impulse_from_transfer_function<N>(ehvalve::predictor_coefficients(gains), length);
    ehvalve::EmcPredictor<double, N> impulse(gains), step(gains);
    impulse.reset(0.0);
    step.reset(0.0);
    std::array<double, 3> sum{};
    for (std::size_t k = 0; k < length; ++k) {
      const auto a = impulse.update(k == 0 ? 1.0 : 0.0);
      const auto b = step.update(1.0);
      const std::array<double, 3> got{a.position_m, a.rate_m_per_tick, a.acceleration_m_per_tick2};
      const std::array<double, 3> stepped{b.position_m, b.rate_m_per_tick,
                                          b.acceleration_m_per_tick2};
      for (std::size_t j = 0; j < 3; ++j) {
        sum[j] += h[j][k];
        REQUIRE(got[j] == Approx(h[j][k]).margin(1e-12));
        REQUIRE(stepped[j] == Approx(sum[j]).margin(1e-11));
      }
    }
    // â(0) = l_a: V_pa is biproper with D = l_a; the step settles at x̂ = 1.
    REQUIRE(h[2][0] == Approx(gains.l_a).epsilon(1e-10));
    REQUIRE(sum[0] == Approx(1.0).epsilon(1e-6));
  });
}

TEST_CASE("v-hat is the increment of x-hat and a-hat the increment of v-hat, for any input",
          "[predictor]") {
  for_each_predictor_order([&]<std::size_t N>() {
    ehvalve::EmcPredictor<double, N> p(example_gains<double, N>());
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> noise(-1e-3, 1e-3);
    auto prev = p.update(noise(rng));
    for (int i = 0; i < 2000; ++i) {
      const auto out = p.update(noise(rng));
      REQUIRE(out.position_m - prev.position_m == Approx(prev.rate_m_per_tick).margin(1e-18));
      REQUIRE(out.rate_m_per_tick - prev.rate_m_per_tick ==
              Approx(prev.acceleration_m_per_tick2).margin(1e-18));
      prev = out;
    }
  });
}

TEST_CASE("order N follows a polynomial of degree N - 2 with no steady error (drift chain)",
          "[predictor]") {
  // 1 - V_px = δ^(N-1)(δ + β)/P(δ): the model error of a degree N-2 polynomial vanishes, while
  // an order N - 1 predictor keeps a constant error on it (a ramp acceleration needs order 5).
  for_each_predictor_order([&]<std::size_t N>() {
    if constexpr (N > 3) {
      INFO("order " << N);
      ehvalve::EmcPredictor<double, N> full(example_gains<double, N>());
      ehvalve::EmcPredictor<double, N - 1> short_chain(example_gains<double, N - 1>());
      // Centred on the observation window so that |y| <= 1 mm there and rounding stays small.
      auto y = [](double i) { return 1e-3 * std::pow((i - 1100.0) / 100.0, double(N - 2)); };
      double error_full = 0, error_short = 0;
      for (int i = 0; i <= 1200; ++i) {
        const double yi = y(double(i));
        const double ef = std::abs(full.update(yi).position_m - yi);
        const double es = std::abs(short_chain.update(yi).position_m - yi);
        if (i >= 1000) {
          error_full = std::max(error_full, ef);
          error_short = std::max(error_short, es);
        }
      }
      REQUIRE(error_full < 1e-15);
      REQUIRE(error_short > 1e-9);
    }
  });
  // Constant acceleration: â settles at δ²y exactly (order 4).
  ehvalve::EmcPredictor<double> p(ehvalve::paper_predictor_gains<double>());
  ehvalve::EmcPredictor<double>::Output out{};
  for (int i = 0; i < 2000; ++i) out = p.update(0.5 * 2e-9 * double(i) * double(i));
  REQUIRE(out.acceleration_m_per_tick2 == Approx(2e-9).epsilon(1e-9));
}

TEST_CASE("float follows double within 1e-5 over 1e5 ticks of a noisy sine", "[predictor][float]") {
  for_each_predictor_order([&]<std::size_t N>() {
    INFO("order " << N);
    ehvalve::EmcPredictor<double, N> pd(example_gains<double, N>());
    ehvalve::EmcPredictor<float, N> pf(example_gains<float, N>());
    std::mt19937 rng(42);
    std::normal_distribution<double> noise(0.0, 2e-6);  // about the LVDT noise per tick
    const double amplitude = valve.spool.max_position_m;
    std::array<double, 3> worst{}, largest{};
    for (int i = 0; i < 100000; ++i) {
      const double y =
          amplitude * std::sin(2.0 * std::numbers::pi * 37.0 * valve.tick_s * i) + noise(rng);
      const auto d = pd.update(y);
      const auto f = pf.update(float(y));
      const std::array<double, 3> dv{d.position_m, d.rate_m_per_tick, d.acceleration_m_per_tick2};
      const std::array<double, 3> fv{f.position_m, f.rate_m_per_tick, f.acceleration_m_per_tick2};
      for (std::size_t j = 0; j < 3; ++j) {
        worst[j] = std::max(worst[j], std::abs(fv[j] - dv[j]));
        largest[j] = std::max(largest[j], std::abs(dv[j]));
      }
    }
    for (std::size_t j = 0; j < 3; ++j) {
      INFO("output " << j << ": " << worst[j] << " of " << largest[j]);
      REQUIRE(worst[j] <= 1e-5 * largest[j]);
    }
  });
}

TEMPLATE_TEST_CASE("construction, ticks and reset allocate nothing", "[predictor][heap]", float,
                   double) {
  using S = TestType;
  const auto gains = ehvalve::paper_predictor_gains<S>();
  S sink = S(0);
  const auto n = ehvalve::test::allocations_during([&] {
    ehvalve::EmcPredictor<S> p(gains);
    for (int i = 0; i < 10000; ++i) sink += p.update(S(1e-4) * S(i % 17)).acceleration_m_per_tick2;
    p.reset();
    p.reset(S(1e-3));
    sink += p.update(S(1e-3)).position_m;
  });
  REQUIRE(n == 0);
  REQUIRE(std::abs(sink) > S(0));
}

TEST_CASE("the predictor runs in a constant expression", "[predictor][constexpr]") {
  constexpr auto after_three = [] {
    ehvalve::EmcPredictor<double> p(ehvalve::paper_predictor_gains<double>());
    p.update(0.0);
    p.update(1.0);
    return p.update(1.0);
  }();
  // Tick 1: e = 1, â = l_a; tick 2: x̂ = 0, v̂ = l_a = 0.2256.
  STATIC_REQUIRE(after_three.position_m > -1e-12);
  STATIC_REQUIRE(after_three.position_m < 1e-12);
  STATIC_REQUIRE(after_three.rate_m_per_tick > 0.2255);
  STATIC_REQUIRE(after_three.rate_m_per_tick < 0.2257);
}
