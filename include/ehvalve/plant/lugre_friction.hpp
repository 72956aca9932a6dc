// LuGre friction (Canudas de Wit et al. 1995; docs/MODEL.md §2.3), the F_a of eq. 2:
// dz/dt = v - sigma0*|v|*z/g(v), g(v) = F_c + (F_st - F_c)*exp(-(v/v_s)^2),
// F_a = sigma0*z + sigma1*exp(-(v/v_s)^2)*dz/dt + sigma2*v.
#pragma once
#include <cmath>
#include <concepts>

#include <ehvalve/plant/valve_params.hpp>

namespace ehvalve {

// The bristle state is advanced EXACTLY for a velocity frozen over the step: for v != 0 it
// relaxes to z_ss = sgn(v)*g(v)/sigma0 as e^{-sigma0*|v|*h/g}, which is stable and monotone
// however stiff (sigma0*|v|*h/g is 1.25 at 0.25 m/s and 5 us, where explicit Euler is not
// monotone). dz/dt in the force is its value at the start of the step (bounded by
// |v|*(1 + F_st/F_c), zero in steady state), so a constant velocity gives exactly the Stribeck
// curve g(v)*sgn(v) + sigma2*v, and the second exp stays off the velocity's critical path.
template <std::floating_point S>
class LugreFriction {
 public:
  LugreFriction(const FrictionParams<S>& params, S step_s) noexcept
      : coulomb_n_(params.coulomb_n),
        stiction_excess_n_(params.stiction_n - params.coulomb_n),
        inverse_stribeck_velocity_(S(1) / params.stribeck_velocity_m_per_s),
        sigma0_(params.bristle_stiffness_n_per_m),
        inverse_sigma0_(S(1) / params.bristle_stiffness_n_per_m),
        sigma0_step_(params.bristle_stiffness_n_per_m * step_s),
        sigma1_(params.bristle_damping_n_s_per_m),
        sigma2_(params.viscous_n_s_per_m) {}

  // The friction force over one step at velocity `velocity_m_per_s` (held), N, opposing the
  // motion; advances the bristle state to the end of the step.
  S step(S velocity_m_per_s) noexcept {
    const S v = velocity_m_per_s;
    const S speed = std::abs(v);
    if (!(speed > S(0))) return sigma0_ * z_m_;  // sticking: the bristles hold their deflection
    const S stribeck = negligible_or_exp(square(v * inverse_stribeck_velocity_));
    const S g = coulomb_n_ + stiction_excess_n_ * stribeck;
    const S z_old = z_m_;
    if (!(g > S(0))) {  // no dry friction (F_c = 0, F_st = 0 or far up the curve): no bristles
      z_m_ = S(0);
      return sigma2_ * v;
    }
    const S inverse_g = S(1) / g;
    const S z_rate = v - sigma0_ * speed * z_old * inverse_g;
    const S z_steady = (v > S(0) ? g : -g) * inverse_sigma0_;
    z_m_ = z_steady + (z_old - z_steady) * negligible_or_exp(sigma0_step_ * speed * inverse_g);
    return sigma0_ * z_old + sigma1_ * stribeck * z_rate + sigma2_ * v;
  }

  // The steady-state friction at a constant velocity: the Stribeck curve g(v)*sgn(v) + sigma2*v.
  [[nodiscard]] S steady_state_force_n(S velocity_m_per_s) const noexcept {
    const S v = velocity_m_per_s;
    if (!(std::abs(v) > S(0))) return S(0);
    const S g =
        coulomb_n_ + stiction_excess_n_ * negligible_or_exp(square(v * inverse_stribeck_velocity_));
    return (v > S(0) ? g : -g) + sigma2_ * v;
  }

  constexpr void reset(S bristle_deflection_m = S(0)) noexcept { z_m_ = bristle_deflection_m; }
  [[nodiscard]] constexpr S bristle_deflection_m() const noexcept { return z_m_; }

 private:
  static constexpr S square(S x) noexcept { return x * x; }
  // e^{-x} for x >= 0, or 0 beyond x = 40 where it is below half an ulp of every sum it enters:
  // skips libm's slow underflow path at high speed (profiled: half the sub-step's time).
  static S negligible_or_exp(S x) noexcept { return x < S(40) ? std::exp(-x) : S(0); }

  S coulomb_n_;
  S stiction_excess_n_;
  S inverse_stribeck_velocity_;
  S sigma0_;
  S inverse_sigma0_;
  S sigma0_step_;
  S sigma1_;
  S sigma2_;
  S z_m_ = S(0);
};

}  // namespace ehvalve
