// The spread of a Monte Carlo study: ranges over valve fields (key paths of sim/valve_fields.hpp)
// and a few named factors, the sampled valve, samples drawn by (seed, index), corners, and the
// slices of a sharded study. Host-side.
#pragma once
#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <concepts>
#include <cstdint>
#include <cstdio>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <ehvalve/plant/noise.hpp>
#include <ehvalve/sim/experiments.hpp>
#include <ehvalve/sim/json.hpp>
#include <ehvalve/sim/valve_fields.hpp>

namespace ehvalve {

// ---------------------------------------------------------------------------------------------
// The spread and its samples.

// How a spread value acts on the valve: a field set to it (a key path of sim/valve_fields.hpp, or
// a name below for the classic ones), or a factor on the base valve's fields.
enum class SpreadAction : unsigned char {
  set,
  friction_scale,
  mass_scale,
  spring_scale,
  pressure_bar
};

// The named values besides the key paths. friction_scale multiplies F_c, F_st and sigma2 (as the
// friction-x10 fault does); mass_scale multiplies m at a fixed spring K (f_o moves);
// spring_scale multiplies K at a fixed mass (f_o times its square root); pressure_bar sets dp.
struct SpreadName {
  std::string_view name;
  std::string_view path;  // the field it sets (SpreadAction::set), empty for a factor
  SpreadAction action;
};

inline constexpr std::array<SpreadName, 7> spread_names = {{
    {"lag_time_constant_s", "hysteresis.lag_time_constant_s", SpreadAction::set},
    {"dead_band_width_a", "hysteresis.dead_band_width_a", SpreadAction::set},
    {"sensor_gain_error", "sensor.gain_error", SpreadAction::set},
    {"friction_scale", "", SpreadAction::friction_scale},
    {"mass_scale", "", SpreadAction::mass_scale},
    {"spring_scale", "", SpreadAction::spring_scale},
    {"pressure_bar", "", SpreadAction::pressure_bar},
}};

// One value of the spread, uniform in [low, high] (low == high fixes it). `name` is a spread
// name or a key path; `label` the static text validation names.
template <std::floating_point S>
struct SpreadRange {
  std::string name;
  S low = S(0);
  S high = S(0);
};

// What a spread name does: the action and the key path it sets (nothing for an unknown name).
struct ResolvedSpread {
  SpreadAction action = SpreadAction::set;
  std::string_view path;  // static storage (the table's or spread_names'), "" for a factor
  std::string_view name;  // static storage
};

template <std::floating_point S>
[[nodiscard]] std::optional<ResolvedSpread> resolve_spread(std::string_view name) {
  for (const SpreadName& n : spread_names)
    if (n.name == name) return ResolvedSpread{n.action, n.path, n.name};
  std::string_view path = name;
  if (const std::size_t open = name.find('['); open != std::string_view::npos)
    path = name.substr(0, open);
  const ValveField<S>* f = find_valve_field<S>(path);
  if (f == nullptr) return std::nullopt;
  ValveParams<S> probe;
  if (valve_number(probe, name) == nullptr) return std::nullopt;  // a count, or a bad index
  return ResolvedSpread{SpreadAction::set, name, f->path};
}

// The default spread (README, Monte Carlo) for the plant's inner loop: tau_a, dead band, dK_s,
// friction, mass, dp, then Stribeck velocity, phi, spring, in this order, so a sample's first six
// values are drawn as before the others were added. Then what acts on the inner loop the plant
// runs: on the regulated coil (the default) the coil's temperature (R(ϑ) = R_20·(1 + α·(ϑ -
// 20 °C)), docs/MODEL.md §2.1: -20 to 100 °C is R_20 -16 % to +31 %), the bias current, the coil's
// inductance (L ±20 %) and its supply U_s; on eq. 1's ideal loop, whose only parameter is its
// delay, the current delay and the bias current. The bias current keeps its place (its draws
// are the same in both), the coil's R, L and U_s stay unknown to the regulator (designed at R̂,
// L̂, U_s of the design valve).
template <std::floating_point S>
[[nodiscard]] std::vector<SpreadRange<S>> default_spread_ranges(
    InnerLoop inner_loop = InnerLoop::regulated_coil) {
  std::vector<SpreadRange<S>> r = {{"lag_time_constant_s", S(1e-3), S(2e-3)},
                                   {"dead_band_width_a", S(0.2), S(0.4)},
                                   {"sensor_gain_error", S(-0.05), S(0.05)},
                                   {"friction_scale", S(0.5), S(2)},
                                   {"mass_scale", S(0.8), S(1.2)},
                                   {"pressure_bar", S(20), S(100)},
                                   {"friction.stribeck_velocity_m_per_s", S(2.5e-3), S(10e-3)},
                                   {"spool.force_per_current_n_per_a", S(31.5), S(38.5)},
                                   {"spring_scale", S(0.8), S(1.2)}};
  if (inner_loop == InnerLoop::ideal) {
    r.push_back({"current.delay_s", S(0.1e-3), S(0.3e-3)});
    r.push_back({"spool.bias_current_a", S(1.35), S(1.65)});
  } else {
    r.push_back({"coil.temperature_c", S(-20), S(100)});
    r.push_back({"spool.bias_current_a", S(1.35), S(1.65)});
    r.push_back({"coil.inductance_h", S(16e-3), S(24e-3)});
    r.push_back({"coil.supply_v", S(20), S(30)});
  }
  return r;
}

// One valve of the spread: a value per range of the spread, in its order.
template <std::floating_point S>
struct ValveSample {
  std::vector<S> values;
};

template <std::floating_point S>
struct MonteCarloSpread {
  // The default spread for the regulated coil; for a given inner loop,
  // default_spread<S>(valve.inner_loop).
  std::vector<SpreadRange<S>> ranges = default_spread_ranges<S>();

  // The spread of zero width at `sample`'s values.
  [[nodiscard]] MonteCarloSpread at(const ValveSample<S>& sample) const {
    MonteCarloSpread out = *this;
    for (std::size_t k = 0; k < ranges.size() && k < sample.values.size(); ++k)
      out.ranges[k].low = out.ranges[k].high = sample.values[k];
    return out;
  }

  // Sets (or adds) the range of `name`; false for an unknown name (spread unchanged).
  [[nodiscard]] bool set(std::string_view name, S low, S high) {
    if (!resolve_spread<S>(name)) return false;
    for (SpreadRange<S>& r : ranges) {
      if (r.name == name) {
        r.low = low;
        r.high = high;
        return true;
      }
    }
    ranges.push_back({std::string(name), low, high});
    return true;
  }

  [[nodiscard]] const SpreadRange<S>* find(std::string_view name) const {
    for (const SpreadRange<S>& r : ranges)
      if (r.name == name) return &r;
    return nullptr;
  }

  // Names the first value that is unknown, not finite or whose low is above its high; the valves
  // are checked by valid_for().
  [[nodiscard]] Validation validate() const {
    for (const SpreadRange<S>& r : ranges) {
      const auto resolved = resolve_spread<S>(r.name);
      if (!resolved) return reject(Status::not_supported, "spread name");
      const char* label = resolved->name.data();
      if (!is_finite(r.low) || !is_finite(r.high)) return reject(Status::not_finite, label);
      if (r.low > r.high) return reject(Status::out_of_range, label);
    }
    return {};
  }

  // validate(), then the two extreme valves (each value monotone in its field, so every sample
  // lies between them) by ValveParams::validate(), which names the valve's field.
  [[nodiscard]] Validation valid_for(const ValveParams<S>& base) const;

  [[nodiscard]] ValveSample<S> lows() const {
    ValveSample<S> s;
    for (const SpreadRange<S>& r : ranges) s.values.push_back(r.low);
    return s;
  }
  [[nodiscard]] ValveSample<S> highs() const {
    ValveSample<S> s;
    for (const SpreadRange<S>& r : ranges) s.values.push_back(r.high);
    return s;
  }
};

// The default spread for a plant on `inner_loop` (default_spread_ranges): what MonteCarloStudy's
// spread and `ehvalve-sim montecarlo` start from.
template <std::floating_point S>
[[nodiscard]] MonteCarloSpread<S> default_spread(InnerLoop inner_loop) {
  return MonteCarloSpread<S>{default_spread_ranges<S>(inner_loop)};
}

// The sample's value of `name`, or nothing.
template <std::floating_point S>
[[nodiscard]] std::optional<S> sample_value(const MonteCarloSpread<S>& spread,
                                            const ValveSample<S>& s, std::string_view name) {
  for (std::size_t k = 0; k < spread.ranges.size() && k < s.values.size(); ++k)
    if (spread.ranges[k].name == name) return s.values[k];
  return std::nullopt;
}

// The sample's dp in bar (the base valve's when the spread does not name it).
template <std::floating_point S>
[[nodiscard]] S sample_pressure_bar(const MonteCarloSpread<S>& spread, const ValveSample<S>& s,
                                    const ValveParams<S>& base) {
  if (const auto bar = sample_value(spread, s, "pressure_bar")) return *bar;
  if (const auto pa = sample_value(spread, s, "flow.pressure_drop_pa")) return *pa / S(1e5);
  return base.flow.pressure_drop_pa / S(1e5);
}

// `base` with the sample's values: fields set first (in the spread's order), then the factors.
template <std::floating_point S>
[[nodiscard]] ValveParams<S> sampled_valve(const ValveParams<S>& base,
                                           const MonteCarloSpread<S>& spread,
                                           const ValveSample<S>& s) {
  ValveParams<S> v = base;
  const std::size_t n = std::min(spread.ranges.size(), s.values.size());
  for (int pass = 0; pass < 2; ++pass) {
    for (std::size_t k = 0; k < n; ++k) {
      const auto r = resolve_spread<S>(spread.ranges[k].name);
      if (!r) continue;
      const S x = s.values[k];
      const bool factor = r->action != SpreadAction::set && r->action != SpreadAction::pressure_bar;
      if (factor != (pass == 1)) continue;
      switch (r->action) {
        case SpreadAction::set:
          if (S* field = valve_number(v, r->path)) *field = x;
          break;
        case SpreadAction::pressure_bar:
          v.flow.pressure_drop_pa = x * S(1e5);
          break;
        case SpreadAction::friction_scale:
          v.friction.coulomb_n *= x;
          v.friction.stiction_n *= x;
          v.friction.viscous_n_s_per_m *= x;
          break;
        case SpreadAction::mass_scale:
          v.spool.mass_kg *= x;
          v.spool.natural_frequency_hz /= std::sqrt(x);  // K = m (2 pi f_o)^2 kept
          break;
        case SpreadAction::spring_scale:
          v.spool.natural_frequency_hz *= std::sqrt(x);  // K times x at the same mass
          break;
      }
    }
  }
  return v;
}

template <std::floating_point S>
Validation MonteCarloSpread<S>::valid_for(const ValveParams<S>& base) const {
  if (const Validation v = validate(); !v) return v;
  if (const Validation v = sampled_valve(base, *this, lows()).validate(); !v) return v;
  return sampled_valve(base, *this, highs()).validate();
}

// Sample `index` of the spread for `seed`: its own stream, so it depends on (seed, index) only,
// never on the order, the number of workers or the shard.
template <std::floating_point S>
[[nodiscard]] ValveSample<S> draw_sample(const MonteCarloSpread<S>& spread, std::uint64_t seed,
                                         std::size_t index) {
  Noise<S> rng(stream_seed(experiment_seed(seed, "montecarlo sample"), index));
  ValveSample<S> s;
  for (const SpreadRange<S>& r : spread.ranges) {
    const S u = rng.uniform();
    s.values.push_back(r.low + (r.high - r.low) * u);
  }
  return s;
}

template <std::floating_point S>
[[nodiscard]] std::vector<ValveSample<S>> draw_samples(const MonteCarloSpread<S>& spread,
                                                       std::uint64_t seed, std::size_t count,
                                                       std::size_t first = 0) {
  std::vector<ValveSample<S>> out;
  out.reserve(count);
  for (std::size_t i = 0; i < count; ++i) out.push_back(draw_sample(spread, seed, first + i));
  return out;
}

// Every corner of the spread: 2^d samples over the d values of non-zero width, bit j of the
// corner's index choosing the high end of the j-th of them.
template <std::floating_point S>
[[nodiscard]] std::vector<ValveSample<S>> corner_samples(const MonteCarloSpread<S>& spread) {
  std::vector<std::size_t> free;
  for (std::size_t k = 0; k < spread.ranges.size(); ++k)
    if (spread.ranges[k].low < spread.ranges[k].high) free.push_back(k);
  std::vector<ValveSample<S>> out(std::size_t{1} << free.size(), spread.lows());
  for (std::size_t c = 0; c < out.size(); ++c)
    for (std::size_t j = 0; j < free.size(); ++j)
      if ((c >> j) & 1U) out[c].values[free[j]] = spread.ranges[free[j]].high;
  return out;
}

// The slice [first, first + count) of `total` samples that shard `k` of `n` (1-based) runs:
// contiguous, disjoint, covering all.
struct Shard {
  std::size_t first = 0;
  std::size_t count = 0;
};
[[nodiscard]] constexpr Shard shard_slice(std::size_t total, std::size_t k,
                                          std::size_t n) noexcept {
  const std::size_t lo = total * (k - 1) / n, hi = total * k / n;
  return {lo, hi - lo};
}

}  // namespace ehvalve
