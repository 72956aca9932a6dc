// The design's controller parameters from a valve (design/controller_params.hpp): the dither, its
// force and velocity ripple and the friction feedforward's smoothing velocity under it,
// cross-checked against a time-domain run of the plant's own blocks; the drive's current range.
#include <cmath>
#include <numbers>

#include <catch2/catch.hpp>

#include <ehvalve/design/gain_design.hpp>
#include <ehvalve/plant/first_order_lag.hpp>
#include <ehvalve/plant/play_operator.hpp>

using ehvalve::ValveParams;

namespace {

// The spool's force and velocity under a coil current a·tri(t) at f: the plant's play and lag,
// then m ẍ = φ·f - K·x - β·ẋ at 1 µs (semi-implicit Euler), the fundamentals fitted over 100
// periods after 0.2 s (whole periods of the spring's 50 Hz too, so its transient does not leak).
struct Ripple {
  double force_n, velocity_m_per_s;
};
Ripple simulated_ripple(const ValveParams<double>& valve, double coil_amplitude_a,
                        double frequency_hz) {
  const auto lin = ehvalve::linearise(valve, ehvalve::FlowRegion::inside_lap);
  const double dt = 1e-6, period = 1 / frequency_hz;
  ehvalve::PlayOperator<double> play(valve.hysteresis.dead_band_width_a, 0.0);
  ehvalve::FirstOrderLag<double> lag(lin.lag_time_constant_s, dt);
  double x = 0, v = 0, c = 0, s = 0, fc = 0, fs = 0;
  const long settle = std::lround(0.2 / dt), n = std::lround(100 * period / dt);
  for (long k = 0; k < settle + n; ++k) {
    const double t = static_cast<double>(k) * dt;
    const double phase = std::fmod(t / period + 0.25, 1.0);  // 0 at the top of the triangle
    const double i =
        phase < 0.5 ? coil_amplitude_a * (1 - 4 * phase) : coil_amplitude_a * (4 * phase - 3);
    const double force = lin.force_per_current_n_per_a * lag.step(play.step(i));
    v += dt * (force - lin.stiffness_n_per_m * x - lin.damping_n_s_per_m * v) / lin.mass_kg;
    x += dt * v;
    if (k >= settle) {
      const double angle = 2 * std::numbers::pi * frequency_hz * t;
      c += v * std::cos(angle);
      s += v * std::sin(angle);
      fc += force * std::cos(angle);
      fs += force * std::sin(angle);
    }
  }
  const double scale = 2 / static_cast<double>(n);
  return {scale * std::hypot(fc, fs), scale * std::hypot(c, s)};
}

}  // namespace

TEST_CASE(
    "the dither's force and velocity ripple agree with a time-domain run of the play, lag and "
    "spool",
    "[controller_params]") {
  ValveParams<double> valve{};
  for (const auto loop : {ehvalve::InnerLoop::regulated_coil, ehvalve::InnerLoop::ideal}) {
    valve.inner_loop = loop;
    const auto d = ehvalve::default_dither(valve);
    const double f = d.frequency_hz(valve.tick_s);
    const double coil_a = d.amplitude_a * ehvalve::inner_loop_gain(valve, f);
    // The dither reaches the coil at 1.75·w/2 whichever the loop.
    REQUIRE(coil_a == Approx(1.75 * 0.5 * valve.hysteresis.dead_band_width_a).epsilon(1e-12));
    const double ripple = ehvalve::dither_velocity_ripple_m_per_s(valve, d);
    const double force = ehvalve::dither_force_ripple_n(valve, d);
    const Ripple simulated = simulated_ripple(valve, coil_a, f);
    INFO("ripple " << ripple << " m/s, simulated " << simulated.velocity_m_per_s << " m/s; force "
                   << force << " N, simulated " << simulated.force_n << " N");
    CHECK(ripple == Approx(simulated.velocity_m_per_s).epsilon(1e-3));
    CHECK(ripple == Approx(3.10e-3).epsilon(0.01));  // the nominal valve's, docs/MODEL.md §4.3
    CHECK(force == Approx(simulated.force_n).epsilon(1e-3));
    // It breaks the nominal spool loose: 0.964 N against a breakaway force of 0.8 N (the tools
    // warn of a valve where it does not, docs/MODEL.md §9).
    CHECK(force == Approx(0.964).epsilon(2e-3));
    CHECK(force > valve.friction.stiction_n);
  }
  // A wider dither moves the play further; one inside the dead band does not move it at all.
  auto d = ehvalve::default_dither(valve);
  const double nominal = ehvalve::dither_velocity_ripple_m_per_s(valve, d);
  d.amplitude_a *= 1.2;
  CHECK(ehvalve::dither_velocity_ripple_m_per_s(valve, d) > 1.3 * nominal);
  d.amplitude_a = 0.5 * valve.hysteresis.dead_band_width_a;
  CHECK_FALSE(ehvalve::dither_velocity_ripple_m_per_s(valve, d) > 0.0);
  CHECK_FALSE(ehvalve::dither_velocity_ripple_m_per_s(valve, d) < 0.0);
}

TEMPLATE_TEST_CASE("the default design smooths its friction feedforward over the dither's ripple",
                   "[controller_params]", float, double) {
  using S = TestType;
  const ValveParams<S> valve{};
  const auto p = ehvalve::make_digital_controller_params(valve);
  const S ripple = ehvalve::dither_velocity_ripple_m_per_s(valve, p.law.dead_band.dither);
  CHECK(double(p.law.friction.velocity_scale_m_per_s) ==
        Approx(0.6 * double(ripple)).epsilon(1e-6));
  // float and double designs agree, the dither's force as well.
  const ValveParams<double> valve_d{};
  CHECK(double(ehvalve::dither_force_ripple_n(valve, p.law.dead_band.dither)) ==
        Approx(ehvalve::dither_force_ripple_n(valve_d, ehvalve::default_dither(valve_d)))
            .epsilon(1e-5));
  CHECK(double(ripple) ==
        Approx(ehvalve::dither_velocity_ripple_m_per_s(valve_d, ehvalve::default_dither(valve_d)))
            .epsilon(1e-5));
  // Without a dead band there is no dither to smooth over: the block's own default stays.
  ValveParams<S> no_dead_band{};
  no_dead_band.hysteresis.dead_band_width_a = S(0);
  const auto q = ehvalve::make_digital_controller_params(no_dead_band);
  const S block_default = ehvalve::FrictionCompensationParams<S>{}.velocity_scale_m_per_s;
  CHECK_FALSE(q.law.friction.velocity_scale_m_per_s > block_default);
  CHECK_FALSE(q.law.friction.velocity_scale_m_per_s < block_default);
}

TEMPLATE_TEST_CASE("the law's current limit is the drive's: the regulator's and the current loop's",
                   "[controller_params]", float, double) {
  using S = TestType;
  ValveParams<S> valve{};
  CHECK(double(ehvalve::make_digital_controller_params(valve).law.max_current_a) ==
        Approx(3.0).epsilon(1e-7));
  valve.regulator.max_current_a = S(2);
  CHECK(double(ehvalve::make_digital_controller_params(valve).law.max_current_a) ==
        Approx(2.0).epsilon(1e-7));
  valve.regulator.max_current_a = S(3);
  valve.current.max_current_a = S(2.5);
  CHECK(double(ehvalve::make_digital_controller_params(valve).law.max_current_a) ==
        Approx(2.5).epsilon(1e-7));
  // The ideal inner loop has no regulator: its limit does not apply.
  valve.inner_loop = ehvalve::InnerLoop::ideal;
  valve.regulator.max_current_a = S(2);
  CHECK(double(valve.drive_max_current_a()) == Approx(2.5).epsilon(1e-7));
}
