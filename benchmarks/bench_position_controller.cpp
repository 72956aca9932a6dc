// The EMC digital position controller (docs/MODEL.md §4.4): each block's tick and the whole
// controller tick in float and double, beside a flat hand-written version of the whole tick (same
// arithmetic, no blocks, no templates on the order), so the cost of the composition reads as a
// ratio.
#include <array>
#include <cmath>
#include <cstddef>

#include <benchmark/benchmark.h>

#include <ehvalve/control/position_controller.hpp>
#include <ehvalve/design/gain_design.hpp>

namespace {

// Reference (m) and sensor voltage (V) records the compiler cannot fold: a 70 % triangle-like
// sweep and its measurement with a dither.
template <class S>
struct Inputs {
  std::array<S, 1024> r{}, v{};
  Inputs() {
    for (std::size_t i = 0; i < r.size(); ++i) {
      r[i] = S(0.8e-3) * std::sin(S(0.00613) * S(i));
      v[i] = S(5e-3) + S(3300) * (r[i] * S(0.98) + S(1e-6) * S(i % 7));
    }
  }
};

template <class S>
ehvalve::DigitalControllerParams<S> design() {
  return ehvalve::make_digital_controller_params(ehvalve::ValveParams<S>{});
}

// The whole tick written out by hand with the same arithmetic as PositionController.
template <class S>
struct FlatController {
  // input stage, predictor, reference filter, law, dead band, friction, flow force
  S inv_ks, b0;
  S beta, l_a, l_d, m_a, m_d;
  S f00, f01, f10, f11, fb0, fb1, w2, zw, inv_t, max_step, rgain;
  S i0, imax, bkr, bkrv, bkra, bkrj, dticks, half_dticks2, bki, bkv, bka, t, t2, t3;
  S kp_outer, kp_step, kp_inv_knee;
  bool kp_linear;
  S db_quarter, db_inv_half_transition, db_smoothing, db_half_play;
  S fc, fc_hump, fc_rate_gain, fc_acceleration_gain, fc_stribeck_ratio;
  S fq, fq_lap, fq_travel;
  // states
  S x = 0, vv = 0, d = 0, q = 0, next = 0;
  S rp = 0, rr = 0, ra = 0, rprev = 0, rlast = 0, rslewed = 0;
  S integral = 0, filtered = 0, play = 0;

  explicit FlatController(const ehvalve::DigitalControllerParams<S>& p) {
    inv_ks = S(1) / p.input.sensor_gain_v_per_m;
    b0 = p.input.sensor_bias_v;
    beta = p.predictor.beta;
    l_a = p.predictor.l_a;
    l_d = p.predictor.l_d[0];
    m_a = p.predictor.m_a;
    m_d = p.predictor.m_d[0];
    const S h = S(0.5) * p.tick_s, w = p.reference.angular_frequency_rad_per_s();
    zw = S(2) * p.reference.damping_ratio * w;
    const S det = S(1) + h * zw + h * h * w * w;
    f00 = (S(1) + h * zw - h * h * w * w) / det;
    f01 = S(2) * h / det;
    f10 = -S(2) * h * w * w / det;
    f11 = (S(1) - h * zw - h * h * w * w) / det;
    fb0 = h * h * w * w / det;
    fb1 = h * w * w / det;
    w2 = w * w;
    inv_t = S(1) / p.tick_s;
    max_step = p.reference.max_rate_m_per_s * p.tick_s;
    rgain = p.tick_s / (p.reference.input_time_constant_s + p.tick_s);
    const auto& l = p.law;
    // The block's folding: gains times b, K_dp in metres to amperes, powers of T and 1/v_s once.
    const S b = l.length_to_current_a_per_m, ks = p.input.sensor_gain_v_per_m;
    i0 = l.bias_current_a;
    imax = l.max_current_a;
    bkr = b * l.feedforward;
    bkrv = b * l.reference_rate;
    bkra = b * l.reference_acceleration;
    bkrj = b * l.reference_jerk;
    dticks = l.error_delay_s / p.tick_s;
    half_dticks2 = S(0.5) * dticks * dticks;
    bki = b * l.integral;
    bkv = b * l.rate;
    bka = b * l.acceleration;
    t = p.tick_s;
    t2 = t * t;
    t3 = t2 * t;
    const auto kp =
        ehvalve::DitherCompensation<S>::proportional_gain(l.dead_band, l.proportional, b, ks);
    kp_outer = b * kp.outer_slope;
    kp_step = (b * kp.inner_slope - kp_outer) * (kp.knee_v / ks);
    kp_inv_knee = S(1) / (kp.knee_v / ks);
    kp_linear = !(kp.inner_slope > kp.outer_slope || kp.inner_slope < kp.outer_slope);
    db_quarter = S(0.25) * l.dead_band.dead_band_width_a;
    // The play inverse's arithmetic (heavier than the default's dither), at its default width.
    const S transition_width_a = typename ehvalve::PlayInverse<S>::Params{}.transition_width_a;
    db_inv_half_transition = S(2) / transition_width_a;
    db_smoothing = S(1);
    db_half_play = S(0.5) * transition_width_a;
    fc = l.friction.current_a;
    fc_rate_gain = S(1) / (t * l.friction.velocity_scale_m_per_s);
    fc_acceleration_gain = l.friction.lead_s / (t * t * l.friction.velocity_scale_m_per_s);
    fc_hump = l.friction.breakaway_current_a > fc ? l.friction.breakaway_current_a - fc : S(0);
    fc_stribeck_ratio = l.friction.velocity_scale_m_per_s / l.friction.stribeck_velocity_m_per_s;
    fq = l.flow_force.current_per_position_a_per_m;
    fq_lap = l.flow_force.lap_m;
    fq_travel = l.flow_force.max_opening_m - fq_lap;
  }

  static S sat(S u) {
    const S u2 = u * u;
    if (u2 >= S(9)) return u > S(0) ? S(1) : S(-1);
    return u * (S(27) + u2) / (S(27) + S(9) * u2);
  }

  S friction(S w) const {
    const S u = fc_stribeck_ratio * w;
    const S base = S(1) - S(0.125) * u * u;
    if (!(base > S(0))) return sat(w) * fc;
    const S b2 = base * base, b4 = b2 * b2;
    return sat(w) * (fc + fc_hump * (b4 * b4));
  }

  S step(S reference, S volts) {
    // reference filter
    if (ehvalve::is_finite(reference)) rlast = reference;
    S rin = rlast;
    const S change = rin - rslewed;
    if (change > max_step)
      rin = rslewed + max_step;
    else if (change < -max_step)
      rin = rslewed - max_step;
    rslewed = rin;
    rin = rprev + rgain * (rin - rprev);
    const S drive = rprev + rin;
    const S np = f00 * rp + f01 * rr + fb0 * drive;
    rr = f10 * rp + f11 * rr + fb1 * drive;
    rp = np;
    rprev = rin;
    const S acc = w2 * (rin - rp) - zw * rr;
    const S jerk = (acc - ra) * inv_t;
    ra = acc;
    // input stage and predictor
    S y = (volts - b0) * inv_ks;
    if (!ehvalve::is_finite(y)) y = next;
    const S e = y - x;
    const S a = d + l_a * e + m_a * q;
    const S xh = x, vh = vv;
    x += vv;
    vv += a;
    d += l_d * e + m_d * q;
    q = (S(1) - beta) * q + e;
    next = xh + vh;
    // law
    const S r1 = rr * t, r2 = acc * t2, r3 = jerk * t3;
    const S error = rp - dticks * r1 + half_dticks2 * r2 - xh;
    const S kp =
        kp_linear ? kp_outer * error : kp_outer * error + kp_step * sat(error * kp_inv_knee);
    const S mag = rp < S(0) ? -rp : rp;
    S open = mag - fq_lap;
    S iq = S(0);
    if (open > S(0)) {
      if (open > fq_travel) open = fq_travel;
      iq = rp < S(0) ? -fq * open : fq * open;
    }
    const S u = i0 + bkr * rp + bkrv * r1 + bkra * r2 + bkrj * r3 + bki * integral + kp - bkv * vh -
                bka * a + friction(fc_rate_gain * r1 + fc_acceleration_gain * r2) + iq;
    // play inverse
    filtered += db_smoothing * (u - filtered);
    play = std::min(filtered + db_half_play, std::max(filtered - db_half_play, play));
    const S xi = (filtered - play) * db_inv_half_transition;
    const S demand = u + db_quarter * xi * (S(3) - xi * xi);
    const bool high = demand > imax && error > S(0);
    const bool low = demand < S(0) && error < S(0);
    if (ehvalve::is_finite(error) && !high && !low) integral += error;
    return ehvalve::clamp_or_low(demand, S(0), imax);
  }
};

template <class S>
void BM_PositionControllerTick(benchmark::State& state) {
  const Inputs<S> in;
  ehvalve::DigitalController<S> c(design<S>());
  c.reset_bumpless(S(0), in.v[0], S(1.5));
  std::size_t i = 0;
  for (auto _ : state) {
    const S out = c.step(in.r[i & 1023], in.v[i & 1023]);
    ++i;
    benchmark::DoNotOptimize(out);
  }
  state.SetItemsProcessed(state.iterations());
}

template <class S>
void BM_PositionControllerFlatReference(benchmark::State& state) {
  const Inputs<S> in;
  FlatController<S> c(design<S>());
  std::size_t i = 0;
  for (auto _ : state) {
    const S out = c.step(in.r[i & 1023], in.v[i & 1023]);
    ++i;
    benchmark::DoNotOptimize(out);
  }
  state.SetItemsProcessed(state.iterations());
}

template <class S>
void BM_Pidd2LawTick(benchmark::State& state) {
  const Inputs<S> in;
  const auto& p = design<S>();
  typename ehvalve::DigitalController<S>::Law law(p.law, p.tick_s, p.input.sensor_gain_v_per_m);
  std::size_t i = 0;
  for (auto _ : state) {
    const S r = in.r[i & 1023];
    const S out = law.step({r, S(1e-6), S(1e-9), S(0), r * S(0.98), S(1e-6), S(1e-9)});
    ++i;
    benchmark::DoNotOptimize(out);
  }
  state.SetItemsProcessed(state.iterations());
}

template <class S>
void BM_ReferenceFilterTick(benchmark::State& state) {
  const Inputs<S> in;
  ehvalve::ReferenceFilter<S> f(design<S>().reference, design<S>().tick_s);
  std::size_t i = 0;
  for (auto _ : state) {
    const auto out = f.step(in.r[i++ & 1023]);
    benchmark::DoNotOptimize(out);
  }
  state.SetItemsProcessed(state.iterations());
}

template <class S>
void BM_DeadBandCompensationTick(benchmark::State& state) {
  const Inputs<S> in;
  ehvalve::DitherCompensation<S> c(design<S>().law.dead_band, S(1e-4));
  c.reset();
  std::size_t i = 0;
  for (auto _ : state) {
    const S out = c.demand_a(S(1.5) + S(100) * in.r[i++ & 1023]);
    benchmark::DoNotOptimize(out);
  }
  state.SetItemsProcessed(state.iterations());
}

template <class S>
void BM_SmoothGainTick(benchmark::State& state) {
  const Inputs<S> in;
  const ehvalve::SmoothGain<S> k(ehvalve::TwoSlopeGainParams<S>{S(117), S(11.7), S(0.05)});
  std::size_t i = 0;
  for (auto _ : state) {
    const S out = k(S(50) * in.r[i++ & 1023]);
    benchmark::DoNotOptimize(out);
  }
  state.SetItemsProcessed(state.iterations());
}

}  // namespace

BENCHMARK_TEMPLATE(BM_PositionControllerTick, float);
BENCHMARK_TEMPLATE(BM_PositionControllerTick, double);
BENCHMARK_TEMPLATE(BM_PositionControllerFlatReference, float);
BENCHMARK_TEMPLATE(BM_PositionControllerFlatReference, double);
BENCHMARK_TEMPLATE(BM_Pidd2LawTick, float);
BENCHMARK_TEMPLATE(BM_Pidd2LawTick, double);
BENCHMARK_TEMPLATE(BM_ReferenceFilterTick, float);
BENCHMARK_TEMPLATE(BM_ReferenceFilterTick, double);
BENCHMARK_TEMPLATE(BM_DeadBandCompensationTick, float);
BENCHMARK_TEMPLATE(BM_DeadBandCompensationTick, double);
BENCHMARK_TEMPLATE(BM_SmoothGainTick, float);
BENCHMARK_TEMPLATE(BM_SmoothGainTick, double);
