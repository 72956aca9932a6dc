// `ehvalve-design predictor` and `ehvalve-design bound`: the EMC state predictor's design
// (docs/MODEL.md §4.2) from complementary eigenvalues, and the bandwidth bound of eqs. 24-29.
#pragma once
#include <array>
#include <cmath>
#include <complex>
#include <cstdio>
#include <numbers>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include <ehvalve/design/predictor_design.hpp>
#include <ehvalve/plant/valve_params.hpp>
#include <ehvalve/sim/json.hpp>

#include "cli_options.hpp"

namespace ehvalve::cli {

namespace detail {

inline constexpr std::string_view tool = design_tool;

// Runs f.template operator()<N>() for the order N = count, if it is supported.
template <class F>
int with_order(std::size_t count, F&& f) {
  switch (count) {
    case 3:
      return f.template operator()<3>();
    case 4:
      return f.template operator()<4>();
    case 5:
      return f.template operator()<5>();
    case 6:
      return f.template operator()<6>();
    case 7:
      return f.template operator()<7>();
    case 8:
      return f.template operator()<8>();
    default:
      return fail(tool, "--gamma needs 3 to 8 values (the order), got " + std::to_string(count));
  }
}

// The design, or one line naming the bad value.
template <std::size_t N>
std::optional<PredictorDesign<double, N>> design_or_report(const std::vector<double>& gamma,
                                                           const std::vector<double>& ld,
                                                           int& status) {
  std::array<double, N> g{};
  std::copy(gamma.begin(), gamma.end(), g.begin());
  std::array<double, N - 3> free{};
  if (!ld.empty() && ld.size() != N - 3) {
    status = fail(tool, "--ld needs " + std::to_string(N - 3) + " value(s) at order " +
                            std::to_string(N) + ", got " + std::to_string(ld.size()));
    return std::nullopt;
  }
  std::copy(ld.begin(), ld.end(), free.begin());
  const auto d = design_predictor<double, N>(g, free);
  if (d.ok()) return d;
  const std::string field = d.validation.field;
  const std::size_t k = std::size_t(field[field.size() - 2] - '0');  // "...[k]"
  if (field.starts_with("complementary")) {
    status = fail(tool, "--gamma value " + format(g[k], 17) + " outside (0, 1]");
  } else {
    const auto range = free_gain_interval(d.c, free, k);
    status = fail(tool, "--ld value " + format(free[k], 17) + " outside its admissible interval [" +
                            format(range.low) + ", " + format(range.high) + "]");
  }
  return std::nullopt;
}

inline std::vector<double> default_frequencies() {
  std::vector<double> f(20);
  for (std::size_t i = 0; i < f.size(); ++i) f[i] = std::pow(5000.0, double(i) / 19.0);
  return f;
}

inline double phase_deg(std::complex<double> v) { return std::arg(v) * 180.0 / std::numbers::pi; }

struct CommonInputs {
  std::vector<double> gamma;
  double tick_s = ValveParams<double>{}.tick_s;
  PredictorRequirements<double> requirements{};
  bool json = false;
};

// What predictor and bound share: --gamma, --tick, --vp-max, --alpha and --json.
struct CommonOptions {
  CommonInputs in;
  CLI::Option* alpha = nullptr;

  void add(CLI::App& c, bool gamma_required) {
    CLI::Option* g = given_once(
        c,
        c.add_option("--gamma", in.gamma,
                     gamma_required
                         ? "complementary eigenvalues gamma_k = 1 - lambda_k, each in [1e-9, 1]; "
                           "their number (3 to 8) is the order: 4 is the paper's (x, v, d, q), 3 "
                           "has no drift state, 5..8 add drift states"
                         : "complementary eigenvalues of the design, in [1e-9, 1] (3 to 8 of "
                           "them); default the paper's 0.4 0.4 0.04 0.04")
            ->check(real(1e-9, 1)));  // below 1e-9, 1 - gamma rounds to 1: a marginal design
    if (gamma_required) g->required();
    c.add_option("--tick", in.tick_s, "control tick T, s (f_max = 1/(2T)); default 100e-6")
        ->check(real(1e-7, 1, false, "s"));
    c.add_option("--vp-max", in.requirements.peak_gain_max,
                 "overshoot bound V_p,max of eq. 24, dimensionless, in (1, 1000]; default 1.25")
        ->check(real(1, 1000, true));
    alpha = c.add_option("--alpha", in.requirements.attenuation,
                         "attenuation alpha of eq. 24 defining f_v, in (0, 1); default 0.1")
                ->check(real(0, 1, true, "", true));
    c.add_flag("--json", in.json, "JSON instead of text");
  }
};

template <std::size_t N>
int report_predictor(const CommonInputs& in, const std::vector<double>& ld,
                     const std::vector<double>& frequencies) {
  int status = 0;
  const auto d = design_or_report<N>(in.gamma, ld, status);
  if (!d) return status;
  const auto& g = d->gains;
  const double f_max = nyquist_frequency_hz(in.tick_s);
  const auto eig = predictor_eigenvalues(g);
  const auto check = check_eq24(d->c, in.tick_s, in.requirements);
  const auto bandwidth = predictor_bandwidth_3db_hz(d->c, in.tick_s);
  // A design whose figures are not finite answers nothing (eq. 24 would "pass" on NaN).
  bool finite = std::isfinite(check.peak.gain) && std::isfinite(g.beta) && std::isfinite(g.l_a) &&
                std::isfinite(g.m_a);
  for (const double c : d->c) finite = finite && std::isfinite(c);
  if (!finite)
    return fail(tool, "the design for --gamma " + join(in.gamma, " ") +
                          " has non-finite coefficients or gains (an eigenvalue too small?)");
  const auto bode = predictor_bode_integral(d->c);
  std::vector<double> c_high_first(d->c.rbegin(), d->c.rend());
  std::vector<double> l_d(g.l_d.begin(), g.l_d.end()), m_d(g.m_d.begin(), g.m_d.end());
  std::vector<Interval<double>> intervals;
  for (std::size_t k = 0; k < N - 3; ++k) intervals.push_back(free_gain_interval(d->c, g.l_d, k));

  if (in.json) {
    JsonWriter j;
    j.begin_object().key("order").value(double(N)).key("tick_s").value(in.tick_s);
    j.key("gamma").numbers(in.gamma).key("c").numbers(c_high_first);
    j.key("gains").begin_object().key("beta").value(g.beta).key("l_a").value(g.l_a);
    if constexpr (N == 4)
      j.key("l_d").value(g.l_d[0]);
    else
      j.key("l_d").numbers(l_d);
    j.key("m_a").value(g.m_a);
    if constexpr (N == 4)
      j.key("m_d").value(g.m_d[0]);
    else
      j.key("m_d").numbers(m_d);
    j.end_object().key("l_d_interval").begin_array();
    for (const auto& r : intervals) j.numbers(std::array<double, 2>{r.low, r.high});
    j.end_array().key("eigenvalues").begin_array();
    for (const auto& e : eig)
      j.begin_object().key("re").value(e.real()).key("im").value(e.imag()).end_object();
    j.end_array();
    j.key("peak_gain")
        .value(check.peak.gain)
        .key("peak_frequency_hz")
        .value(check.peak.frequency_hz);
    j.key("bandwidth_3db_hz");
    bandwidth ? j.value(*bandwidth) : j.null();
    j.key("f_v_hz");
    check.attenuation_frequency_hz ? j.value(*check.attenuation_frequency_hz) : j.null();
    j.key("eq24")
        .begin_object()
        .key("peak_gain_max")
        .value(in.requirements.peak_gain_max)
        .key("alpha")
        .value(in.requirements.attenuation)
        .key("peak_ok")
        .value(check.peak_ok)
        .key("attenuation_below_f_max")
        .value(check.attenuation_ok)
        .key("passes")
        .value(check.passes())
        .end_object();
    j.key("bode_integral")
        .begin_object()
        .key("mean_ln_gain")
        .value(bode.mean_ln_gain)
        .key("ln_c2")
        .value(bode.ln_k_infinity)
        .key("minimum_phase")
        .value(bode.minimum_phase)
        .end_object();
    j.key("response").begin_array();
    for (double f : frequencies) {
      const auto r = predictor_response(d->c, f, in.tick_s);
      j.begin_object().key("frequency_hz").value(f);
      for (const auto& [name, v] : {std::pair{"position", r.position}, std::pair{"rate", r.rate},
                                    std::pair{"acceleration", r.acceleration}})
        j.key(name)
            .begin_object()
            .key("magnitude")
            .value(std::abs(v))
            .key("phase_deg")
            .value(phase_deg(v))
            .end_object();
      j.end_object();
    }
    j.end_array().end_object();
    std::printf("%s\n", j.str().c_str());
    return 0;
  }

  std::printf("EMC state predictor, order %zu, tick %s s (f_max %s Hz)\n", N,
              format(in.tick_s).c_str(), format(f_max).c_str());
  std::printf("  complementary eigenvalues gamma  %s\n", join(in.gamma).c_str());
  std::printf("  coefficients c_%zu .. c_0         %s\n", N - 1, join(c_high_first).c_str());
  std::printf("  gains   beta %s   l_a %s   m_a %s\n", format(g.beta).c_str(),
              format(g.l_a).c_str(), format(g.m_a).c_str());
  for (std::size_t k = 0; k < N - 3; ++k)
    std::printf("          l_d[%zu] %s   m_d[%zu] %s   (l_d[%zu] admissible in [%s, %s])\n", k,
                format(l_d[k]).c_str(), k, format(m_d[k]).c_str(), k,
                format(intervals[k].low).c_str(), format(intervals[k].high).c_str());
  std::string eigs;
  for (const auto& e : eig) {
    if (!eigs.empty()) eigs += "  ";
    eigs += format(e.real());
    if (std::abs(e.imag()) > 0) {
      if (e.imag() > 0) eigs += '+';
      eigs += format(e.imag(), 2);
      eigs += 'j';
    }
  }
  std::printf("  eigenvalues of A                 %s\n", eigs.c_str());
  std::printf("  peak |V_px|                      %s at %s Hz  (<= V_p,max %s: %s)\n",
              format(check.peak.gain).c_str(), format(check.peak.frequency_hz).c_str(),
              format(in.requirements.peak_gain_max).c_str(), check.peak_ok ? "pass" : "FAIL");
  std::printf("  -3 dB bandwidth                  %s\n",
              bandwidth ? (format(*bandwidth) + " Hz").c_str() : "none below f_max");
  if (check.attenuation_frequency_hz)
    std::printf("  f_v (|V_px| <= %s above it)     %s Hz = %s f_max\n",
                format(in.requirements.attenuation).c_str(),
                format(*check.attenuation_frequency_hz).c_str(),
                format(*check.attenuation_frequency_hz / f_max, 4).c_str());
  else
    std::printf("  f_v (|V_px| <= %s above it)     none: |V_px(f_max)| > %s  (FAIL)\n",
                format(in.requirements.attenuation).c_str(),
                format(in.requirements.attenuation).c_str());
  std::printf("  eq. 24                           %s\n", check.passes() ? "pass" : "FAIL");
  std::printf("  Bode integral (eq. 25)           mean ln|V_px| = %s, ln c_%zu = %s%s\n",
              format(bode.mean_ln_gain, 9).c_str(), N - 2, format(bode.ln_k_infinity, 9).c_str(),
              bode.minimum_phase ? "" : "  (numerator zeros outside the unit circle: not equal)");
  std::printf("\n  %12s  %10s %9s  %10s %9s  %10s %9s\n", "frequency_Hz", "|V_px|", "deg", "|V_pv|",
              "deg", "|V_pa|", "deg");
  for (double f : frequencies) {
    const auto r = predictor_response(d->c, f, in.tick_s);
    std::printf("  %12s  %10s %9.2f  %10s %9.2f  %10s %9.2f\n", format(f).c_str(),
                format(std::abs(r.position), 5).c_str(), phase_deg(r.position),
                format(std::abs(r.rate), 5).c_str(), phase_deg(r.rate),
                format(std::abs(r.acceleration), 5).c_str(), phase_deg(r.acceleration));
  }
  return 0;
}

template <std::size_t N>
int report_bound(const CommonInputs& in) {
  int status = 0;
  const auto d = design_or_report<N>(in.gamma, {}, status);
  if (!d) return status;
  const double vp = in.requirements.peak_gain_max, alpha = in.requirements.attenuation;
  const auto bode = predictor_bode_integral(d->c);
  // Without the minimum-phase premise the integral, not ln K_inf, is what the bound constrains.
  const double k_infinity = bode.minimum_phase ? d->c[N - 2] : std::exp(bode.mean_ln_gain);
  const double nu_exact = bandwidth_ratio_lower_bound(k_infinity, vp, alpha);
  const auto nu_paper = paper_heuristic_bandwidth_ratio(vp, alpha);
  const auto fv = predictor_attenuation_frequency_hz(d->c, in.tick_s, alpha);
  const double f_max = nyquist_frequency_hz(in.tick_s);
  const double nu_design = fv ? *fv / f_max : std::numeric_limits<double>::quiet_NaN();
  if (!(nu_exact > 0 && nu_exact <= 1))
    return fail(tool, "the bound nu >= " + format(nu_exact, 3) + " is not meaningful for --alpha " +
                          format(alpha) + " and --vp-max " + format(vp) +
                          " (it must lie in (0, 1])");

  if (in.json) {
    JsonWriter j;
    j.begin_object().key("vp_max").value(vp).key("alpha").value(alpha).key("gamma").numbers(
        in.gamma);
    j.key("exact_bound")
        .begin_object()
        .key("nu_min")
        .value(nu_exact)
        .key("k_infinity")
        .value(k_infinity)
        .key("minimum_phase")
        .value(bode.minimum_phase)
        .end_object();
    j.key("paper_heuristic_eq29").begin_object().key("nu_min");
    nu_paper ? j.value(*nu_paper) : j.null();
    j.key("k_infinity_at_design_nu").value(paper_heuristic_k_infinity(nu_design)).end_object();
    j.key("design_nu").value(nu_design).key("design_f_v_hz").value(fv ? *fv : nu_design);
    j.end_object();
    std::printf("%s\n", j.str().c_str());
    return 0;
  }
  std::printf("Bandwidth ratio nu = f_v/f_max for V_p,max %s, alpha %s, gamma %s\n",
              format(vp).c_str(), format(alpha).c_str(), join(in.gamma, " ").c_str());
  std::printf("  exact bound (eqs. 24-25)             nu >= %s   (K_inf = %s%s)\n",
              format(nu_exact, 4).c_str(), format(k_infinity).c_str(),
              bode.minimum_phase ? " = c_{N-2}" : ", from the Bode integral: not minimum phase");
  std::printf(
      "  paper's heuristic (eq. 29, rho <= 1)  nu >= %s   (assumes K_inf ~ (pi nu)^2, eq. 27)\n",
      nu_paper ? format(*nu_paper, 4).c_str() : "none in (0, 1]");
  if (fv)
    std::printf(
        "  this design                           nu  = %s   (f_v %s Hz; the heuristic's K_inf "
        "there: %s)\n",
        format(nu_design, 4).c_str(), format(*fv).c_str(),
        format(paper_heuristic_k_infinity(nu_design), 3).c_str());
  else
    std::printf("  this design                           |V_px| > alpha at f_max: no f_v\n");
  return 0;
}

}  // namespace detail

struct PredictorCommand {
  detail::CommonOptions common;
  std::vector<double> ld, frequencies;
  CLI::Option* freq_option = nullptr;
  int result = 0;

  void add(CLI::App& app) {
    CLI::App* c = app.add_subcommand(
        "predictor", "EMC state predictor from complementary eigenvalues (eqs. 13-30)");
    c->footer(R"(
The EMC state predictor (eqs. 13-30) designed from its complementary eigenvalues gamma_k =
1 - lambda_k: gains, characteristic coefficients c_k, eigenvalues of the state matrix, peak gain,
-3 dB bandwidth, f_v and the eq. 24 checks, both sides of the discrete Bode integral (eq. 25) and
the responses V_px, V_pv, V_pa (eq. 23). V_pv is per tick (m/tick per m), V_pa per tick^2.
Eigenvalues are computed from the state matrix: a double root splits numerically by about 1e-8.
--json keys: order, tick_s, gamma, c ([c_{N-1}..c_0]), gains {beta, l_a, l_d, m_a, m_d} (l_d,
m_d numbers at order 4, arrays otherwise), l_d_interval, eigenvalues [{re, im}], peak_gain,
peak_frequency_hz, bandwidth_3db_hz, f_v_hz, eq24 {...}, bode_integral {mean_ln_gain, ln_c2,
minimum_phase} (ln_c2 is ln c_{N-2}, K_inf), response [{frequency_hz, position, rate,
acceleration: {magnitude, phase_deg}}]. A value that does not exist (no -3 dB point below
f_max, say) is null.
)");
    common.add(*c, true);
    given_once(
        *c,
        c->add_option("--ld", ld,
                      "the free gain(s) l_d, one per drift state (order - 3), in 1/tick^2 per m of "
                      "model error; default 0. Each must lie in its admissible interval (printed), "
                      "the paper's [c1 - beta*l_a, c0/beta] at order 4")
            ->check(finite()));
    freq_option = c->add_option("--freq", frequencies,
                                "frequencies for the responses, Hz, in (0, f_max]; default 20 "
                                "log-spaced from 1 Hz to f_max")
                      ->check(real(0, 1e6, true, "Hz"));
    c->callback([this] { result = run(); });
  }

  [[nodiscard]] int run() const {
    const detail::CommonInputs& in = common.in;
    const double f_max = nyquist_frequency_hz(in.tick_s);
    std::vector<double> f = frequencies;
    if (freq_option->count() == 0) {
      f = detail::default_frequencies();
      std::erase_if(f, [&](double x) { return x > f_max; });  // the defaults stop at f_max
    }
    for (std::size_t i = 0; i < f.size(); ++i)
      if (!(f[i] <= f_max))
        return fail(detail::tool, "--freq: value " + freq_option->results()[i] +
                                      " is above f_max = " + format(f_max) + " Hz");
    return detail::with_order(in.gamma.size(), [&]<std::size_t N>() {
      if constexpr (N == 3) {
        if (!ld.empty()) return fail(detail::tool, "--ld: order 3 has no free gain");
      }
      return detail::report_predictor<N>(in, ld, f);
    });
  }
};

struct BoundCommand {
  detail::CommonOptions common;
  int result = 0;

  void add(CLI::App& app) {
    CLI::App* c = app.add_subcommand(
        "bound", "smallest bandwidth ratio f_v/f_max the Bode integral allows (eqs. 24-29)");
    c->footer(R"(
The smallest bandwidth ratio nu = f_v/f_max (f_v: |V_px| <= alpha above it, f_max = 1/(2T))
that the discrete Bode integral allows for a design (eqs. 24-29, exact):
  nu >= (ln K_inf - ln alpha) / (ln V_p,max - ln alpha),  K_inf = c2 for the paper's order,
beside the paper's heuristic of eq. 29, rho(nu) <= 1, which assumes K_inf ~ (pi nu)^2 (eq. 27)
and does not depend on the design at all.
)");
    const auto paper = paper_complementary_eigenvalues<double>();
    common.in.gamma.assign(paper.begin(), paper.end());
    common.add(*c, false);
    c->callback([this] { result = run(); });
  }

  [[nodiscard]] int run() const {
    return detail::with_order(common.in.gamma.size(),
                              [&]<std::size_t N>() { return detail::report_bound<N>(common.in); });
  }
};

}  // namespace ehvalve::cli
