// Ten minutes of simulated time in float (6·10⁶ ticks) with the plant's noise, the digital
// controller under the supervisor (docs/SUPERVISION.md): no NaN, the states bounded, and the
// residual statistics of the first and the last minute equal within their sampling spread. Tagged
// [long].
#include <array>
#include <cmath>
#include <cstddef>
#include <numbers>

#include <catch2/catch.hpp>

#include <ehvalve/control/supervisor.hpp>
#include <ehvalve/design/gain_design.hpp>
#include <ehvalve/plant/valve.hpp>
#include <ehvalve/sim/closed_loop.hpp>

using namespace ehvalve;

namespace {
using S = float;
constexpr std::size_t ticks_per_minute = 600000;
constexpr std::size_t minutes = 10;
constexpr std::size_t period_ticks = 1000;  // 10 Hz
constexpr std::size_t delay_ticks = 15;     // the default design's delay (deviation_monitor.hpp)

// A 30 % sine at 10 Hz whose phase comes from the tick index, not from the float time: t = k·T in
// float is only good to ~0.4 tick at 600 s, so the index is recovered by rounding.
struct TickSine {
  double amplitude_m;
  S operator()(S t_s) const {
    const auto k = static_cast<std::size_t>(std::lround(static_cast<double>(t_s) / 1e-4));
    const double phase =
        2 * std::numbers::pi * static_cast<double>(k % period_ticks) / double(period_ticks);
    return static_cast<S>(amplitude_m * std::sin(phase));
  }
};

// Per minute: mean and RMS of the residual x(k) - r(k - 15) (double sums), and the extremes.
struct Statistics {
  std::array<double, minutes> sum{}, sum2{};
  std::array<std::size_t, minutes> count{};
  std::array<S, delay_ticks + 1> past{};
  std::size_t k = 0;
  bool finite = true;
  S x_min = S(1), x_max = S(-1), i_min = S(10), i_max = S(-10);

  void record(const TickSample<S>& s) {
    finite = finite && is_finite(s.x_m) && is_finite(s.y_m) && is_finite(s.i_ref_a) &&
             is_finite(s.v_m_per_s);
    x_min = std::min(x_min, s.x_m);
    x_max = std::max(x_max, s.x_m);
    i_min = std::min(i_min, s.i_ref_a);
    i_max = std::max(i_max, s.i_ref_a);
    const S delayed = past[(k + 1) % past.size()];  // r(k - 15): the ring holds the last 16
    past[k % past.size()] = s.r_m;
    const std::size_t minute = k / ticks_per_minute;
    if (k % ticks_per_minute >= 1000 &&
        k > delay_ticks) {  // skip the first 0.1 s of each minute's start
      const double e = double(s.x_m) - double(delayed);
      sum[minute] += e;
      sum2[minute] += e * e;
      count[minute] += 1;
    }
    ++k;
  }
  [[nodiscard]] double mean(std::size_t m) const { return sum[m] / double(count[m]); }
  [[nodiscard]] double rms(std::size_t m) const { return std::sqrt(sum2[m] / double(count[m])); }
};
}  // namespace

TEST_CASE(
    "ten minutes in float with noise: finite, bounded, the residual unchanged from the first to "
    "the last minute",
    "[long]") {
  const ValveParams<S> valve;
  ValvePlant<S> plant(valve, 2024);
  plant.reset_at(S(0));
  Supervisor<S> supervisor(SupervisorParams<S>{}, make_digital_controller_params(valve));
  const TickSine reference{0.3 * double(valve.spool.max_position_m)};
  ClosedLoop<S, ValvePlant<S>, Supervisor<S>> loop(plant, supervisor, reference);
  Statistics stats;
  for (std::size_t m = 0; m < minutes; ++m) {
    loop.run(reference, ticks_per_minute, stats);
    REQUIRE(supervisor.state() == DeviceState::active);  // no fault, no coasting left over
    REQUIRE(is_finite(supervisor.controller().law().integral_m()));
  }
  REQUIRE(stats.finite);
  REQUIRE(stats.x_min >= valve.spool.min_position_m);
  REQUIRE(stats.x_max <= valve.spool.max_position_m);
  REQUIRE(stats.i_min >= S(0));
  REQUIRE(stats.i_max <= valve.current.max_current_a);
  // The same process at minute 1 and minute 10: the RMS within 2 % (its spread over a minute of
  // noise and 600 periods is well below 1 %) and the mean within 0.2 µm (the integral's bias).
  const double rms_first = stats.rms(0), rms_last = stats.rms(minutes - 1);
  INFO("RMS first " << rms_first * 1e6 << " um, last " << rms_last * 1e6 << " um; mean first "
                    << stats.mean(0) * 1e6 << " um, last " << stats.mean(minutes - 1) * 1e6
                    << " um");
  WARN("residual x(k) - r(k - 15): RMS first " << rms_first * 1e6 << " um, last " << rms_last * 1e6
                                               << " um");
  REQUIRE(std::abs(rms_last - rms_first) <= 0.02 * rms_first);
  REQUIRE(std::abs(stats.mean(minutes - 1) - stats.mean(0)) <= 0.2e-6);
  for (std::size_t m = 0; m < minutes; ++m)
    REQUIRE(std::abs(stats.rms(m) - rms_first) <= 0.02 * rms_first);
}
