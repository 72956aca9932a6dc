#include <algorithm>
#include <complex>
#include <vector>

#include <Eigen/Eigenvalues>
#include <catch2/catch.hpp>

#include <ehvalve/design/linear_valve.hpp>

namespace {
// The sampled response by an independent route: the alias sum of the continuous response
// through the hold and the tick-mean, H = sum_n P(j w_n) ((1 - e^{-j w_n T}) / (j w_n T))^2.
std::complex<double> alias_sum(const ehvalve::LinearValve<double>& v, double f) {
  const double fs = 1.0 / v.tick_s;
  std::complex<double> sum = 0.0;
  for (int n = -4000; n <= 4000; ++n) {
    const double fn = f + n * fs;
    const std::complex<double> jwT(0.0, 2.0 * M_PI * fn * v.tick_s);
    const std::complex<double> window = (1.0 - std::exp(-jwT)) / jwT;
    sum += ehvalve::current_to_sensor_voltage(v, fn) * window * window;
  }
  return sum;
}
}  // namespace

TEST_CASE("the sampled valve equals the alias sum of the continuous one", "[linear_valve]") {
  const ehvalve::ValveParams<double> p{};
  for (double delay : {0.2e-3, 0.25e-3, 0.05e-3, 0.0}) {
    auto v = ehvalve::linearise(p);
    v.current_delay_s = delay;
    const auto m = ehvalve::sample(v);
    REQUIRE(m.status.ok());
    for (double f : {0.7, 13.0, 50.0, 180.0, 950.0, 3100.0, 4900.0}) {
      const auto exact = ehvalve::sampled_response(m, f, v.tick_s);
      const auto reference = alias_sum(v, f);
      INFO("delay " << delay << " s, f " << f << " Hz");
      REQUIRE(std::abs(exact - reference) <= 1e-7 * std::abs(reference));
    }
  }
}

TEMPLATE_TEST_CASE("the linear valve's static gain is phi*K_s/K", "[linear_valve]", float, double) {
  using S = TestType;
  const ehvalve::ValveParams<S> p{};
  const auto inside = ehvalve::linearise(p, ehvalve::FlowRegion::inside_lap);
  const S expected = p.spool.force_per_current_n_per_a * p.sensor.gain_v_per_m *
                     (S(1) + p.sensor.gain_error) / p.spool.spring_stiffness_n_per_m();
  REQUIRE(std::abs(ehvalve::current_to_sensor_voltage(inside, S(0))) ==
          Approx(expected).epsilon(1e-5));
  // Near z = 1 the solve (zI - A) is ill-conditioned: float keeps about four digits there.
  const auto sampled = ehvalve::sampled_current_to_measurement(inside, S(1e-3));
  REQUIRE(std::abs(sampled) == Approx(expected).epsilon(sizeof(S) == 4 ? 1e-3 : 1e-8));
  // Beyond the lap the flow stiffness adds to the spring: 20 bar lowers the gain by 22 %.
  const auto beyond = ehvalve::linearise(p, ehvalve::FlowRegion::beyond_lap);
  REQUIRE(std::abs(ehvalve::current_to_sensor_voltage(beyond, S(0))) ==
          Approx(expected * p.spool.spring_stiffness_n_per_m() /
                 (p.spool.spring_stiffness_n_per_m() + p.flow.steady_stiffness_n_per_m()))
              .epsilon(1e-5));
}

TEST_CASE("the sampled valve's poles are exp(s_k T) of the continuous poles, plus the delay",
          "[linear_valve]") {
  const ehvalve::ValveParams<double> p{};
  const auto v = ehvalve::linearise(p);
  const auto m = ehvalve::sample(v);
  REQUIRE(m.states() == 8);  // 4 plant states, the tick mean, 3 held inputs (0.2 ms = 2 ticks)
  const Eigen::MatrixXd A = m.A;
  Eigen::EigenSolver<Eigen::MatrixXd> solver(A);
  std::vector<std::complex<double>> poles(solver.eigenvalues().begin(), solver.eigenvalues().end());
  // Continuous poles: the lag, the spool pair and the sensor.
  const double wn2 = v.stiffness_n_per_m / v.mass_kg, c = v.damping_n_s_per_m / v.mass_kg;
  const std::complex<double> spool = {-c / 2, std::sqrt(wn2 - c * c / 4)};
  const std::vector<std::complex<double>> continuous = {
      -1 / v.lag_time_constant_s, spool, std::conj(spool), -1 / v.sensor_time_constant_s};
  for (const auto& s : continuous) {
    const auto z = std::exp(s * v.tick_s);
    const auto nearest = *std::min_element(poles.begin(), poles.end(), [&](auto a, auto b) {
      return std::abs(a - z) < std::abs(b - z);
    });
    REQUIRE(std::abs(nearest - z) < 1e-9);
  }
  const auto zeros =
      std::count_if(poles.begin(), poles.end(), [](auto z) { return std::abs(z) < 1e-6; });
  REQUIRE(zeros == 4);  // the tick mean and the three held inputs
}

TEST_CASE("a delay longer than the sampled model holds is reported", "[linear_valve]") {
  auto v = ehvalve::linearise(ehvalve::ValveParams<double>{});
  v.current_delay_s = 2e-3;  // 20 ticks
  REQUIRE(ehvalve::sample(v).status.status == ehvalve::Status::out_of_range);
}
