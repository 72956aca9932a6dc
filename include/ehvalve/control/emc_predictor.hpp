// The Embedded-Model-Control state predictor (SPEC.md §4.1, eqs. 13-17): position, increment per
// tick and DT acceleration estimated from the measured position alone. Firmware block: no heap,
// no exceptions, no libm; bounded work per tick.
#pragma once
#include <array>
#include <concepts>
#include <cstddef>

#include <ehvalve/numeric.hpp>
#include <ehvalve/status.hpp>

namespace ehvalve {

// Orders the predictor supports: 3 (no drift state: the acceleration is pure noise), 4 (the
// paper's: x̂, v̂, d̂, q) and up to 8 (x̂, v̂, Order - 3 drift states in a chain, q).
template <std::size_t Order>
inline constexpr bool is_supported_predictor_order = Order >= 3 && Order <= 8;

// Gains of eq. 16, generalised to a chain of Order - 3 drift states:
//   v̂ += d̂_1 + l_a·e_m + m_a·q,  d̂_k += d̂_(k+1) + l_d[k-1]·e_m + m_d[k-1]·q,  q' = (1-β)q + e_m.
// Usually built by design_predictor() (design/predictor_design.hpp) from eigenvalues.
template <std::floating_point S, std::size_t Order = 4>
struct PredictorGains {
  static_assert(is_supported_predictor_order<Order>, "EmcPredictor supports orders 3..8");
  static constexpr std::size_t order = Order;
  static constexpr std::size_t drift_states = Order - 3;

  S beta = S(0);                      // β: pole of the feedback state q, per tick
  S l_a = S(0);                       // model error to the acceleration noise w_a
  std::array<S, drift_states> l_d{};  // model error to each drift state (the free gains)
  S m_a = S(0);                       // feedback state q to w_a
  std::array<S, drift_states> m_d{};  // feedback state q to each drift state

  // Every gain finite and below 1e3 in magnitude: eigenvalues in (0, 1] give gains of a few tens
  // at order 8, while a wild free gain l_d beyond that lets the states overflow within ticks
  // (found by fuzzing). Names the first bad field.
  [[nodiscard]] constexpr Validation bounded() const noexcept {
    const auto check = [](S g, const char* name) -> Validation {
      if (!is_finite(g)) return reject(Status::not_finite, name);
      if (!(g > S(-1e3) && g < S(1e3))) return reject(Status::out_of_range, name);
      return {};
    };
    if (!is_finite(beta)) return reject(Status::not_finite, "beta");
    if (const auto v = check(l_a, "l_a"); !v) return v;
    if (const auto v = check(m_a, "m_a"); !v) return v;
    for (std::size_t k = 0; k < drift_states; ++k) {
      if (const auto v = check(l_d[k], "l_d"); !v) return v;
      if (const auto v = check(m_d[k], "m_d"); !v) return v;
    }
    return {};
  }

  // bounded(), and 0 < β < 2 so that q alone is stable (what a controller accepts).
  [[nodiscard]] constexpr Validation validate() const noexcept {
    if (const auto v = bounded(); !v) return v;
    if (!(beta > S(0) && beta < S(2))) return reject(Status::out_of_range, "beta");
    return {};
  }
};

// One tick per control period (eqs. 13-17): from the anti-aliased position y_x (m), with the
// model error e_m = y_x - x̂, it returns x̂(i), v̂(i) (m/tick) and â(i) = d̂_1 + l_a·e_m + m_a·q
// (m/tick²), then advances the state. So v̂ = δ·x̂ and â = δ·v̂ exactly (δ = z - 1, eq. 23).
template <std::floating_point S, std::size_t Order = 4>
class EmcPredictor {
 public:
  struct Output {
    S position_m;                // x̂(i)
    S rate_m_per_tick;           // v̂(i) = x̂(i+1) - x̂(i)
    S acceleration_m_per_tick2;  // â(i) = v̂(i+1) - v̂(i)
  };

  constexpr explicit EmcPredictor(const PredictorGains<S, Order>& gains) noexcept
      : gains_(gains), one_minus_beta_(S(1) - gains.beta) {}

  // One tick, eqs. 13-17; the first tick after reset() starts from x̂ = y_x, v̂ = d̂ = q = 0.
  constexpr Output update(S measured_position_m) noexcept {
    if (!started_) reset(measured_position_m);
    const S e = measured_position_m - position_;
    const S q = feedback_;
    S acceleration = gains_.l_a * e + gains_.m_a * q;
    if constexpr (drift_states > 0) acceleration += drift_[0];
    const Output out{position_, rate_, acceleration};

    position_ += rate_;
    rate_ += acceleration;
    for (std::size_t k = 0; k < drift_states; ++k) {  // ascending: d̂_(k+1) is still the old one
      const S next = k + 1 < drift_states ? drift_[k + 1] : S(0);
      drift_[k] += next + gains_.l_d[k] * e + gains_.m_d[k] * q;
    }
    feedback_ = one_minus_beta_ * q + e;
    return out;
  }

  // Back to the initial state: the next update() starts from its own measurement.
  constexpr void reset() noexcept { started_ = false; }

  // Steady state at rest at position_m: x̂ = position_m, v̂ = d̂ = q = 0.
  constexpr void reset(S position_m) noexcept {
    position_ = position_m;
    rate_ = S(0);
    drift_ = {};
    feedback_ = S(0);
    started_ = true;
  }

  // x̂(i+1), the prediction the next update() compares with its measurement.
  [[nodiscard]] constexpr S predicted_position_m() const noexcept { return position_; }

  // v̂(i+1), m/tick: the motion the model predicts for the next tick.
  [[nodiscard]] constexpr S predicted_rate_m_per_tick() const noexcept { return rate_; }

  [[nodiscard]] constexpr const PredictorGains<S, Order>& gains() const noexcept { return gains_; }

 private:
  static constexpr std::size_t drift_states = Order - 3;

  PredictorGains<S, Order> gains_;
  S one_minus_beta_;
  S position_ = S(0);                    // x̂, m
  S rate_ = S(0);                        // v̂, m/tick
  std::array<S, drift_states> drift_{};  // d̂_1 (m/tick²), d̂_2 (m/tick³), ...
  S feedback_ = S(0);                    // q, m
  bool started_ = false;
};

}  // namespace ehvalve
