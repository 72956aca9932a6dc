// Commissioning of the inner loop: the drive measures its own coil's inductance, so that the
// current regulator is designed from the L̂ it measured instead of the datasheet's (a 20 % error
// of L̂ moves the regulator's bandwidth by as much, docs/MODEL.md §2.1). Run once at power-up
// with the spool resting on its stop, before the loops are enabled. Firmware block: no libm, no
// heap, bounded work per step; one step() per PWM period with the timing of CurrentRegulator (the
// voltage returned is applied over the next period).
#pragma once
#include <concepts>

#include <ehvalve/control/current_regulator.hpp>
#include <ehvalve/numeric.hpp>
#include <ehvalve/status.hpp>

namespace ehvalve {

// The test: the bridge off (the sense offset), then a DC voltage R̂·I_t with a square wave ±ΔU
// around it; after a settling time the current's DC level gives R = U_dc/(I_dc - offset) and the
// fundamental of current and voltage at the square's frequency gives the coil's discrete model
// i[k+1] = a·i[k] + b·u[k] exactly (H = I/U = b/(e^{jθ} - a) over whole periods of the periodic
// steady state, θ = π/half_period), so L = T·R/(-ln(1 - b·R)). The sense noise averages out of
// both; the datasheet's R̂ only sets the DC voltage. Where the drive reads its position through
// the test (note_position_m), a try that moves the spool off its rest is stopped and the test
// starts over, bridge off first, at half the current and half the square (the same ripple ratio),
// up to `attempts` tries.
template <std::floating_point S>
struct CoilIdentificationParams {
  S test_current_a = S(0.4);       // I_t: below the current that lifts the spool off its rest stop
                                   // (of the first try; each further one halves it)
  S square_v = S(6);               // ΔU, V: a current ripple of ±ΔU/(4·f·L) (±75 mA at 20 mH)
  unsigned half_period = 10;       // PWM periods per half square: 1 kHz at 20 kHz, where ωL ≫ R
  unsigned offset_periods = 400;   // the bridge off; the second half's mean is the sense offset
  unsigned settle_periods = 2000;  // the test voltage on before measuring (≈ 17 L/R nominal)
  unsigned measured_squares = 100;
  // The farthest the spool may leave its rest position during the test, m, where the drive
  // reports its position (note_position_m): a spool that moves adds its back-EMF to the coil's
  // response, and a valve whose spring holds less than the test current must not open.
  S max_travel_m = S(50e-6);
  unsigned attempts = 3;  // tries, each after one that moved the spool at half its current

  // The test for a drive's settings: these defaults, with I_t at most the current half the supply
  // drives through R̂, ΔU at most a quarter of the supply (and, on a bridge without fast decay, at
  // most R̂·I_t), and the square's ripple ±ΔU/(4·f·L̂), f the square's frequency, at most I_t/2 so
  // that the current never touches zero. The nominal drive keeps I_t 0.4 A and ΔU 6 V.
  [[nodiscard]] static constexpr CoilIdentificationParams for_drive(
      const CurrentRegulatorParams<S>& drive) noexcept {
    CoilIdentificationParams p;
    const S supply_current_a = S(0.5) * drive.supply_v / drive.resistance_ohm;
    if (supply_current_a < p.test_current_a) p.test_current_a = supply_current_a;
    if (S(0.25) * drive.supply_v < p.square_v) p.square_v = S(0.25) * drive.supply_v;
    const S square_hz = drive.pwm_frequency_hz / static_cast<S>(2 * p.half_period);
    const S ripple_v = S(2) * square_hz * drive.inductance_h * p.test_current_a;
    if (ripple_v < p.square_v) p.square_v = ripple_v;
    if (!drive.fast_decay && drive.resistance_ohm * p.test_current_a < p.square_v)
      p.square_v = drive.resistance_ohm * p.test_current_a;
    return p;
  }

  // The PWM periods one try takes at most: the bridge off, the settling time and the measured
  // squares, plus the one to align on a square.
  [[nodiscard]] constexpr unsigned max_periods_per_try() const noexcept {
    return offset_periods + settle_periods + 2 + (measured_squares + 1) * 2 * half_period;
  }
  // The PWM periods the whole test takes at most.
  [[nodiscard]] constexpr unsigned max_periods() const noexcept {
    return attempts * max_periods_per_try();
  }

  // Names the first bad field; `drive` is the regulator the result is for (its R̂, U_s, T).
  [[nodiscard]] constexpr Validation validate(
      const CurrentRegulatorParams<S>& drive) const noexcept {
    if (!is_finite(test_current_a)) return reject(Status::not_finite, "test_current_a");
    if (!is_finite(square_v)) return reject(Status::not_finite, "square_v");
    if (!is_finite(max_travel_m)) return reject(Status::not_finite, "max_travel_m");
    if (!(max_travel_m > S(0))) return reject(Status::out_of_range, "max_travel_m");
    if (attempts < 1 || attempts > 16) return reject(Status::out_of_range, "attempts");
    if (!(test_current_a > S(0) && test_current_a <= drive.max_current_a))
      return reject(Status::out_of_range, "test_current_a");
    const S dc_v = drive.resistance_ohm * test_current_a;
    // The bridge must apply every voltage the test asks, or the recorded voltage would be wrong.
    const S low_v = drive.fast_decay ? -drive.supply_v : S(0);
    if (!(square_v > S(0) && dc_v + square_v <= drive.supply_v && dc_v - square_v >= low_v))
      return reject(Status::out_of_range, "square_v");
    if (half_period < 4 || half_period > 1000) return reject(Status::out_of_range, "half_period");
    if (offset_periods < 2 || offset_periods > 1000000)
      return reject(Status::out_of_range, "offset_periods");
    if (settle_periods > 1000000) return reject(Status::out_of_range, "settle_periods");
    if (measured_squares < 1 || measured_squares > 100000)
      return reject(Status::out_of_range, "measured_squares");
    return {};
  }
};

// The measured coil: R at the test's temperature, L, the current sense's offset. A validation
// that is not ok names what the measurement could not give (no current: resistance_ohm; no
// inductive response: inductance_h), and the values are then the datasheet's.
template <std::floating_point S>
struct CoilEstimate {
  Validation validation;
  S resistance_ohm;
  S inductance_h;
  S sense_offset_a;
};

template <std::floating_point S>
class CoilIdentification {
 public:
  using Params = CoilIdentificationParams<S>;

  // Parameters that fail validation leave the block idle: done() at once, the datasheet values.
  constexpr CoilIdentification(const Params& p, const CurrentRegulatorParams<S>& drive) noexcept
      : validation_(p.validate(drive)),
        p_(p),
        drive_(drive),
        test_current_a_(p.test_current_a),
        dc_v_(drive.resistance_ohm * p.test_current_a),
        square_v_(p.square_v) {
    S c{}, s{};
    detail::series_cos_sin(S(3.141592653589793) / static_cast<S>(p.half_period), c, s);
    cos_step_ = c;
    sin_step_ = s;
  }

  // One PWM period: the current sampled at its start, A; returns the bridge voltage for the next
  // period, V (0 once done).
  constexpr S step(S measured_a) noexcept {
    if (done()) return S(0);
    const S measured = is_finite(measured_a) ? measured_a : S(0);
    const unsigned square = 2 * p_.half_period;
    if (period_ < p_.offset_periods) {
      // The offset from the first try's bridge-off phase only (the coil unpowered since start-up;
      // after a try the current still decays through it).
      if (attempt_ == 0 && 2 * period_ >= p_.offset_periods) {
        offset_sum_ += measured;
        ++offset_count_;
      }
    } else if (period_ > p_.offset_periods) {
      // This period's sample i[k] and the voltage applied over it, u[k] (the last output), k
      // counted from the test voltage's first period; measured over whole squares from a start.
      const unsigned k = period_ - p_.offset_periods - 1;
      const unsigned j = k % square;
      if (k >= p_.settle_periods && (measuring_ || j == 0)) {
        measuring_ = true;
        if (j == 0) {  // e^{jθk} restarts each square: no drift of the recurrence
          cos_ = S(1);
          sin_ = S(0);
        }
        current_sum_ += measured;
        voltage_sum_ += last_v_;
        current_cos_ += measured * cos_;
        current_sin_ += measured * sin_;
        voltage_cos_ += last_v_ * cos_;
        voltage_sin_ += last_v_ * sin_;
        ++measured_count_;
        const S c = cos_ * cos_step_ - sin_ * sin_step_;
        sin_ = sin_ * cos_step_ + cos_ * sin_step_;
        cos_ = c;
      }
    }
    ++period_;
    S out = S(0);
    if (period_ > p_.offset_periods && !done()) {
      // The test voltage from the offset's end: +ΔU over the first half of each square.
      const unsigned k = period_ - p_.offset_periods - 1;
      out = (k % square) < p_.half_period ? dc_v_ + square_v_ : dc_v_ - square_v_;
    }
    last_v_ = out;
    return out;
  }

  // The spool's measured position, m, as often as the drive has it (once per period at most,
  // before step(); a drive without a position sensor does not call it): the last reading with the
  // bridge off is the try's rest position, and one farther than max_travel_m from it after (or
  // none, or one not finite) ends the try: the test starts over at half the current, or after the
  // last try fails at test_current_a and stops (done(), the bridge off). After a try that lifted
  // the spool, the dead band's remanent force may hold it off its stop: the next try's rest is
  // where it stays, and the test asks only that it not move while measuring.
  constexpr void note_position_m(S position_m) noexcept {
    if (done()) return;
    if (period_ <= p_.offset_periods) {
      rest_m_ = position_m;
      rest_known_ = is_finite(position_m);
      return;
    }
    const S travel = position_m - rest_m_;
    if (rest_known_ && travel <= p_.max_travel_m && travel >= -p_.max_travel_m) return;
    if (attempt_ + 1 < p_.attempts)
      start_over();
    else
      moved_ = true;
  }

  [[nodiscard]] constexpr bool done() const noexcept {
    return !validation_.ok() || moved_ ||
           measured_count_ >= p_.measured_squares * 2 * p_.half_period;
  }
  // The present try's test current, A (the first's test_current_a, halved for each try after).
  [[nodiscard]] constexpr S test_current_a() const noexcept { return test_current_a_; }
  [[nodiscard]] constexpr Validation validation() const noexcept { return validation_; }

  // What the test measured (call once done()).
  [[nodiscard]] constexpr CoilEstimate<S> estimate() const noexcept {
    CoilEstimate<S> e{validation_, drive_.resistance_ohm, drive_.inductance_h, S(0)};
    if (!validation_.ok()) return e;
    if (!done()) {
      e.validation = reject(Status::out_of_range, "measured_squares");
      return e;
    }
    // The spool left its rest: its back-EMF is in the response (and the valve opened).
    if (moved_) {
      e.validation = reject(Status::out_of_range, "test_current_a");
      return e;
    }
    const S n = static_cast<S>(measured_count_);
    const S offset = offset_sum_ / static_cast<S>(offset_count_);
    const S current = current_sum_ / n - offset;
    const S voltage = voltage_sum_ / n;
    // Less than a tenth of the test current: an open coil or a dead bridge.
    if (!(current > S(0.1) * test_current_a_)) {
      e.validation = reject(Status::out_of_range, "resistance_ohm");
      return e;
    }
    const S r = voltage / current;
    // G = U/I = (e^{jθ} - a)/b at the square's fundamental: Im G = sin θ / b.
    const S ir = current_cos_, ii = -current_sin_, ur = voltage_cos_, ui = -voltage_sin_;
    const S mag2 = ir * ir + ii * ii;
    const S g_imag = mag2 > S(0) ? (ui * ir - ur * ii) / mag2 : S(0);
    const S b = g_imag > S(0) ? sin_step_ / g_imag : S(0);
    const S y = b * r;  // 1 - a = 1 - e^{-T·R/L}
    if (!(y > S(0) && y < S(0.5)) || !(r > S(0) && r < S(1e3))) {
      e.validation = reject(Status::out_of_range, "inductance_h");
      return e;
    }
    S term = y, log_sum = S(0);  // -ln(1 - y) = y + y²/2 + …, |y| < 0.5: 40 terms are exact
    for (int k = 1; k <= 40; ++k) {
      log_sum += term / static_cast<S>(k);
      term *= y;
    }
    const S inductance = drive_.period_s() * r / log_sum;
    if (!(inductance > S(0) && inductance < S(10))) {
      e.validation = reject(Status::out_of_range, "inductance_h");
      return e;
    }
    e.resistance_ohm = r;
    e.inductance_h = inductance;
    e.sense_offset_a = offset;
    return e;
  }

 private:
  // A new try at half the current and half the square, from the bridge off (the current decays,
  // the spool settles where the dead band leaves it; the sense offset stays the first try's).
  constexpr void start_over() noexcept {
    ++attempt_;
    test_current_a_ *= S(0.5);
    dc_v_ *= S(0.5);
    square_v_ *= S(0.5);
    period_ = measured_count_ = 0;
    current_sum_ = voltage_sum_ = S(0);
    current_cos_ = current_sin_ = voltage_cos_ = voltage_sin_ = S(0);
    cos_ = S(1);
    sin_ = S(0);
    last_v_ = S(0);
    measuring_ = rest_known_ = false;
  }

  Validation validation_;
  Params p_;
  CurrentRegulatorParams<S> drive_;
  S test_current_a_;
  S dc_v_;
  S square_v_;
  S cos_step_{}, sin_step_{};
  S cos_ = S(1), sin_ = S(0);
  unsigned period_ = 0, offset_count_ = 0, measured_count_ = 0;
  S offset_sum_ = S(0), current_sum_ = S(0), voltage_sum_ = S(0);
  S current_cos_ = S(0), current_sin_ = S(0), voltage_cos_ = S(0), voltage_sin_ = S(0);
  S last_v_ = S(0);  // the last output: the voltage applied over the present period
  S rest_m_ = S(0);
  unsigned attempt_ = 0;
  bool measuring_ = false;
  bool rest_known_ = false;
  bool moved_ = false;  // the last try moved the spool: failed
};

// The regulator the drive runs after commissioning: its datasheet parameters with the measured
// L̂. R̂ stays the datasheet's: the coil heats after the test (+0.39 %/K), and the embedded-model
// law's disturbance estimate absorbs an R error where a wrong L̂ would change the bandwidth. A
// failed measurement leaves the datasheet's L̂.
template <std::floating_point S>
[[nodiscard]] constexpr CurrentRegulatorParams<S> commissioned_regulator(
    CurrentRegulatorParams<S> drive, const CoilEstimate<S>& measured) noexcept {
  if (measured.validation.ok()) drive.inductance_h = measured.inductance_h;
  return drive;
}

}  // namespace ehvalve
