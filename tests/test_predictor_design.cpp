#include <algorithm>
#include <cmath>
#include <complex>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include <ehvalve/design/predictor_design.hpp>

#include "predictor_examples.hpp"
#include "support/allocation_counter.hpp"
#include "support/tolerance.hpp"

using ehvalve::test::example_complementary_eigenvalues;
using ehvalve::test::for_each_predictor_order;

namespace {

constexpr double tick_s = 100e-6;

template <class S>
std::vector<S> log_spaced(S low, S high, std::size_t n) {
  std::vector<S> out(n);
  for (std::size_t i = 0; i < n; ++i) out[i] = low * std::pow(high / low, S(i) / S(n - 1));
  return out;
}

template <class S>
S relative_error(std::complex<S> a, std::complex<S> b) {
  return std::abs(a - b) / std::max(std::abs(b), std::numeric_limits<S>::min());
}

// One record of tests/data/predictor_gains.txt (tests/golden/predictor_gains.py).
struct Golden {
  std::string name;
  std::size_t order = 0;
  std::vector<double> gamma, free, c, gains, peak, bandwidth, attenuation;
  std::vector<std::vector<double>> responses;  // f, Re/Im of V_px, V_pv, V_pa
};

std::vector<Golden> read_golden() {
  std::ifstream in(EHVALVE_TEST_DATA_DIR "/predictor_gains.txt");
  REQUIRE(in.good());
  std::vector<Golden> out;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream row(line);
    std::string key;
    row >> key;
    auto numbers = [&] {
      std::vector<double> v;
      std::string token;
      while (row >> token) v.push_back(std::stod(token));  // stod reads "nan"
      return v;
    };
    if (key == "design") {
      out.emplace_back();
      row >> out.back().name >> out.back().order;
    } else if (key == "gamma")
      out.back().gamma = numbers();
    else if (key == "free")
      out.back().free = numbers();
    else if (key == "c")
      out.back().c = numbers();
    else if (key == "gains")
      out.back().gains = numbers();
    else if (key == "peak")
      out.back().peak = numbers();
    else if (key == "bandwidth_3db")
      out.back().bandwidth = numbers();
    else if (key == "attenuation_0.1")
      out.back().attenuation = numbers();
    else if (key == "response")
      out.back().responses.push_back(numbers());
  }
  return out;
}

template <class S, std::size_t N, std::size_t M = N>
std::array<S, M> to_array(const std::vector<double>& v, std::size_t offset = 0) {
  REQUIRE(v.size() >= offset + M);
  std::array<S, M> a{};
  for (std::size_t k = 0; k < M; ++k) a[k] = S(v[offset + k]);
  return a;
}

void require_optional_near(std::optional<double> value, double golden, double tolerance) {
  if (std::isnan(golden)) {
    REQUIRE_FALSE(value.has_value());
  } else {
    REQUIRE(value.has_value());
    REQUIRE(*value == Approx(golden).epsilon(tolerance));
  }
}

template <class S, std::size_t N>
void check_against_golden(const Golden& g) {
  INFO("design " << g.name);
  constexpr std::size_t n = N - 3;
  const auto design =
      ehvalve::design_predictor<S, N>(to_array<S, N>(g.gamma), to_array<S, N, n>(g.free));
  REQUIRE(design.ok());
  const S tol = ehvalve::test::relative_tolerance<S>() * S(10);
  const S scale = S(g.c[N - 1]);  // gains of order β, so small ones are compared absolutely
  for (std::size_t k = 0; k < N; ++k)
    REQUIRE(design.c[k] == Approx(g.c[k]).epsilon(tol).margin(tol * scale));
  const auto& p = design.gains;
  REQUIRE(p.beta == Approx(g.gains[0]).epsilon(tol));
  REQUIRE(p.l_a == Approx(g.gains[1]).epsilon(tol));
  REQUIRE(p.m_a == Approx(g.gains[2]).epsilon(tol).margin(tol * scale));
  for (std::size_t k = 0; k < n; ++k) {
    REQUIRE(p.l_d[k] == Approx(g.gains[3 + k]).epsilon(tol).margin(tol * scale));
    REQUIRE(p.m_d[k] == Approx(g.gains[3 + n + k]).epsilon(tol).margin(tol * scale));
  }
  if constexpr (std::is_same_v<S, double>) {
    // numpy's direct solve loses digits as l_a/|V_pa| near f = 0: hence 1e-9, not 1e-12.
    for (const auto& r : g.responses) {
      const std::complex<double> x{r[1], r[2]}, v{r[3], r[4]}, a{r[5], r[6]};
      for (const auto& got : {ehvalve::predictor_response(design.c, r[0], tick_s),
                              ehvalve::predictor_response_state_space(p, r[0], tick_s)}) {
        REQUIRE(relative_error(got.position, x) < 1e-9);
        REQUIRE(relative_error(got.rate, v) < 1e-9);
        REQUIRE(relative_error(got.acceleration, a) < 1e-9);
      }
    }
    const auto peak = ehvalve::predictor_gain_peak(design.c, tick_s);
    REQUIRE(peak.gain == Approx(g.peak[0]).epsilon(1e-10));
    REQUIRE(peak.frequency_hz == Approx(g.peak[1]).epsilon(1e-5));  // a flat maximum
    require_optional_near(ehvalve::predictor_bandwidth_3db_hz(design.c, tick_s), g.bandwidth[0],
                          1e-9);
    require_optional_near(ehvalve::predictor_attenuation_frequency_hz(design.c, tick_s, 0.1),
                          g.attenuation[0], 1e-9);
  }
}

template <class S>
void check_all_golden() {
  const auto golden = read_golden();
  REQUIRE(golden.size() >= 10);
  for (const auto& g : golden) {
    switch (g.order) {
      case 3:
        check_against_golden<S, 3>(g);
        break;
      case 4:
        check_against_golden<S, 4>(g);
        break;
      case 5:
        check_against_golden<S, 5>(g);
        break;
      case 6:
        check_against_golden<S, 6>(g);
        break;
      case 7:
        check_against_golden<S, 7>(g);
        break;
      case 8:
        check_against_golden<S, 8>(g);
        break;
      default:
        FAIL("unsupported order in the golden data");
    }
  }
}

}  // namespace

TEMPLATE_TEST_CASE("gains, responses, peak, -3 dB and f_v match the numpy golden data", "[design]",
                   float, double) {
  check_all_golden<TestType>();
}

TEST_CASE("the paper's design has the numbers of docs/MODEL.md §4.2", "[design][paper]") {
  constexpr auto gains = ehvalve::paper_predictor_gains<double>();
  constexpr auto c = ehvalve::predictor_coefficients(gains);
  STATIC_REQUIRE(c[3] > 0.88 - 1e-12);
  STATIC_REQUIRE(c[3] < 0.88 + 1e-12);
  REQUIRE(c[2] == Approx(0.2256).epsilon(1e-12));
  REQUIRE(c[1] == Approx(0.01408).epsilon(1e-12));
  REQUIRE(c[0] == Approx(0.000256).epsilon(1e-12));
  REQUIRE(gains.m_d[0] == Approx(c[0]).epsilon(1e-12));  // l_d = 0 leaves m_d = c_0

  const auto check = ehvalve::check_eq24(c, tick_s);
  REQUIRE(check.peak.gain == Approx(1.28).epsilon(2e-3));
  REQUIRE(check.peak.frequency_hz == Approx(186).epsilon(3e-3));
  REQUIRE(*ehvalve::predictor_bandwidth_3db_hz(c, tick_s) == Approx(833).epsilon(2e-3));
  REQUIRE(*check.attenuation_frequency_hz == Approx(3.9e3).epsilon(1e-2));
  REQUIRE_FALSE(check.peak_ok);  // 1.28 > 1.25: the paper's own choice fails slightly
  REQUIRE(check.attenuation_ok);
  REQUIRE_FALSE(check.passes());
  // Relaxing V_p,max to 1.3 passes; asking f_v below 0.7·f_max fails the attenuation check.
  REQUIRE(ehvalve::check_eq24(c, tick_s, {1.3, 0.1, 1.0}).passes());
  REQUIRE_FALSE(ehvalve::check_eq24(c, tick_s, {1.3, 0.1, 0.7}).attenuation_ok);

  REQUIRE(ehvalve::bandwidth_ratio_lower_bound(c[2], 1.25, 0.1) == Approx(0.322).epsilon(1e-3));
  const double nu = *check.attenuation_frequency_hz / ehvalve::nyquist_frequency_hz(tick_s);
  REQUIRE(ehvalve::paper_heuristic_k_infinity(nu) == Approx(5.9).epsilon(2e-2));  // vs c_2 = 0.2256
}

TEST_CASE("the exact bandwidth bound holds for every design, the paper's heuristic is consistent",
          "[design][bound]") {
  // ν = f_v/f_max ≥ (ln K_∞ - ln α)/(ln V_peak - ln α) with the design's own peak (eqs. 24-25).
  auto check = [&]<std::size_t N>(const std::array<double, N>& gamma) {
    const auto d = ehvalve::design_predictor<double, N>(gamma);
    REQUIRE(d.ok());
    const auto peak = ehvalve::predictor_gain_peak(d.c, tick_s);
    const auto fv = ehvalve::predictor_attenuation_frequency_hz(d.c, tick_s, 0.1);
    REQUIRE(fv.has_value());
    const double nu = *fv / ehvalve::nyquist_frequency_hz(tick_s);
    REQUIRE(nu >= ehvalve::bandwidth_ratio_lower_bound(d.c[N - 2], peak.gain, 0.1));
  };
  check(ehvalve::paper_complementary_eigenvalues<double>());
  check(std::array<double, 4>{0.3, 0.2, 0.1, 0.05});
  check(std::array<double, 4>{0.1, 0.1, 0.1, 0.1});
  check(std::array<double, 3>{0.5, 0.2, 0.1});
  check(std::array<double, 5>{0.3, 0.2, 0.1, 0.05, 0.02});

  const auto nu = ehvalve::paper_heuristic_bandwidth_ratio(1.25, 0.1);
  REQUIRE(nu.has_value());
  REQUIRE(ehvalve::paper_rho_heuristic(*nu, 1.25, 0.1) == Approx(1.0).epsilon(1e-9));
  REQUIRE(ehvalve::paper_rho_heuristic(*nu * 0.99, 1.25, 0.1) > 1.0);
  REQUIRE(ehvalve::paper_rho_heuristic(0.25, 1.25, 0.1) < 1.0);  // eq. 30's reading is inside
  // Eq. 28 is eq. 29 times (ln α - 2 ln π): ρ(ν) = 1 where the two sides of eq. 28 meet.
  const double lhs = std::log(ehvalve::paper_heuristic_k_infinity(*nu));
  REQUIRE(lhs == Approx(*nu * std::log(1.25) + (1 - *nu) * std::log(0.1)).epsilon(1e-9));
}

TEST_CASE("state-space response equals the coefficient form to 1e-12 at many frequencies",
          "[design][theorem]") {
  const auto frequencies = log_spaced(0.1, 4999.9, 200);
  for_each_predictor_order([&]<std::size_t N>() {
    INFO("order " << N);
    const auto d =
        ehvalve::design_predictor<double, N>(example_complementary_eigenvalues<double, N>());
    REQUIRE(d.ok());
    for (double f : frequencies) {
      const auto a = ehvalve::predictor_response(d.c, f, tick_s);
      const auto b = ehvalve::predictor_response_state_space(d.gains, f, tick_s);
      INFO("f = " << f);
      REQUIRE(relative_error(b.position, a.position) < 1e-12);
      REQUIRE(relative_error(b.rate, a.rate) < 1e-12);
      REQUIRE(relative_error(b.acceleration, a.acceleration) < 1e-12);
    }
  });
}

TEST_CASE("Theorem 1: the responses do not depend on the free gains in their interval",
          "[design][theorem]") {
  const auto frequencies = log_spaced(1.0, 4999.0, 40);
  for_each_predictor_order([&]<std::size_t N>() {
    if constexpr (N > 3) {
      constexpr std::size_t n = N - 3;
      INFO("order " << N);
      const auto gamma = example_complementary_eigenvalues<double, N>();
      const auto base = ehvalve::design_predictor<double, N>(gamma);
      REQUIRE(base.ok());
      for (double t : {0.0, 0.25, 0.5, 1.0}) {  // from the low end (or high - 1) to the high end
        std::array<double, n> free{};
        for (std::size_t k = 0; k < n; ++k) {
          const auto range = ehvalve::free_gain_interval(base.c, free, k);
          const double low = std::isfinite(range.low) ? range.low : range.high - 1.0;
          free[k] = low + t * (range.high - low);
        }
        const auto d = ehvalve::design_predictor<double, N>(gamma, free);
        REQUIRE(d.ok());
        const auto c = ehvalve::predictor_coefficients(d.gains);
        for (std::size_t k = 0; k < N; ++k)
          REQUIRE(c[k] == Approx(base.c[k]).epsilon(1e-12).margin(1e-15));
        REQUIRE(d.gains.m_a <= 1e-14);  // the sign convention that defines the interval
        for (std::size_t k = 0; k < n; ++k) REQUIRE(d.gains.m_d[k] >= -1e-14);
        for (double f : frequencies) {
          const auto a = ehvalve::predictor_response_state_space(base.gains, f, tick_s);
          const auto b = ehvalve::predictor_response_state_space(d.gains, f, tick_s);
          REQUIRE(relative_error(b.position, a.position) < 1e-12);
          REQUIRE(relative_error(b.rate, a.rate) < 1e-12);
          REQUIRE(relative_error(b.acceleration, a.acceleration) < 1e-11);
        }
      }
    }
  });
}

TEST_CASE("free gains outside the interval are rejected and named", "[design][validation]") {
  const auto gamma = ehvalve::paper_complementary_eigenvalues<double>();
  const auto c = ehvalve::predictor_coefficients(gamma);
  const auto range = ehvalve::free_gain_interval(c, std::array<double, 1>{}, 0);
  REQUIRE(range.low == Approx(c[1] - c[3] * c[2]).epsilon(1e-12));  // eq. 21
  REQUIRE(range.high == Approx(c[0] / c[3]).epsilon(1e-12));
  REQUIRE(range.low < 0.0);
  REQUIRE(range.high > 0.0);
  REQUIRE(ehvalve::design_predictor(gamma, {range.low}).ok());
  REQUIRE(ehvalve::design_predictor(gamma, {range.high}).ok());
  for (double bad : {range.high * 1.001, range.low * 1.001}) {
    const auto d = ehvalve::design_predictor(gamma, {bad});
    REQUIRE(d.validation.status == ehvalve::Status::out_of_range);
    REQUIRE(std::string(d.validation.field) == "l_d[0]");
  }
  const auto nan = ehvalve::design_predictor(gamma, {std::numeric_limits<double>::quiet_NaN()});
  REQUIRE(nan.validation.status == ehvalve::Status::not_finite);

  // Order 5: l_d[1] just past its end (given l_d[0] = 0) is named; l_d[0] is still admissible.
  const std::array<double, 5> gamma5{0.8, 0.4, 0.2, 0.1, 0.05};
  const auto c5 = ehvalve::predictor_coefficients(gamma5);
  const double high = ehvalve::free_gain_interval(c5, std::array<double, 2>{}, 1).high;
  const auto d5 = ehvalve::design_predictor(gamma5, {0.0, high + 1e-6});
  REQUIRE(d5.validation.status == ehvalve::Status::out_of_range);
  REQUIRE(std::string(d5.validation.field) == "l_d[1]");
  REQUIRE(ehvalve::design_predictor(gamma5, {0.0, high}).ok());
}

TEMPLATE_TEST_CASE("complementary eigenvalues outside (0, 1] are rejected and named",
                   "[design][validation]", float, double) {
  using S = TestType;
  using A = std::array<S, 4>;
  auto d = ehvalve::design_predictor(A{S(0.4), S(0.4), S(0), S(0.04)});
  REQUIRE(d.validation.status == ehvalve::Status::unstable);
  REQUIRE(std::string(d.validation.field) == "complementary_eigenvalues[2]");
  d = ehvalve::design_predictor(A{S(0.4), S(1.5), S(0.04), S(0.04)});
  REQUIRE(d.validation.status == ehvalve::Status::out_of_range);
  REQUIRE(std::string(d.validation.field) == "complementary_eigenvalues[1]");
  d = ehvalve::design_predictor(A{std::numeric_limits<S>::infinity(), S(0.4), S(0.04), S(0.04)});
  REQUIRE(d.validation.status == ehvalve::Status::not_finite);
  REQUIRE(ehvalve::design_predictor(A{S(1), S(1), S(1), S(1)}).ok());  // dead beat is allowed
  // A compile-time design: the same numbers at compile time (an invalid γ would not compile).
  constexpr auto frozen =
      ehvalve::compile_time_predictor_gains<S, 4>({S(0.5), S(0.3), S(0.1), S(0.05)});
  STATIC_REQUIRE(frozen.beta > S(0.9499) && frozen.beta < S(0.9501));
  STATIC_REQUIRE(
      ehvalve::design_predictor(A{S(0.4), S(-0.1), S(0.04), S(0.04)}).validation.status ==
      ehvalve::Status::unstable);
}

TEST_CASE("the eigenvalues of the state matrix are 1 - gamma_k", "[design][eigen]") {
  for_each_predictor_order([&]<std::size_t N>() {
    INFO("order " << N);
    const auto gamma = example_complementary_eigenvalues<double, N>();
    const auto d = ehvalve::design_predictor<double, N>(gamma);
    auto eig = ehvalve::predictor_eigenvalues(d.gains);
    std::sort(eig.begin(), eig.end(), [](auto a, auto b) { return a.real() < b.real(); });
    std::array<double, N> expected{};
    for (std::size_t k = 0; k < N; ++k) expected[k] = 1.0 - gamma[k];
    std::sort(expected.begin(), expected.end());
    for (std::size_t k = 0; k < N; ++k) {
      REQUIRE(eig[k].real() == Approx(expected[k]).margin(1e-9));
      REQUIRE(eig[k].imag() == Approx(0.0).margin(1e-9));
    }
    // det(zI - A) = Π(z - 1 + γ_k) exactly, even where eigenvalues repeat.
    const auto A = ehvalve::predictor_state_space(d.gains).A;
    for (double z : {-0.7, 0.3, 0.9, 1.2}) {
      double product = 1.0;
      for (double g : gamma) product *= z - 1.0 + g;
      const double det = (z * decltype(A)::Identity() - A).determinant();
      REQUIRE(det == Approx(product).epsilon(1e-12).margin(1e-15));
    }
  });
  // The paper's double roots: numerically split by about √ε, no more.
  const auto paper = ehvalve::predictor_eigenvalues(ehvalve::paper_predictor_gains<double>());
  for (const auto& e : paper) {
    const double to_nearest = std::min(std::abs(e - 0.6), std::abs(e - 0.96));
    REQUIRE(to_nearest < 1e-7);
  }
}

TEST_CASE("the discrete Bode integral equals ln K_inf for stable minimum-phase designs",
          "[design][bode]") {
  auto check = [&]<std::size_t N>(const std::array<double, N>& gamma) {
    const auto d = ehvalve::design_predictor<double, N>(gamma);
    REQUIRE(d.ok());
    const auto b = ehvalve::predictor_bode_integral(d.c);
    INFO("order " << N << " gamma[0] " << gamma[0]);
    REQUIRE(b.minimum_phase);
    REQUIRE(b.ln_k_infinity == Approx(std::log(d.c[N - 2])).epsilon(1e-15));
    REQUIRE(std::abs(b.mean_ln_gain - b.ln_k_infinity) < 1e-6);
  };
  check(ehvalve::paper_complementary_eigenvalues<double>());
  check(std::array<double, 4>{1.0, 1.0, 1.0, 1.0});
  check(std::array<double, 4>{0.9, 0.5, 0.2, 0.01});
  check(std::array<double, 3>{0.7, 0.7, 0.02});
  for_each_predictor_order(
      [&]<std::size_t N>() { check(example_complementary_eigenvalues<double, N>()); });
  // Dead beat at order 8 puts numerator zeros outside the circle: the integral exceeds ln K_inf.
  std::array<double, 8> dead_beat{};
  dead_beat.fill(1.0);
  const auto b = ehvalve::predictor_bode_integral(ehvalve::predictor_coefficients(dead_beat));
  REQUIRE_FALSE(b.minimum_phase);
  REQUIRE(b.mean_ln_gain > b.ln_k_infinity + 0.1);
}

TEST_CASE("requirements validate their fields", "[design][validation]") {
  REQUIRE(ehvalve::PredictorRequirements<double>{}.validate().ok());
  REQUIRE(std::string(ehvalve::PredictorRequirements<double>{1.25, 1.5, 1.0}.validate().field) ==
          "attenuation");
  REQUIRE(std::string(ehvalve::PredictorRequirements<double>{0.9, 0.1, 1.0}.validate().field) ==
          "peak_gain_max");
  REQUIRE(std::string(ehvalve::PredictorRequirements<double>{1.25, 0.1, 0.0}.validate().field) ==
          "bandwidth_ratio_max");
}

TEST_CASE("design and responses allocate nothing", "[design][heap]") {
  const auto gamma = example_complementary_eigenvalues<double, 6>();
  double sink = 0;
  const auto n = ehvalve::test::allocations_during([&] {
    const auto d = ehvalve::design_predictor<double, 6>(gamma);
    sink += std::abs(ehvalve::predictor_response_state_space(d.gains, 100.0, tick_s).position);
    sink += std::abs(ehvalve::predictor_response(d.c, 100.0, tick_s).acceleration);
    sink += ehvalve::predictor_eigenvalues(d.gains)[0].real();
  });
  REQUIRE(n == 0);
  REQUIRE(sink > 0);
}
