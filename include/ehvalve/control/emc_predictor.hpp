// The Embedded-Model-Control state predictor (docs/MODEL.md §4.1, eqs. 13-17): position, increment
// per tick and DT acceleration estimated from the measured position alone. Firmware block: no heap,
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
// Usually built by design_predictor() (design/predictor_matching.hpp) from eigenvalues.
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

  // Every eigenvalue of the predictor's error dynamics (eq. 16 closed by e_m = y - x̂ with y = 0)
  // inside the unit circle: the characteristic polynomial det(zI - A) by Faddeev-LeVerrier, then
  // Jury's table decides |z| < 1 without roots (arithmetic only, so constexpr).
  [[nodiscard]] constexpr bool is_stable() const noexcept {
    constexpr std::size_t n = Order;
    // State order [x̂, v̂, d̂_1 … d̂_(n-3), q]; e_m = -x̂.
    S a[n][n] = {};
    a[0][0] = S(1);
    a[0][1] = S(1);
    a[1][0] = -l_a;
    a[1][1] = S(1);
    if constexpr (n > 3) a[1][2] = S(1);
    a[1][n - 1] = m_a;
    for (std::size_t k = 0; k + 3 < n; ++k) {
      a[2 + k][0] = -l_d[k];
      a[2 + k][2 + k] = S(1);
      if (k + 4 < n) a[2 + k][3 + k] = S(1);
      a[2 + k][n - 1] = m_d[k];
    }
    a[n - 1][0] = S(-1);
    a[n - 1][n - 1] = S(1) - beta;
    // Characteristic polynomial by the Faddeev-LeVerrier recursion: c[0] = 1, z^n + c1 z^(n-1)…
    S c[n + 1] = {};
    c[0] = S(1);
    S m[n][n] = {};
    for (std::size_t k = 1; k <= n; ++k) {
      S am[n][n] = {};
      for (std::size_t i = 0; i < n; ++i)
        for (std::size_t j = 0; j < n; ++j) {
          S sum = S(0);
          for (std::size_t l = 0; l < n; ++l)
            sum += a[i][l] * (m[l][j] + (l == j ? c[k - 1] : S(0)));
          am[i][j] = sum;
        }
      S trace = S(0);
      for (std::size_t i = 0; i < n; ++i) trace += am[i][i];
      c[k] = -trace / static_cast<S>(k);
      for (std::size_t i = 0; i < n; ++i)
        for (std::size_t j = 0; j < n; ++j) m[i][j] = am[i][j];
    }
    return schur_cohn_stable(c);
  }

 private:
  // Schur-Cohn (Jury) recursion on p(z) = c0 z^n + … + cn: all roots inside |z| < 1 iff every
  // reflection coefficient has magnitude below one.
  [[nodiscard]] static constexpr bool schur_cohn_stable(
      const S (&coefficients)[Order + 1]) noexcept {
    S p[Order + 1] = {};
    for (std::size_t i = 0; i <= Order; ++i) p[i] = coefficients[i];
    for (std::size_t len = Order + 1; len > 1; --len) {
      const S k = p[len - 1] / p[0];
      if (!(k > S(-1) && k < S(1))) return false;
      S next[Order + 1] = {};
      for (std::size_t i = 0; i + 1 < len; ++i)
        next[i] = (p[i] - k * p[len - 1 - i]) / (S(1) - k * k);
      for (std::size_t i = 0; i <= Order; ++i) p[i] = next[i];
    }
    return true;
  }
};

// The paper's Table 2 gains (γ = {0.4, 0.4, 0.04, 0.04}, l_d = 0; design/predictor_matching.hpp's
// paper_predictor_gains() derives them), the default of a controller's parameters so that
// PositionControllerParams<S, 4, …>{} validates. Other orders have no default: their Params must
// be given gains (the static_assert fires when a default would be used).
template <std::floating_point S, std::size_t Order>
[[nodiscard]] consteval PredictorGains<S, Order> table2_predictor_gains() noexcept {
  static_assert(Order == 4, "the paper's Table 2 has order-4 gains only: set the predictor's");
  PredictorGains<S, Order> g{};
  g.beta = S(0.88);
  g.l_a = S(0.2256);
  g.m_a = S(-0.184448);
  if constexpr (Order == 4) g.m_d[0] = S(0.000256);
  return g;
}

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
