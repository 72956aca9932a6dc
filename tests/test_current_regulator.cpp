#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <numbers>
#include <string>
#include <support/allocation_counter.hpp>

#include <catch2/catch.hpp>

#include <ehvalve/control/current_regulator.hpp>
#include <ehvalve/plant/coil.hpp>

using ehvalve::CoilParams;
using ehvalve::CurrentRegulator;
using ehvalve::CurrentRegulatorParams;
using ehvalve::RegulatedCoil;

namespace {

constexpr double h = 5e-6;           // plant step
constexpr unsigned per_period = 10;  // plant steps per PWM period (20 kHz)
constexpr unsigned per_tick = 20;    // plant steps per position tick (the reference's hold)

template <class S>
CoilParams<S> quiet_coil(double r_scale = 1, double l_scale = 1) {
  CoilParams<S> c{};
  c.sense_noise_a = S(0);
  c.resistance_ohm = static_cast<S>(3.5 * r_scale);
  c.inductance_h = static_cast<S>(20e-3 * l_scale);
  return c;
}

// The coil under the regulator, the reference held per position tick, no spool motion.
template <class S>
struct Loop {
  RegulatedCoil<S> plant;
  Loop(const CoilParams<S>& c, const CurrentRegulatorParams<S>& r, double start_a)
      : plant(c, r, S(35), S(h), per_period, 3) {
    plant.reset(S(start_a));
  }
};

// I/I_ref at f (Hz) for a small sine about `bias_a`: the coil current's fundamental over the
// tick-held reference's (both by a DFT over whole periods after 20 ms of settling).
template <class S>
std::complex<double> response(const CoilParams<S>& c, const CurrentRegulatorParams<S>& r, double f,
                              double bias_a = 1.5, double amplitude_a = 0.05) {
  Loop<S> loop(c, r, bias_a);
  const double w = 2 * std::numbers::pi * f;
  const int settle = static_cast<int>(0.02 / h);
  const int periods = std::max(1, static_cast<int>(std::ceil(0.02 * f)));
  const int span = static_cast<int>(std::lround(periods / f / h));
  std::complex<double> in{}, out{};
  S reference = S(bias_a);
  for (int n = 0; n < settle + span; ++n) {
    if (n % static_cast<int>(per_tick) == 0)
      reference = static_cast<S>(bias_a + amplitude_a * std::sin(w * n * h));
    const double i = static_cast<double>(loop.plant.substep(reference, S(0)));
    if (n >= settle) {
      // The reference is held over step n, the current is its value at the step's end.
      in += (static_cast<double>(reference) - bias_a) * std::polar(1.0, -w * (n + 0.5) * h);
      out += (i - bias_a) * std::polar(1.0, -w * (n + 1) * h);
    }
  }
  return out / in;
}

// The -3 dB frequency by bisection on |I/I_ref| (monotone above its low-frequency plateau).
template <class S>
double bandwidth_hz(const CoilParams<S>& c, const CurrentRegulatorParams<S>& r) {
  double low = 200, high = 5000;
  for (int k = 0; k < 14; ++k) {
    const double mid = std::sqrt(low * high);
    (std::abs(response(c, r, mid)) > std::sqrt(0.5) ? low : high) = mid;
  }
  return std::sqrt(low * high);
}

struct StepFigures {
  double rise_s;     // 10-90 %
  double overshoot;  // peak beyond the final value over the step size
  double peak_slope_a_per_s;
  double settle_error;  // |I - final| at the end over the step size
};

// A reference step from `from_a` to `to_a` at a tick boundary; 30 ms.
template <class S>
StepFigures step_response(const CoilParams<S>& c, const CurrentRegulatorParams<S>& r, double from_a,
                          double to_a, double duration_s = 0.03) {
  Loop<S> loop(c, r, from_a);
  const double size = to_a - from_a;
  double t10 = -1, t90 = -1, peak = 0, slope = 0, last = from_a;
  const int steps = static_cast<int>(duration_s / h);
  for (int n = 0; n < steps; ++n) {
    const double i = static_cast<double>(loop.plant.substep(S(to_a), S(0)));
    const double progress = (i - from_a) / size;
    if (t10 < 0 && progress >= 0.1) t10 = (n + 1) * h;
    if (t90 < 0 && progress >= 0.9) t90 = (n + 1) * h;
    peak = std::max(peak, progress - 1);
    slope = std::max(slope, std::abs(i - last) / h);
    last = i;
  }
  return {t90 - t10, peak, slope, std::abs((last - to_a) / size)};
}

}  // namespace

TEMPLATE_TEST_CASE(
    "the regulator's design cancels the electrical pole and puts -3 dB at the bandwidth",
    "[current_regulator]", float, double) {
  using S = TestType;
  constexpr CurrentRegulatorParams<S> p{};
  constexpr auto d = ehvalve::design_current_regulator(p);
  STATIC_REQUIRE(p.validate().ok());
  STATIC_REQUIRE(d.loop_gain > S(0.15));
  STATIC_REQUIRE(d.loop_gain <
                 S(0.25));  // real closed-loop poles: no overshoot on the nominal coil
  const double a = std::exp(-50e-6 * 3.5 / 20e-3);
  REQUIRE(static_cast<double>(d.pole) == Approx(a).epsilon(1e-6));
  REQUIRE(static_cast<double>(d.proportional_v_per_a) ==
          Approx(static_cast<double>(d.loop_gain) * 3.5 / (1 - a)).epsilon(1e-5));
  // K_p ≈ L̂·ω_c with ω_c = g/T (the continuous PI this discretises).
  REQUIRE(static_cast<double>(d.proportional_v_per_a) ==
          Approx(20e-3 * static_cast<double>(d.loop_gain) / 50e-6).epsilon(0.01));
  // The discrete closed loop k/(z² - α z + g) has |.| = 1/√2 at 1 kHz.
  const std::complex<double> z = std::polar(1.0, 2 * std::numbers::pi * 1000 * 50e-6);
  const double g = static_cast<double>(d.loop_gain),
               alpha = static_cast<double>(d.denominator_linear);
  REQUIRE(std::abs((1 - alpha + g) / (z * z - alpha * z + g)) ==
          Approx(std::sqrt(0.5)).epsilon(1e-5));
  // The PI: the integral gain is g·R̂, so the PI zero sits on the pole a.
  CurrentRegulatorParams<S> pi = p;
  pi.law = ehvalve::CurrentRegulatorLaw::pi;
  const auto dp = ehvalve::design_current_regulator(pi);
  REQUIRE(static_cast<double>(1 - dp.integral_v_per_a / dp.proportional_v_per_a) ==
          Approx(a).epsilon(1e-6));
  const double gp = static_cast<double>(dp.loop_gain);
  REQUIRE(std::abs(gp / (z * z - z + gp)) == Approx(std::sqrt(0.5)).epsilon(1e-5));
}

TEMPLATE_TEST_CASE("the closed current loop on the nominal coil: -3 dB near 1 kHz, a clean step",
                   "[current_regulator]", float, double) {
  using S = TestType;
  const CurrentRegulatorParams<S> r{};
  const double bw = bandwidth_hz(quiet_coil<S>(), r);
  WARN("nominal -3 dB bandwidth " << bw << " Hz");
  REQUIRE(bw > 960);
  REQUIRE(bw < 1030);
  const StepFigures s = step_response(quiet_coil<S>(), r, 1.5, 1.6);
  WARN("nominal 0.1 A step: rise " << s.rise_s * 1e6 << " us, overshoot " << s.overshoot * 100
                                   << " %");
  REQUIRE(s.rise_s > 330e-6);  // 355 us measured (a first order at 1 kHz: 350 us)
  REQUIRE(s.rise_s < 380e-6);
  REQUIRE(s.overshoot < 1e-3);  // real closed-loop poles
  REQUIRE(s.settle_error < 1e-4);
  // The PI law, designed for the same bandwidth: the same -3 dB point, the same clean small step.
  CurrentRegulatorParams<S> pi{};
  pi.law = ehvalve::CurrentRegulatorLaw::pi;
  const double pi_bw = bandwidth_hz(quiet_coil<S>(), pi);
  const StepFigures ps = step_response(quiet_coil<S>(), pi, 1.5, 1.6);
  WARN("PI: -3 dB " << pi_bw << " Hz, rise " << ps.rise_s * 1e6 << " us, overshoot "
                    << ps.overshoot * 100 << " %");
  REQUIRE(pi_bw > 960);
  REQUIRE(pi_bw < 1030);
  REQUIRE(ps.overshoot < 1e-3);
}

TEMPLATE_TEST_CASE(
    "the current loop stays within bounds for R ±25 % and L ±20 % of the design values",
    "[current_regulator]", double) {
  using S = TestType;
  const CurrentRegulatorParams<S> r{};  // the drive keeps the nominal R̂, L̂
  double lowest = 1e9, highest = 0, worst_overshoot = 0, slowest = 0, fastest = 1;
  for (const double rs : {0.75, 1.0, 1.25})
    for (const double ls : {0.8, 1.0, 1.2}) {
      const auto c = quiet_coil<S>(rs, ls);
      const double bw = bandwidth_hz(c, r);
      const StepFigures s = step_response(c, r, 1.5, 1.6);
      WARN("R x" << rs << ", L x" << ls << ": -3 dB " << bw << " Hz, rise " << s.rise_s * 1e6
                 << " us, overshoot " << s.overshoot * 100 << " %, error at 30 ms "
                 << s.settle_error * 100 << " %");
      lowest = std::min(lowest, bw);
      highest = std::max(highest, bw);
      worst_overshoot = std::max(worst_overshoot, s.overshoot);
      slowest = std::max(slowest, s.rise_s);
      fastest = std::min(fastest, s.rise_s);
      REQUIRE(s.settle_error < 1e-3);
    }
  REQUIRE(lowest > 760);             // L +20 %: the loop gain K_p/L falls by 1/1.2
  REQUIRE(highest < 1500);           // L -20 %
  REQUIRE(worst_overshoot < 0.035);  // 2.9 % measured at R -25 %, L +20 %
  REQUIRE(slowest < 470e-6);
  REQUIRE(fastest > 240e-6);
}

TEMPLATE_TEST_CASE("the integrator does not wind up while the voltage is clamped",
                   "[current_regulator]", float, double) {
  using S = TestType;
  // 10 V supply on the nominal coil: 3 A needs 10.5 V, so the loop is clamped for 20 ms.
  auto c = quiet_coil<S>();
  c.supply_v = S(10);
  for (const auto law :
       {ehvalve::CurrentRegulatorLaw::embedded_model, ehvalve::CurrentRegulatorLaw::pi}) {
    CurrentRegulatorParams<S> r{};
    r.supply_v = S(10);
    r.law = law;
    Loop<S> loop(c, r, 1.0);
    bool held_while_clamped = true;
    const auto state = [](const CurrentRegulator<S>& g) {
      return g.integrator_v() + g.disturbance_v();
    };
    S integral = state(loop.plant.regulator());
    int clamped = 0;
    for (int n = 0; n < static_cast<int>(0.02 / h); ++n) {
      loop.plant.substep(S(3), S(0));
      const auto& reg = loop.plant.regulator();
      // Once the bridge has applied the clamp for a period (the model then sees it), nothing winds.
      if (reg.saturated() && n > 40)
        held_while_clamped = held_while_clamped && std::abs(state(reg) - integral) <= S(1e-4);
      integral = state(reg);
      clamped += reg.saturated() ? 1 : 0;
    }
    REQUIRE(clamped > 0.9 * 0.02 / h);
    REQUIRE(held_while_clamped);
    // The state stays what holding the coil needs: 0 V of model error, or R·I for the PI.
    if (law == ehvalve::CurrentRegulatorLaw::embedded_model)
      REQUIRE(std::abs(integral) < S(0.05));
    else
      REQUIRE(std::abs(integral - S(3.5)) < S(0.1));
    // Back to a reachable 2 A from (10 V)/R ≈ 2.86 A: no overshoot blow-up after the long clamp.
    double undershoot = 0, final_error = 0;
    for (int n = 0; n < static_cast<int>(0.02 / h); ++n) {
      const double i = static_cast<double>(loop.plant.substep(S(2), S(0)));
      undershoot = std::max(undershoot, 2 - i);
      final_error = std::abs(i - 2);
    }
    WARN((law == ehvalve::CurrentRegulatorLaw::pi ? "pi" : "embedded model")
         << ": after 20 ms clamped, undershoot of 2 A " << undershoot * 1e3 << " mA");
    REQUIRE(final_error < 2e-3);
    // The PI's held integrator carries R·1 A, not R·2 A: it re-learns at the electrical pole's
    // pace.
    REQUIRE(undershoot < (law == ehvalve::CurrentRegulatorLaw::pi ? 0.05 : 1e-3));
  }
}

TEMPLATE_TEST_CASE(
    "the embedded model recovers from a clamp and from model error better than the PI",
    "[current_regulator]", double) {
  using S = TestType;
  // A 0.6 A step at 24 V saturates for ~0.8 ms; the PI's integrator must then re-learn R·ΔI at
  // the electrical pole's pace (L/R = 5.7 ms); the embedded model's d̂ never moved.
  CurrentRegulatorParams<S> em{}, pi{};
  pi.law = ehvalve::CurrentRegulatorLaw::pi;
  for (const double rs : {1.0, 1.25, 0.75}) {
    const auto c = quiet_coil<S>(rs);
    const StepFigures model = step_response(c, em, 1.5, 2.1, 0.004);
    const StepFigures plain = step_response(c, pi, 1.5, 2.1, 0.004);
    WARN("R x" << rs << " 0.6 A step, error at 4 ms: embedded model " << model.settle_error * 100
               << " %, PI " << plain.settle_error * 100 << " %; overshoot " << model.overshoot * 100
               << " % / " << plain.overshoot * 100 << " %; peak dI/dt " << model.peak_slope_a_per_s
               << " A/s");
    REQUIRE(model.settle_error < 0.5 * plain.settle_error);
    REQUIRE(model.overshoot < 0.03);
    // The bridge's limit: (24 V - R·I)/L.
    REQUIRE(model.peak_slope_a_per_s < (24 - 3.5 * rs * 1.5) / 20e-3 * 1.001);
    REQUIRE(model.peak_slope_a_per_s > 0.95 * (24 - 3.5 * rs * 2.1) / 20e-3);
  }
}

TEMPLATE_TEST_CASE("the sense noise reaches the coil current by less than its own RMS",
                   "[current_regulator]", double) {
  using S = TestType;
  for (const auto law :
       {ehvalve::CurrentRegulatorLaw::embedded_model, ehvalve::CurrentRegulatorLaw::pi}) {
    CurrentRegulatorParams<S> r{};
    r.law = law;
    RegulatedCoil<S> plant(CoilParams<S>{}, r, S(35), S(h), per_period,
                           17);  // 1 mA RMS sense noise
    plant.reset(S(1.5));
    double sum = 0, sum2 = 0, volts2 = 0;
    int count = 0;
    for (int n = 0; n < static_cast<int>(0.2 / h); ++n) {
      const double i = static_cast<double>(plant.substep(S(1.5), S(0)));
      if (n < static_cast<int>(0.02 / h)) continue;
      sum += i;
      sum2 += i * i;
      volts2 += std::pow(static_cast<double>(plant.voltage_v()) - 5.25, 2);
      ++count;
    }
    const double mean = sum / count, rms = std::sqrt(sum2 / count - mean * mean);
    WARN((law == ehvalve::CurrentRegulatorLaw::pi ? "pi" : "embedded model")
         << ": coil current noise " << rms * 1e3 << " mA RMS, voltage noise "
         << std::sqrt(volts2 / count) << " V RMS");
    REQUIRE(std::abs(mean - 1.5) < 2e-4);
    REQUIRE(rms < 1e-3);
  }
}

TEMPLATE_TEST_CASE(
    "back-EMF feedforward with a velocity estimate cancels the spool's motion voltage",
    "[current_regulator]", double) {
  using S = TestType;
  // The coil moving at 0.1 m/s peak, 50 Hz (±3.5 V of back-EMF); the velocity estimate is exact.
  const auto rms_error = [](ehvalve::CurrentRegulatorLaw law, double phi_hat) {
    CurrentRegulatorParams<S> r{};
    r.law = law;
    r.back_emf_v_per_m_per_s = S(phi_hat);
    ehvalve::Coil<S> coil(quiet_coil<S>(), S(35), S(h), 1);
    CurrentRegulator<S> reg(r);
    coil.reset(S(1.5));
    reg.reset(S(1.5));
    S applied = S(5.25), pending = S(5.25);
    double sum2 = 0;
    int count = 0;
    for (int n = 0; n < static_cast<int>(0.1 / h); ++n) {
      const double v = 0.1 * std::sin(2 * std::numbers::pi * 50 * n * h);
      if (n % static_cast<int>(per_period) == 0) {
        applied = pending;
        pending = reg.step(S(1.5), coil.current_a(), S(v));
      }
      const double i = static_cast<double>(coil.step(applied, S(v)));
      if (n > static_cast<int>(0.02 / h)) {
        sum2 += (i - 1.5) * (i - 1.5);
        ++count;
      }
    }
    return std::sqrt(sum2 / count);
  };
  using Law = ehvalve::CurrentRegulatorLaw;
  const double em = rms_error(Law::embedded_model, 0), em_ff = rms_error(Law::embedded_model, 35);
  const double pi = rms_error(Law::pi, 0), pi_ff = rms_error(Law::pi, 35);
  WARN("current error RMS under ±3.5 V of 50 Hz back-EMF: embedded model "
       << em * 1e3 << " mA, with feedforward " << em_ff * 1e3 << " mA; PI " << pi * 1e3
       << " mA, with feedforward " << pi_ff * 1e3 << " mA");
  REQUIRE(em < 0.4 * pi);      // d̂ at 200 Hz rejects most of it without any velocity
  REQUIRE(em_ff < 0.25 * em);  // an exact velocity estimate removes most of the rest
  REQUIRE(pi_ff < 0.25 * pi);
  // A wrong φ̂ (+20 %) is still better than none.
  REQUIRE(rms_error(Law::embedded_model, 42) < em);
}

TEMPLATE_TEST_CASE("the regulator resets to a steady state and holds it", "[current_regulator]",
                   float, double) {
  using S = TestType;
  CurrentRegulator<S> reg{};
  REQUIRE(reg.validation().ok());
  reg.reset(S(1.5), S(6));
  REQUIRE(reg.voltage_v() == Approx(S(6)));
  for (int n = 0; n < 100; ++n) REQUIRE(reg.step(S(1.5), S(1.5)) == Approx(S(6)).epsilon(1e-6));
  REQUIRE_FALSE(reg.saturated());
  reg.reset(S(2));  // the nominal coil: R̂·I
  REQUIRE(reg.step(S(2), S(2)) == Approx(S(7)).epsilon(1e-6));
  reg.reset();
  REQUIRE(reg.integrator_v() == Approx(S(0)).margin(1e-12));
  REQUIRE(reg.voltage_v() == Approx(S(0)).margin(1e-12));
  // Settled at 0.9 A on the nominal coil, a 1 A reference: the first output is R̂·I_ref + K_p·e.
  const auto& d = reg.design();
  reg.reset(S(0.9));
  REQUIRE(reg.step(S(1), S(0.9)) ==
          Approx(d.feedforward_ohm + d.proportional_v_per_a * S(0.1)).epsilon(1e-5));
}

TEMPLATE_TEST_CASE("the regulator's output is bounded and bad input never enters its state",
                   "[current_regulator]", float, double) {
  using S = TestType;
  const S nan = std::numeric_limits<S>::quiet_NaN(), inf = std::numeric_limits<S>::infinity();
  CurrentRegulator<S> reg{};
  reg.reset(S(1.5));
  std::size_t allocations = ehvalve::test::allocations_during([&] {
    for (const S ref : {nan, inf, -inf, S(1e30), S(-5), S(1.5)})
      for (const S meas : {nan, inf, -inf, S(1e30), S(-5), S(1.5)})
        for (const S v : {nan, S(1e30), S(0)}) {
          const S u = reg.step(ref, meas, v);
          REQUIRE(u >= S(-24));
          REQUIRE(u <= S(24));
          REQUIRE(ehvalve::is_finite(reg.integrator_v()));
        }
  });
  REQUIRE(allocations == 0);
  // Freewheeling only: the output never goes below 0 V.
  CurrentRegulatorParams<S> slow{};
  slow.fast_decay = false;
  CurrentRegulator<S> freewheel(slow);
  freewheel.reset(S(2));
  REQUIRE(freewheel.step(S(0), S(2)) == Approx(S(0)).margin(1e-12));
  REQUIRE(freewheel.saturated());
}

TEMPLATE_TEST_CASE("regulator parameters name the first bad field", "[current_regulator]", float,
                   double) {
  using S = TestType;
  const auto field = [](const CurrentRegulatorParams<S>& p) {
    return std::string(p.validate().field);
  };
  CurrentRegulatorParams<S> p{};
  p.bandwidth_hz = S(3000);  // above f_PWM/10
  REQUIRE(field(p) == "bandwidth_hz");
  p = {};
  p.inductance_h = S(0);
  REQUIRE(field(p) == "inductance_h");
  p = {};
  p.resistance_ohm = std::numeric_limits<S>::quiet_NaN();
  REQUIRE(p.validate().status == ehvalve::Status::not_finite);
  REQUIRE(field(p) == "resistance_ohm");
  p = {};
  p.disturbance_bandwidth_hz = S(2000);
  REQUIRE(field(p) == "disturbance_bandwidth_hz");
  p = {};
  p.supply_v = S(-1);
  REQUIRE(field(p) == "supply_v");
  // An invalid set runs the defaults (a defined, bounded answer) and says so.
  const CurrentRegulator<S> reg(p);
  REQUIRE(reg.validation().status == ehvalve::Status::out_of_range);
  REQUIRE(reg.params().supply_v == Approx(S(24)));
}

TEMPLATE_TEST_CASE(
    "the inner loop's small-signal model is a lag and a delay near 1/omega_c and 1.4 T",
    "[current_regulator]", float, double) {
  using S = TestType;
  constexpr auto m = ehvalve::inner_loop_model(CurrentRegulatorParams<S>{});
  STATIC_REQUIRE(m.time_constant_s > S(130e-6));
  STATIC_REQUIRE(m.time_constant_s < S(175e-6));
  STATIC_REQUIRE(m.delay_s > S(50e-6));
  STATIC_REQUIRE(m.delay_s < S(90e-6));
  // Against the simulated coil under the regulator, 10 Hz - 1 kHz.
  double worst_gain = 0, worst_phase = 0;
  for (const double f : {10.0, 30.0, 100.0, 300.0, 600.0, 1000.0}) {
    const std::complex<double> measured = response(quiet_coil<S>(), CurrentRegulatorParams<S>{}, f);
    const double w = 2 * std::numbers::pi * f;
    const std::complex<double> model =
        std::polar(1.0, -w * static_cast<double>(m.delay_s)) /
        std::complex<double>(1.0, w * static_cast<double>(m.time_constant_s));
    worst_gain =
        std::max(worst_gain, std::abs(20 * std::log10(std::abs(measured) / std::abs(model))));
    worst_phase =
        std::max(worst_phase, std::abs(std::arg(measured / model)) * 180 / std::numbers::pi);
  }
  WARN("model tau_c " << static_cast<double>(m.time_constant_s) * 1e6 << " us, delay "
                      << static_cast<double>(m.delay_s) * 1e6 << " us; worst gain error "
                      << worst_gain << " dB, phase " << worst_phase << " deg");
  REQUIRE(worst_gain < 0.2);
  REQUIRE(worst_phase < 1.0);
}

// A drive that believes its supply higher than the coil's (60 V against 24 V) commands voltages
// the bridge cannot apply: the voltage reported is the bridge's, within the coil's supply, and
// counts as saturated whenever the command is beyond it.
TEMPLATE_TEST_CASE("the coil's voltage is reported within its own supply, not the drive's",
                   "[current_regulator]", float, double) {
  using S = TestType;
  CurrentRegulatorParams<S> r{};
  r.supply_v = S(60);
  RegulatedCoil<S> plant(quiet_coil<S>(), r, S(35), S(h), per_period, 3);
  plant.reset(S(0.5));
  int beyond = 0, saturated = 0;
  for (int n = 0; n < static_cast<int>(5e-3 / h); ++n) {
    (void)plant.substep(S(2.5), S(0));  // a 2 A step: the command stays far beyond 24 V at first
    CHECK(std::abs(static_cast<double>(plant.voltage_v())) <= 24.0);
    if (plant.voltage_v() >= S(24)) ++beyond;
    if (plant.voltage_saturated()) ++saturated;
  }
  CHECK(beyond > 10 * static_cast<int>(per_period));  // the step held the bridge at 24 V
  CHECK(saturated == beyond);
}
