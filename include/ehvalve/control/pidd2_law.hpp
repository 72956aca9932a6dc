// The digital PIDD² control law of eq. 31 with the signs of docs/MODEL.md §4.3, its integral
// anti-windup and the current clamp, composed at compile time with a dead-band policy and a list of
// current compensations (controller_concepts.hpp). Firmware block: no libm, no heap, no virtual,
// bounded work.
#pragma once
#include <concepts>
#include <tuple>

#include <ehvalve/control/controller_concepts.hpp>
#include <ehvalve/control/dead_band_compensation.hpp>
#include <ehvalve/control/two_slope_gain.hpp>
#include <ehvalve/numeric.hpp>
#include <ehvalve/status.hpp>

namespace ehvalve {

// Gains of eq. 31. b turns a length into a current (its natural value is K/φ ≈ 282 A/m, not
// Table 2's 0.035, docs/MODEL.md §7); rates are per tick and accelerations per tick², like v̂ and â.
// reference_rate and reference_acceleration extend eq. 31 with the feedforward of the filtered
// reference's derivatives (a model inverse; 0 gives the paper's law), and error_delay_s compares
// x̂ with the reference as delayed by the loop (current delay, hold, sensor): see Pidd2Law.
template <std::floating_point S>
struct Pidd2Params {
  S bias_current_a = S(1.5);             // I_0
  S max_current_a = S(3);                // I_max: I_ref is clamped to [0, I_max]
  S length_to_current_a_per_m = S(282);  // b
  S feedforward = S(1);                  // K_dr, either sign
  S reference_rate = S(0);               // on ṙ_x in m/tick, either sign
  S reference_acceleration = S(0);       // on r̈_x in m/tick², either sign
  S reference_jerk = S(0);               // on the jerk of r_x in m/tick³, either sign
  S error_delay_s = S(0);                // d ≥ 0 of the reference the error compares x̂ with
  S integral = S(0.01);                  // K_di > 0, per tick
  S rate = S(10);                        // K_dv ≥ 0, on v̂ in m/tick
  S acceleration = S(100);               // K_da ≥ 0, on â in m/tick²
  TwoSlopeGainParams<S> proportional{S(1), S(1),
                                     S(0.01)};  // K_dp(·), V/V (before the policy's reshaping)

  // Every gain finite, the feedback gains positive (each term stabilising), 0 ≤ I_0 ≤ I_max, the
  // error's delay within 100 ticks; tick_s and sensor_gain_v_per_m are the loop's (the owner's
  // T and K_s, handed to the law's constructor), named as such when bad.
  [[nodiscard]] constexpr Validation validate(S tick_s, S sensor_gain_v_per_m) const noexcept {
    if (!is_finite(tick_s)) return reject(Status::not_finite, "tick_s");
    if (!(tick_s > S(0))) return reject(Status::out_of_range, "tick_s");
    if (!is_finite(sensor_gain_v_per_m)) return reject(Status::not_finite, "sensor_gain_v_per_m");
    if (!(sensor_gain_v_per_m > S(0))) return reject(Status::out_of_range, "sensor_gain_v_per_m");
    const struct {
      S value;
      const char* name;
    } finite[] = {{bias_current_a, "bias_current_a"},
                  {max_current_a, "max_current_a"},
                  {length_to_current_a_per_m, "length_to_current_a_per_m"},
                  {feedforward, "feedforward"},
                  {reference_rate, "reference_rate"},
                  {reference_acceleration, "reference_acceleration"},
                  {reference_jerk, "reference_jerk"},
                  {error_delay_s, "error_delay_s"},
                  {integral, "integral"},
                  {rate, "rate"},
                  {acceleration, "acceleration"}};
    for (const auto& f : finite)
      if (!is_finite(f.value)) return reject(Status::not_finite, f.name);
    if (!(max_current_a > S(0))) return reject(Status::out_of_range, "max_current_a");
    if (!(bias_current_a >= S(0) && bias_current_a <= max_current_a))
      return reject(Status::out_of_range, "bias_current_a");
    if (!(length_to_current_a_per_m > S(0)))
      return reject(Status::out_of_range, "length_to_current_a_per_m");
    if (!(error_delay_s >= S(0) && error_delay_s <= S(100) * tick_s))
      return reject(Status::out_of_range, "error_delay_s");
    if (!(integral > S(0))) return reject(Status::out_of_range, "integral");
    if (!(rate >= S(0))) return reject(Status::out_of_range, "rate");
    if (!(acceleration >= S(0))) return reject(Status::out_of_range, "acceleration");
    return proportional.validate();
  }
};

// The law's gains with its blocks' parameters: the dead-band policy's as `dead_band`, each
// compensation's in its Slot under its own name (law.friction, law.flow_force, …).
template <std::floating_point S, DeadBandCompensator<S> DeadBand,
          CurrentCompensation<S>... Compensations>
struct CompensatedPidd2Params : Pidd2Params<S>, Compensations::Slot... {
  typename DeadBand::Params dead_band = typename DeadBand::Params();

  // The gains, then each block's own check, in the order of the type.
  [[nodiscard]] constexpr Validation validate(S tick_s, S sensor_gain_v_per_m) const noexcept {
    if (const auto v = Pidd2Params<S>::validate(tick_s, sensor_gain_v_per_m); !v) return v;
    if (const auto v = dead_band.validate(); !v) return v;
    Validation out{};
    (void)((out = static_cast<const typename Compensations::Slot&>(*this).params().validate(),
            out.ok()) &&
           ...);
    return out;
  }
};

// Eq. 31 (docs/MODEL.md §4.3), per tick, with the delayed reference r_d = r_x - D·ṙ_x + (D²/2)·r̈_x
// (D = error_delay_s/T ticks, a Taylor shift) and e_x = r_d - x̂:
//   u     = I_0 + b·(K_dr·r_x + K_rv·ṙ_x + K_ra·r̈_x + K_rj·r⃛_x + K_di·x_i + K_dp(K_s·e_x)/K_s
//                    - K_dv·v̂ - K_da·â) + i_f(ṙ_x, r̈_x) + i_q(r_x)
//   I_ref = clamp(u + i_db(u), 0, I_max)   (i_db: dead-band policy, i_f: friction, i_q: flow force)
// where the compensations i_f, i_q, … are the type's list (none: no term at all) and u + i_db(u)
// is DeadBand::demand_a(u) (u itself without a policy in the tick).
//   x_i  ← x_i + e_x, unless (u + i_db > I_max and e_x > 0) or (u + i_db < 0 and e_x < 0)
// i.e. conditional integration: the integral freezes while the current is clamped and the error
// pushes further into the limit, so it cannot wind up. A NaN never passes the clamp (it gives 0)
// and a non-finite error leaves the integral untouched.
template <std::floating_point S, DeadBandCompensator<S> DeadBand = NoDeadBandCompensation<S>,
          CurrentCompensation<S>... Compensations>
class Pidd2Law {
 public:
  using Params = CompensatedPidd2Params<S, DeadBand, Compensations...>;

  // tick_s (T) and sensor_gain_v_per_m (K_s) are the loop's, stored once by its owner
  // (PositionControllerParams) and handed in; validate with p.validate(tick_s,
  // sensor_gain_v_per_m).
  constexpr Pidd2Law(const Params& p, S tick_s, S sensor_gain_v_per_m) noexcept
      // Every gain is folded with b (and K_dp with b/K_s) here, so the tick does no unit changes.
      : bias_(p.bias_current_a),
        max_(p.max_current_a),
        bkr_(p.length_to_current_a_per_m * p.feedforward),
        bkrv_(p.length_to_current_a_per_m * p.reference_rate),
        bkra_(p.length_to_current_a_per_m * p.reference_acceleration),
        bkrj_(p.length_to_current_a_per_m * p.reference_jerk),
        delay_ticks_(p.error_delay_s / tick_s),
        half_delay_ticks2_(S(0.5) * delay_ticks_ * delay_ticks_),
        bki_(p.length_to_current_a_per_m * p.integral),
        bkv_(p.length_to_current_a_per_m * p.rate),
        bka_(p.length_to_current_a_per_m * p.acceleration),
        kp_(DeadBand::proportional_gain(p.dead_band, p.proportional, p.length_to_current_a_per_m,
                                        sensor_gain_v_per_m),
            p.length_to_current_a_per_m, sensor_gain_v_per_m),
        dead_band_(p.dead_band, tick_s),
        compensations_(Compensations(static_cast<const typename Compensations::Slot&>(p).params(),
                                     tick_s)...) {}

  // One tick; returns I_ref in A.
  constexpr S step(const Pidd2Inputs<S>& in) noexcept {
    const S error = delayed_reference(in) - in.position_m;
    const S u = control_current(in, error);
    const S demand = dead_band_.demand_a(u);
    // The clamp and the anti-windup test share one comparison per limit (each costs a VMRS).
    if (demand > max_) {
      if (!(error > S(0)) && is_finite(error)) integral_ += error;
      return max_;
    }
    if (demand >= S(0)) {
      // A finite demand needs a finite u, so a finite K_dp(e_x) (a non-finite e_x gives ±inf or
      // NaN): e_x is finite here without a test.
      integral_ += error;
      return demand;
    }
    if (!(demand < S(0) && error < S(0)) && is_finite(error))
      integral_ += error;  // below 0, or NaN
    return S(0);
  }

  // Bumpless start: the next step() with these inputs returns current_a (within [0, I_max]);
  // the integral absorbs the difference and the dead-band compensation starts as after a rise.
  // Under dither it returns current_a - w/2 instead: the dither's centre, where the play's output
  // (current_a - w/2 after a rise) stays, so the force is what it was.
  constexpr void reset_bumpless(const Pidd2Inputs<S>& in, S current_a) noexcept {
    integral_ = S(0);
    const S u0 = control_current(in, delayed_reference(in) - in.position_m);
    // At rest after a rise: i_db(u) = +w/2 (play inverse), or u at the dither's centre w/2 below.
    const S u = dead_band_.reset_for_output(clamp_or_low(current_a, S(0), max_));
    integral_ = (u - u0) / bki_;
    if (!is_finite(integral_)) integral_ = S(0);
  }

  [[nodiscard]] constexpr S integral_m() const noexcept { return integral_; }
  // r_d = r_x - D·ṙ_x + (D²/2)·r̈_x, the reference delayed by the loop's D = d/T ticks (a Taylor
  // shift), from r_x (m), ṙ_x·T (m/tick) and r̈_x·T² (m/tick²): what eq. 31's error compares x̂ with.
  [[nodiscard]] constexpr S delayed_reference_m(S reference_m, S rate_m_per_tick,
                                                S acceleration_m_per_tick2) const noexcept {
    return reference_m - delay_ticks_ * rate_m_per_tick +
           half_delay_ticks2_ * acceleration_m_per_tick2;
  }
  // The integral's share of u, b·K_di·x_i (eq. 31), A.
  [[nodiscard]] constexpr S integral_current_a() const noexcept { return bki_ * integral_; }
  // The deliberate dither in the last I_ref, A (the policy's dither_a(): 0 without a dither).
  [[nodiscard]] constexpr S dither_a() const noexcept { return dead_band_.dither_a(); }

 private:
  constexpr S delayed_reference(const Pidd2Inputs<S>& in) const noexcept {
    return delayed_reference_m(in.reference_m, in.reference_rate_m_per_tick,
                               in.reference_acceleration_m_per_tick2);
  }

  constexpr S control_current(const Pidd2Inputs<S>& in, S error) const noexcept {
    const S u = bias_ + bkr_ * in.reference_m + bkrv_ * in.reference_rate_m_per_tick +
                bkra_ * in.reference_acceleration_m_per_tick2 +
                bkrj_ * in.reference_jerk_m_per_tick3 + bki_ * integral_ + kp_(error) -
                bkv_ * in.rate_m_per_tick - bka_ * in.acceleration_m_per_tick2;
    // A left fold, ((u + i_1) + i_2) + …: the compensations in the order of the type.
    return std::apply([&](const auto&... c) { return (u + ... + c.current_a(in)); },
                      compensations_);
  }

  S bias_, max_, bkr_, bkrv_, bkra_, bkrj_, delay_ticks_, half_delay_ticks2_, bki_, bkv_, bka_;
  SmoothGain<S> kp_;  // b·K_dp(K_s·e_x)/K_s: metres to amperes
  DeadBand dead_band_;
  std::tuple<Compensations...> compensations_;
  S integral_ = S(0);  // x_i, m·tick
};

}  // namespace ehvalve
