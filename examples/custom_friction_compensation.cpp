// A user's own block in the digital controller, without touching include/: a Coulomb-plus-viscous
// friction compensation written here replaces the library's Stribeck-curve one in the default
// composition (dither for the dead band, flow-force feedforward, order-4 predictor). The program
// designs both controllers for the nominal valve, runs each in closed loop against the simulated
// valve (70 % triangle at 10 Hz, 20 bar, regulated coil) and prints the tracking figures; it exits
// non-zero if the user's controller does not track plausibly.
#include <cmath>
#include <cstdio>
#include <span>

#include <ehvalve/design/gain_design.hpp>
#include <ehvalve/plant/valve.hpp>
#include <ehvalve/sim/closed_loop.hpp>
#include <ehvalve/sim/metrics.hpp>
#include <ehvalve/sim/reference.hpp>

namespace {
using S = double;

// i = i_c·sat(ṙ_x/v_s) + c_v·ṙ_x, from the law's per-tick inputs (ṙ_x·T in m/tick).
struct CoulombViscousParams {
  S current_a = S(0);                  // i_c = F_c/φ, A
  S velocity_scale_m_per_s = S(1e-4);  // v_s of the smooth sign
  S viscous_current_a_s_per_m = S(0);  // c_v = (viscous friction)/φ, A·s/m

  [[nodiscard]] constexpr ehvalve::Validation validate() const noexcept {
    if (!ehvalve::is_finite(current_a) || current_a < S(0))
      return ehvalve::reject(ehvalve::Status::out_of_range, "current_a");
    if (!(velocity_scale_m_per_s > S(0)))
      return ehvalve::reject(ehvalve::Status::out_of_range, "velocity_scale_m_per_s");
    if (!ehvalve::is_finite(viscous_current_a_s_per_m))
      return ehvalve::reject(ehvalve::Status::not_finite, "viscous_current_a_s_per_m");
    return {};
  }
};

class CoulombViscousCompensation {
 public:
  using Params = CoulombViscousParams;
  // Its parameters in the controller's: params.law.coulomb_viscous.
  struct Slot {
    Params coulomb_viscous{};
    [[nodiscard]] constexpr const Params& params() const noexcept { return coulomb_viscous; }
  };

  // The tick folded in once: the rate arrives in m/tick.
  constexpr CoulombViscousCompensation(const Params& p, S tick_s) noexcept
      : current_a_(p.current_a),
        inverse_scale_per_tick_(S(1) / (p.velocity_scale_m_per_s * tick_s)),
        viscous_a_per_m_per_tick_(p.viscous_current_a_s_per_m / tick_s) {}

  [[nodiscard]] constexpr S current_a(const ehvalve::Pidd2Inputs<S>& in) const noexcept {
    const S rate = in.reference_rate_m_per_tick;
    return current_a_ * ehvalve::smooth_saturation(rate * inverse_scale_per_tick_) +
           viscous_a_per_m_per_tick_ * rate;
  }

 private:
  S current_a_, inverse_scale_per_tick_, viscous_a_per_m_per_tick_;
};

static_assert(ehvalve::CurrentCompensation<CoulombViscousCompensation, S>);

using UserController =
    ehvalve::PositionController<S, 4, ehvalve::DitherCompensation<S>, CoulombViscousCompensation,
                                ehvalve::FlowForceCompensation<S>>;

template <class Controller>
ehvalve::Tracking<S> run(Controller controller, const ehvalve::ValveParams<S>& valve) {
  ehvalve::ValvePlant<S> plant(valve, 7);
  plant.reset_at(S(0));
  const auto r = ehvalve::Reference<S>::from_stroke(ehvalve::Waveform::triangle, S(0.7), S(10),
                                                    valve.spool.max_position_m);
  const auto t = ehvalve::simulate<S>(plant, controller, r, 6000);  // 0.6 s
  return ehvalve::tracking(std::span<const S>(t.r_m), std::span<const S>(t.x_m), valve.tick_s,
                           S(0.1));
}

void print(const char* name, const ehvalve::Tracking<S>& t) {
  std::printf("%-32s delay %.3f ms, max error %.1f um, rms error %.1f um\n", name,
              t.delay.delay_s * 1e3, t.residual.max_abs * 1e6, t.residual.rms * 1e6);
}
}  // namespace

int main() {
  const auto valve = ehvalve::ValveParams<S>{};  // the nominal valve, as its datasheet gives it
  // The library designs every block it knows in the composition; the user's block is set here,
  // from the same datasheet values (Coulomb friction over φ).
  auto params = ehvalve::make_digital_controller_params<UserController>(valve);
  params.law.coulomb_viscous.current_a =
      valve.friction.coulomb_n / valve.spool.force_per_current_n_per_a;
  if (const auto v = params.validate(); !v) {
    std::printf("the user's controller is invalid: %s\n", v.field);
    return 1;
  }
  const auto user = run(UserController(params), valve);
  const auto library = run(ehvalve::make_digital_controller(valve), valve);
  print("library friction compensation:", library);
  print("user friction compensation:", user);
  // Plausible: tracks within the README's accuracy class and about as fast as the default.
  const bool plausible =
      std::isfinite(user.residual.rms) && user.residual.rms < 50e-6 && user.delay.delay_s < 3e-3;
  return plausible ? 0 : 1;
}
