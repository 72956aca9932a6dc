// Argument parsing shared by the ehvalve command-line tools: `--name v1 v2 ...` options with a
// declared range of value counts, strict numbers, and bad input reported in one stderr line.
#pragma once
#include <charconv>
#include <cmath>
#include <cstdio>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace ehvalve::cli {

// An option and how many values it takes (0 for a flag).
struct OptionSpec {
  std::string_view name;  // with the leading "--"
  std::size_t min_values;
  std::size_t max_values;
};

inline constexpr std::size_t unbounded = static_cast<std::size_t>(-1);

// The options given on the command line, in order, each with its raw value tokens.
class Options {
 public:
  [[nodiscard]] bool has(std::string_view name) const { return find(name) != nullptr; }
  // The value tokens of an option (empty when it is absent or a flag).
  [[nodiscard]] std::span<const std::string_view> values(std::string_view name) const {
    const auto* e = find(name);
    return e ? std::span<const std::string_view>(e->second) : std::span<const std::string_view>();
  }
  void add(std::string_view name) { entries_.emplace_back(name, std::vector<std::string_view>{}); }
  void add_value(std::string_view value) { entries_.back().second.push_back(value); }

 private:
  using Entry = std::pair<std::string_view, std::vector<std::string_view>>;
  [[nodiscard]] const Entry* find(std::string_view name) const {
    for (const auto& e : entries_)
      if (e.first == name) return &e;
    return nullptr;
  }
  std::vector<Entry> entries_;
};

// A value token is anything that does not start with "--" (so "-0.5" is a value).
[[nodiscard]] inline bool is_option(std::string_view token) { return token.starts_with("--"); }

// Parses `args` against `specs`; on failure returns nothing and one line in `error`.
[[nodiscard]] inline std::optional<Options> parse_options(std::span<char* const> args,
                                                          std::span<const OptionSpec> specs,
                                                          std::string& error) {
  Options out;
  for (std::size_t i = 0; i < args.size();) {
    const std::string_view name = args[i];
    const OptionSpec* spec = nullptr;
    for (const auto& s : specs)
      if (s.name == name) spec = &s;
    if (!spec) {
      error = is_option(name) ? "unknown option '" + std::string(name) + "' (see --help)"
                              : "unexpected value '" + std::string(name) + "' (see --help)";
      return std::nullopt;
    }
    if (out.has(name)) {
      error = "option " + std::string(name) + " given twice";
      return std::nullopt;
    }
    out.add(name);
    std::size_t count = 0;
    for (++i; i < args.size() && !is_option(args[i]) && count < spec->max_values; ++i, ++count)
      out.add_value(args[i]);
    if (count < spec->min_values) {
      error = std::string(name) +
              (spec->min_values == 1
                   ? " needs a value"
                   : " needs at least " + std::to_string(spec->min_values) + " values");
      return std::nullopt;
    }
  }
  return out;
}

// The whole token as a finite number, or nothing ("1e-3" yes; "1e-3x", "nan", "" no).
[[nodiscard]] inline std::optional<double> parse_number(std::string_view text) {
  double v = 0;
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, v);
  if (ec != std::errc() || ptr != end || !std::isfinite(v)) return std::nullopt;
  return v;
}

// The values of option `name` as numbers (an absent option leaves `out` unchanged).
[[nodiscard]] inline bool numbers(const Options& options, std::string_view name,
                                  std::vector<double>& out, std::string& error) {
  if (!options.has(name)) return true;
  out.clear();
  for (std::string_view token : options.values(name)) {
    const auto v = parse_number(token);
    if (!v) {
      error = std::string(name) + ": '" + std::string(token) + "' is not a number";
      return false;
    }
    out.push_back(*v);
  }
  return true;
}

// The single value of option `name` as a number (an absent option leaves `out` unchanged).
[[nodiscard]] inline bool number(const Options& options, std::string_view name, double& out,
                                 std::string& error) {
  std::vector<double> v;
  if (!numbers(options, name, v, error)) return false;
  if (options.has(name)) out = v.front();
  return true;
}

// Prints "tool: message" on stderr and returns the exit status for bad input.
inline int fail(std::string_view tool, std::string_view message) {
  std::fprintf(stderr, "%.*s: %.*s\n", static_cast<int>(tool.size()), tool.data(),
               static_cast<int>(message.size()), message.data());
  return 2;
}

// A number for messages and tables: shortest form that reads back to 6 significant digits.
[[nodiscard]] inline std::string format(double v, int digits = 6) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.*g", digits, v);
  return buffer;
}

// Numbers formatted and separated, for tables ("0.4  0.4  0.04").
template <class Range>
[[nodiscard]] std::string join(const Range& values, std::string_view separator = "  ",
                               int digits = 6) {
  std::string s;
  for (double v : values) {
    if (!s.empty()) s += separator;
    s += format(v, digits);
  }
  return s;
}

// A subcommand of a tool: its name, a one-line summary, its --help text and its run function.
struct Command {
  std::string_view name;
  std::string_view summary;
  const char* help;
  int (*run)(std::span<char* const> args);
};

// The tools' main: `tool <command> [options]`, `tool --help`, `tool <command> --help`; an
// unknown or missing command is bad input (exit 2 with one line on stderr).
inline int run_command_line(std::string_view tool, std::span<const Command> commands, int argc,
                            char** argv) {
  const std::span<char* const> args(argv + 1, argv + argc);
  const auto is_help = [](std::string_view a) { return a == "--help" || a == "-h" || a == "help"; };
  if (args.empty() || is_help(args[0])) {
    std::FILE* out = args.empty() ? stderr : stdout;
    std::fprintf(out, "usage: %.*s <command> [options]   (%.*s <command> --help)\n\n",
                 static_cast<int>(tool.size()), tool.data(), static_cast<int>(tool.size()),
                 tool.data());
    for (const auto& c : commands)
      std::fprintf(out, "  %-10.*s %.*s\n", static_cast<int>(c.name.size()), c.name.data(),
                   static_cast<int>(c.summary.size()), c.summary.data());
    return args.empty() ? 2 : 0;
  }
  for (const auto& c : commands) {
    if (c.name != args[0]) continue;
    for (std::string_view a : args.subspan(1))
      if (a == "--help" || a == "-h") return std::fputs(c.help, stdout) < 0 ? 1 : 0;
    return c.run(args.subspan(1));
  }
  return fail(tool, "unknown command '" + std::string(args[0]) + "' (see --help)");
}

}  // namespace ehvalve::cli
