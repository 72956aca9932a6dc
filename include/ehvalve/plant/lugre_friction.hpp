// LuGre friction (Canudas de Wit et al. 1995; SPEC §2.3), the F_a of eq. 2:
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
// monotone). dz/dt in the force is the step's mean, (z+ - z)/h, so a constant velocity gives
// exactly the Stribeck curve g(v)*sgn(v) + sigma2*v in steady state.
template <std::floating_point S>
class LugreFriction {
 public:
  LugreFriction(const FrictionParams<S>& params, S step_s) noexcept
      : coulomb_n_(params.coulomb_n),
        stiction_excess_n_(params.stiction_n - params.coulomb_n),
        inverse_stribeck_velocity_(S(1) / params.stribeck_velocity_m_per_s),
        sigma0_(params.bristle_stiffness_n_per_m),
        sigma1_(params.bristle_damping_n_s_per_m),
        sigma2_(params.viscous_n_s_per_m),
        step_s_(step_s),
        inverse_step_(S(1) / step_s) {}

  // The friction force over one step at velocity `velocity_m_per_s` (held), N, opposing the
  // motion; advances the bristle state to the end of the step.
  S step(S velocity_m_per_s) noexcept {
    const S v = velocity_m_per_s;
    const S speed = std::abs(v);
    if (!(speed > S(0))) return sigma0_ * z_m_;  // sticking: the bristles hold their deflection
    const S r = v * inverse_stribeck_velocity_;
    const S stribeck = std::exp(-r * r);
    const S g = coulomb_n_ + stiction_excess_n_ * stribeck;
    const S z_steady = (v > S(0) ? g : -g) / sigma0_;
    const S z_old = z_m_;
    z_m_ = z_steady + (z_old - z_steady) * std::exp(-sigma0_ * speed * step_s_ / g);
    const S z_rate = (z_m_ - z_old) * inverse_step_;
    return sigma0_ * z_old + sigma1_ * stribeck * z_rate + sigma2_ * v;
  }

  // The steady-state friction at a constant velocity: the Stribeck curve g(v)*sgn(v) + sigma2*v.
  [[nodiscard]] S steady_state_force_n(S velocity_m_per_s) const noexcept {
    const S v = velocity_m_per_s;
    if (!(std::abs(v) > S(0))) return S(0);
    const S r = v * inverse_stribeck_velocity_;
    const S g = coulomb_n_ + stiction_excess_n_ * std::exp(-r * r);
    return (v > S(0) ? g : -g) + sigma2_ * v;
  }

  constexpr void reset(S bristle_deflection_m = S(0)) noexcept { z_m_ = bristle_deflection_m; }
  [[nodiscard]] constexpr S bristle_deflection_m() const noexcept { return z_m_; }

 private:
  S coulomb_n_;
  S stiction_excess_n_;
  S inverse_stribeck_velocity_;
  S sigma0_;
  S sigma1_;
  S sigma2_;
  S step_s_;
  S inverse_step_;
  S z_m_ = S(0);
};

}  // namespace ehvalve
