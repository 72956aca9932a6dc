// The EMC state predictor's transfer functions V_px, V_pv, V_pa (docs/MODEL.md §4.2, eqs. 22-23,
// Theorem 1), from the characteristic coefficients and from the state space (eqs. 15-16
// generalised), and the state matrix's eigenvalues. Host-side design maths (libm, Eigen
// fixed-size).
#pragma once
#include <array>
#include <cmath>
#include <complex>
#include <concepts>
#include <cstddef>
#include <numbers>

#include <Eigen/Core>

#include <ehvalve/control/emc_predictor.hpp>
#include <ehvalve/design/predictor_matching.hpp>
#include <ehvalve/design/small_matrix.hpp>

namespace ehvalve {

// V_px, V_pv, V_pa: from y_x to x̂ (1), v̂ (m/tick per m) and â (m/tick² per m).
template <std::floating_point S>
struct PredictorResponse {
  std::complex<S> position;
  std::complex<S> rate;
  std::complex<S> acceleration;
};

// δ = e^(j2πfT) - 1, written so that it keeps its precision as f → 0.
template <std::floating_point S>
[[nodiscard]] inline std::complex<S> delta_at(S frequency_hz, S tick_s) noexcept {
  const S half = std::numbers::pi_v<S> * frequency_hz * tick_s;
  const S s = std::sin(half);
  return {S(-2) * s * s, std::sin(S(2) * half)};
}

// Eq. 23 from the coefficients: V_px = Σ_(k ≤ N-2) c_k δ^k / (δ^N + Σ c_k δ^k), V_pv = δ·V_px,
// V_pa = δ²·V_px (exact for the outputs of EmcPredictor::update).
template <std::floating_point S, std::size_t Order>
[[nodiscard]] inline PredictorResponse<S> predictor_response(
    const PredictorCoefficients<S, Order>& c, S frequency_hz, S tick_s) noexcept {
  const std::complex<S> d = delta_at(frequency_hz, tick_s);
  std::complex<S> numerator = c[Order - 2];
  for (std::size_t k = Order - 2; k-- > 0;) numerator = numerator * d + c[k];
  std::complex<S> leading = d + c[Order - 1];  // δ^(N-1)·(δ + β)
  for (std::size_t k = 0; k + 1 < Order; ++k) leading *= d;
  const std::complex<S> denominator = leading + numerator;
  const std::complex<S> vx = numerator / denominator;
  return {vx, d * vx, d * d * vx};
}

// Eq. 23 from the gains (through their c_k): what the controller's feedback design uses.
template <std::floating_point S, std::size_t Order>
[[nodiscard]] inline PredictorResponse<S> predictor_response(const PredictorGains<S, Order>& g,
                                                             S frequency_hz, S tick_s) noexcept {
  return predictor_response(predictor_coefficients(g), frequency_hz, tick_s);
}

// Eq. 15-16 generalised: x(i+1) = A x + L y_x, [x̂ v̂ â]ᵀ = C x + D y_x, state (x̂, v̂, d̂..., q).
template <std::floating_point S, std::size_t Order>
struct PredictorStateSpace {
  Eigen::Matrix<S, int(Order), int(Order)> A;
  Eigen::Matrix<S, int(Order), 1> L;
  Eigen::Matrix<S, 3, int(Order)> C;
  Eigen::Matrix<S, 3, 1> D;
};

template <std::floating_point S, std::size_t Order>
[[nodiscard]] PredictorStateSpace<S, Order> predictor_state_space(
    const PredictorGains<S, Order>& g) noexcept {
  constexpr int N = int(Order);
  constexpr int q = N - 1;
  PredictorStateSpace<S, Order> ss;
  ss.A.setZero();
  ss.L.setZero();
  ss.C.setZero();
  ss.D.setZero();
  ss.A(0, 0) = S(1);
  ss.A(0, 1) = S(1);
  for (int row = 1; row < q; ++row) {  // v̂, then the drifts: each integrates the next state
    const bool is_rate = row == 1;
    const S l = is_rate ? g.l_a : g.l_d[std::size_t(row - 2)];
    const S m = is_rate ? g.m_a : g.m_d[std::size_t(row - 2)];
    ss.A(row, 0) = -l;
    ss.A(row, row) = S(1);
    if (row + 1 < q) ss.A(row, row + 1) = S(1);
    ss.A(row, q) += m;
    ss.L(row) = l;
  }
  ss.A(q, 0) = S(-1);
  ss.A(q, q) = S(1) - g.beta;
  ss.L(q) = S(1);
  ss.C(0, 0) = S(1);
  ss.C(1, 1) = S(1);
  ss.C(2, 0) = -g.l_a;  // â = d̂_1 + l_a·(y_x - x̂) + m_a·q
  if constexpr (Order > 3) ss.C(2, 2) = S(1);
  ss.C(2, q) += g.m_a;
  ss.D(2) = g.l_a;
  return ss;
}

// Eq. 23 from the state space: C (zI - A)⁻¹ L + D. Solved for the deviation from the
// constant-input solution, s' = s - y·e_0, for which (zI - A)s' = -δ·e_0·y (since L + A·e_0 =
// e_0) and y = C s' + (1, 0, 0)y: no cancellation of l_a·y against l_a·x̂ as f → 0.
template <std::floating_point S, std::size_t Order>
[[nodiscard]] PredictorResponse<S> predictor_response_state_space(const PredictorGains<S, Order>& g,
                                                                  S frequency_hz,
                                                                  S tick_s) noexcept {
  using C = std::complex<S>;
  const auto ss = predictor_state_space(g);
  const C delta = delta_at(frequency_hz, tick_s);
  DesignVector<C> rhs = DesignVector<C>::Zero(int(Order));
  rhs(0) = -delta;
  // zI - A = δI - (A - I), precise as z → 1.
  const DesignVector<C> deviation =
      solve_resolvent<S>(ss.A - Eigen::Matrix<S, int(Order), int(Order)>::Identity(), delta, rhs);
  const Eigen::Matrix<C, 3, 1> y = ss.C.template cast<C>() * deviation;
  return {C(S(1)) + y(0), y(1), y(2)};
}

// Eigenvalues of the state matrix A (1 - γ_k for a design; a double root splits by ~√ε).
template <std::floating_point S, std::size_t Order>
[[nodiscard]] std::array<std::complex<S>, Order> predictor_eigenvalues(
    const PredictorGains<S, Order>& g) noexcept {
  const auto solved = eigenvalues(predictor_state_space(g).A);
  std::array<std::complex<S>, Order> out{};
  for (std::size_t k = 0; k < Order; ++k) out[k] = solved.values(int(k));
  return out;
}

}  // namespace ehvalve
