// The EMC digital position controller (docs/MODEL.md §4.4): input stage (sensor volts to metres),
// state predictor (eqs. 13-17), reference pre-filter and PIDD² law (eq. 31) as one block, one step
// per tick, composed at compile time with a dead-band policy and a list of current compensations;
// DigitalController<S> is the default design. Firmware block: float or double, no heap, no
// virtual, no libm, bounded work.
#pragma once
#include <concepts>
#include <cstddef>

#include <ehvalve/control/controller_concepts.hpp>
#include <ehvalve/control/dead_band_compensation.hpp>
#include <ehvalve/control/emc_predictor.hpp>
#include <ehvalve/control/flow_force_compensation.hpp>
#include <ehvalve/control/friction_compensation.hpp>
#include <ehvalve/control/pidd2_law.hpp>
#include <ehvalve/control/reference_filter.hpp>
#include <ehvalve/numeric.hpp>
#include <ehvalve/status.hpp>

namespace ehvalve {

// The controller's view of the LVDT: y_x = (V_m - b_0)/K_s (docs/MODEL.md §2.5), with its own K_s,
// b_0.
template <std::floating_point S>
struct InputStageParams {
  S sensor_gain_v_per_m = S(3300);  // K_s
  S sensor_bias_v = S(5e-3);        // b_0

  [[nodiscard]] constexpr Validation validate() const noexcept {
    if (!is_finite(sensor_gain_v_per_m)) return reject(Status::not_finite, "sensor_gain_v_per_m");
    if (!is_finite(sensor_bias_v)) return reject(Status::not_finite, "sensor_bias_v");
    // A physical LVDT gain (the nominal is 3300 V/m): 1/K_s must not overflow the integral.
    if (!(sensor_gain_v_per_m > S(1e-3) && sensor_gain_v_per_m < S(1e9)))
      return reject(Status::out_of_range, "sensor_gain_v_per_m");
    // An analogue input's offset (the nominal 5 mV): a huge one makes y_x, and so x̂ and the
    // integral, overflow even from valid readings (found by fuzzing).
    if (!(abs_of(sensor_bias_v) <= S(1e3))) return reject(Status::out_of_range, "sensor_bias_v");
    return {};
  }
};

// Everything the controller needs, built from its blocks' parameters; a literal type, so a design
// can be constexpr and checked with static_assert(params.validate().ok()) (design/gain_design.hpp
// builds one from a valve). The tick T and the sensor gain K_s (input) are stored here once and
// handed to the blocks that need them.
template <std::floating_point S, std::size_t Order, DeadBandCompensator<S> DeadBand,
          CurrentCompensation<S>... Compensations>
struct PositionControllerParams {
  S tick_s = S(100e-6);  // T, the tick of every part
  InputStageParams<S> input{};
  PredictorGains<S, Order> predictor = table2_predictor_gains<S, Order>();  // order 4 only
  ReferenceFilterParams<S> reference{};
  CompensatedPidd2Params<S, DeadBand, Compensations...> law{};

  // The parts' own checks, then the predictor's stability (PredictorGains::is_stable).
  [[nodiscard]] constexpr Validation validate() const noexcept {
    if (!is_finite(tick_s)) return reject(Status::not_finite, "tick_s");
    if (!(tick_s > S(0))) return reject(Status::out_of_range, "tick_s");
    if (const auto v = input.validate(); !v) return v;
    if (const auto v = predictor.validate(); !v) return v;
    if (const auto v = reference.validate(tick_s); !v) return v;
    if (const auto v = law.validate(tick_s, input.sensor_gain_v_per_m); !v) return v;
    if (!predictor.is_stable()) return reject(Status::unstable, "predictor");
    return {};
  }
};

// step(r, V_m): y_x = (V_m - b_0)/K_s; (x̂, v̂, â) = predictor(y_x); (r_x, ṙ_x, r̈_x, r⃛_x) =
// filter(r); I_ref = law(r_x, ṙ_x·T, r̈_x·T², r⃛_x·T³, x̂, v̂, â). A non-finite reference holds the
// last finite one; a non-finite measurement is replaced by the predictor's own prediction x̂(i+1) =
// x̂ + v̂ (the model error is then zero: it coasts), so NaN never enters a state; I_ref stays in [0,
// I_max] whatever the inputs.
template <std::floating_point S, std::size_t Order, DeadBandCompensator<S> DeadBand,
          CurrentCompensation<S>... Compensations>
class PositionController {
 public:
  using Params = PositionControllerParams<S, Order, DeadBand, Compensations...>;
  using Law = Pidd2Law<S, DeadBand, Compensations...>;

  constexpr explicit PositionController(const Params& p) noexcept
      : tick_s_(p.tick_s),
        tick2_s2_(tick_s_ * tick_s_),  // T² and T³ once, not per tick
        tick3_s3_(tick2_s2_ * tick_s_),
        inverse_gain_(S(1) / p.input.sensor_gain_v_per_m),
        bias_v_(p.input.sensor_bias_v),
        max_current_a_(p.law.max_current_a),
        predictor_(p.predictor),
        reference_(p.reference, p.tick_s),
        law_(p.law, p.tick_s, p.input.sensor_gain_v_per_m) {}

  // One tick: the reference position (m) and the tick-mean sensor voltage (V); returns I_ref (A).
  constexpr S step(S reference_m, S measurement_v) noexcept {
    if (!is_finite(reference_m)) [[unlikely]]
      reference_m = last_reference_m_;
    last_reference_m_ = reference_m;
    const auto r = reference_.step(last_reference_m_);
    filtered_m_ = r.position_m;
    const S y = (measurement_v - bias_v_) * inverse_gain_;
    const S y_used = is_finite(y) ? y : predictor_.predicted_position_m();
    model_error_m_ = y_used - predictor_.predicted_position_m();
    const auto e = predictor_.update(y_used);
    return law_.step({r.position_m, r.rate_m_per_s * tick_s_, r.acceleration_m_per_s2 * tick2_s2_,
                      r.jerk_m_per_s3 * tick3_s3_, e.position_m, e.rate_m_per_tick,
                      e.acceleration_m_per_tick2});
  }

  // One tick with the reading distrusted (an explicit command, no NaN sentinel): the predictor is
  // fed what the design says the loop makes the spool do, the reference delayed by the loop
  // (r_d of eq. 31's error, a Taylor shift), so x̂, v̂, â follow the reference and the law acts on
  // its feedforward and held integral instead of on an extrapolation or a frozen error.
  constexpr S coast(S reference_m) noexcept {
    if (!is_finite(reference_m)) [[unlikely]]
      reference_m = last_reference_m_;
    last_reference_m_ = reference_m;
    const auto r = reference_.step(last_reference_m_);
    filtered_m_ = r.position_m;
    const S rate = r.rate_m_per_s * tick_s_;
    const S acceleration = r.acceleration_m_per_s2 * tick2_s2_;
    const S delayed = law_.delayed_reference_m(r.position_m, rate, acceleration);
    model_error_m_ = S(0);
    const auto e = predictor_.update(delayed);
    return law_.step({r.position_m, rate, acceleration, r.jerk_m_per_s3 * tick3_s3_, e.position_m,
                      e.rate_m_per_tick, e.acceleration_m_per_tick2});
  }

  // Bumpless start (docs/MODEL.md §4.4): the filter and predictor at rest at the present reference
  // and measurement, the integral preset so that the next step(reference_m, measurement_v) returns
  // current_a.
  constexpr void reset_bumpless(S reference_m, S measurement_v, S current_a) noexcept {
    const S r = is_finite(reference_m) ? reference_m : S(0);
    S y = (measurement_v - bias_v_) * inverse_gain_;
    if (!is_finite(y)) y = r;
    reference_.reset(r);
    last_reference_m_ = r;
    filtered_m_ = r;
    predictor_.reset(y);
    law_.reset_bumpless({r, S(0), S(0), S(0), y, S(0), S(0)}, current_a);
    model_error_m_ = S(0);
  }

  // The model error e_m = y_x - x̂ of the last step (eqs. 14-17; 0 after coast or reset), m.
  [[nodiscard]] constexpr S model_error_m() const noexcept { return model_error_m_; }
  [[nodiscard]] constexpr const EmcPredictor<S, Order>& predictor() const noexcept {
    return predictor_;
  }
  [[nodiscard]] constexpr S tick_s() const noexcept { return tick_s_; }
  [[nodiscard]] constexpr S max_current_a() const noexcept { return max_current_a_; }
  // r_x of the last step: the reference as the design shapes it, what the spool should follow.
  [[nodiscard]] constexpr S filtered_reference_m() const noexcept { return filtered_m_; }
  // x̂(i+1), the position the next reading is compared with.
  [[nodiscard]] constexpr S predicted_position_m() const noexcept {
    return predictor_.predicted_position_m();
  }
  // y_x = (V_m - b_0)/K_s, the input stage alone (what a supervisor compares with x̂).
  [[nodiscard]] constexpr S measured_position_m(S measurement_v) const noexcept {
    return (measurement_v - bias_v_) * inverse_gain_;
  }

  [[nodiscard]] constexpr const Law& law() const noexcept { return law_; }
  // The law's integral current b·K_di·x_i after the last step (eq. 31), A.
  [[nodiscard]] constexpr S integral_current_a() const noexcept {
    return law_.integral_current_a();
  }
  // The deliberate dither in the last I_ref, A (0 unless the dead-band policy is dither).
  [[nodiscard]] constexpr S dither_a() const noexcept { return law_.dither_a(); }

 private:
  S tick_s_;
  S tick2_s2_;
  S tick3_s3_;
  S inverse_gain_;
  S bias_v_;
  S max_current_a_;
  EmcPredictor<S, Order> predictor_;
  ReferenceFilter<S> reference_;
  Law law_;
  S last_reference_m_ = S(0);
  S model_error_m_ = S(0);
  S filtered_m_ = S(0);
};

// THE DEFAULT DESIGN's composition (design/gain_design.hpp's make_digital_controller): order-4
// predictor, a dither for the dead band, friction and flow-force feedforward. DeadBand selects
// another policy with the same compensations.
template <std::floating_point S, DeadBandCompensator<S> DeadBand = DitherCompensation<S>>
using DigitalController =
    PositionController<S, 4, DeadBand, FrictionCompensation<S>, FlowForceCompensation<S>>;
template <std::floating_point S, DeadBandCompensator<S> DeadBand = DitherCompensation<S>>
using DigitalControllerParams = typename DigitalController<S, DeadBand>::Params;

}  // namespace ehvalve
