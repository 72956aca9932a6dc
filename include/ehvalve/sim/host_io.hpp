// Host I/O of the simulations: metrics and sweeps as JSON, traces and spectra as CSV
// (std::to_chars), files written whole or not at all, and a fixed thread pool. Host-side
// (allocates, threads, files).
#pragma once
#include <algorithm>
#include <array>
#include <atomic>
#include <charconv>
#include <cmath>
#include <complex>
#include <concepts>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <system_error>
#include <thread>
#include <type_traits>
#include <vector>

#include <ehvalve/baseline/analog_design.hpp>
#include <ehvalve/baseline/analog_pidd2.hpp>
#include <ehvalve/baseline/tustin_pidd2.hpp>
#include <ehvalve/design/digital_response.hpp>
#include <ehvalve/design/gain_design.hpp>
#include <ehvalve/plant/valve.hpp>
#include <ehvalve/sim/closed_loop.hpp>
#include <ehvalve/sim/experiment.hpp>
#include <ehvalve/sim/json.hpp>
#include <ehvalve/sim/metrics.hpp>
#include <ehvalve/sim/reference.hpp>

namespace ehvalve {

// ---------------------------------------------------------------------------------------------
// Output: JSON and CSV.

inline void write_metrics(JsonWriter& json, const Metrics& metrics) {
  for (const Metric& m : metrics) {
    json.key(m.key);
    if (!m.value)
      json.null();
    else if (m.flag)
      json.value(*m.value > 0.5);
    else
      json.value(*m.value);
  }
}

// The sweep's points [{frequency_hz, magnitude, phase_deg}], the phase unwrapped from the first
// point (so -90° and delay-like lags read directly).
template <std::floating_point S>
void write_sweep_points(JsonWriter& json, const Sweep<S>& sweep) {
  const std::vector<S> phase =
      unwrapped_phase_deg(std::span<const FrequencyPoint<S>>(sweep.points));
  json.key("points").begin_array();
  for (std::size_t i = 0; i < sweep.points.size(); ++i) {
    const FrequencyPoint<S>& p = sweep.points[i];
    const bool ok = p.status == Status::ok;
    json.begin_object().key("frequency_hz").value(double(p.frequency_hz));
    json.key("magnitude").value(ok ? std::optional<double>(double(p.magnitude)) : std::nullopt);
    json.key("phase_deg").value(ok ? std::optional<double>(double(phase[i])) : std::nullopt);
    json.end_object();
  }
  json.end_array();
}

namespace experiments_detail {
// 9 significant digits (%.9g); to_chars, as the report writes millions of them.
inline void append_number(std::string& out, double v) {
  char buffer[32];
  const auto end =
      std::to_chars(buffer, buffer + sizeof buffer, v, std::chars_format::general, 9).ptr;
  out.append(buffer, end);
}
}  // namespace experiments_detail

inline constexpr std::array<std::string_view, 10> trace_columns = {
    "t_s",      "r_m",           "x_m", "y_m", "i_ref_a", "i_a", "v_m_per_s", "peak_speed_m_per_s",
    "dither_a", "coil_voltage_v"};

namespace experiments_detail {
// Formats rows [first, last) of `trace` into `p` (room for 16 characters per number) and returns
// the end: std::to_chars, 9 significant digits, at most 15 characters and a separator each.
template <std::floating_point S>
char* trace_rows(const Trace<S>& trace, std::size_t first, std::size_t last, char* p) {
  constexpr std::size_t cell = 16;
  const std::vector<S>* columns[] = {
      &trace.t_s,      &trace.r_m,           &trace.x_m,       &trace.y_m,
      &trace.i_ref_a,  &trace.i_a,           &trace.v_m_per_s, &trace.peak_speed_m_per_s,
      &trace.dither_a, &trace.coil_voltage_v};
  for (std::size_t k = first; k < last; ++k) {
    for (std::size_t c = 0; c < trace_columns.size(); ++c) {
      p = std::to_chars(p, p + cell - 1, double((*columns[c])[k]), std::chars_format::general, 9)
              .ptr;
      *p++ = c + 1 < trace_columns.size() ? ',' : '\n';
    }
  }
  return p;
}

[[nodiscard]] inline std::string trace_header() {
  std::string out;
  for (std::size_t c = 0; c < trace_columns.size(); ++c) {
    if (c > 0) out += ',';
    out += trace_columns[c];
  }
  return out + '\n';
}
}  // namespace experiments_detail

// One header row (trace_columns) and one row per tick.
template <std::floating_point S>
[[nodiscard]] std::string trace_csv(const Trace<S>& trace) {
  std::string out = experiments_detail::trace_header();
  const std::size_t header = out.size();
  out.resize(header + trace.size() * trace_columns.size() * 16);
  char* end = experiments_detail::trace_rows(trace, 0, trace.size(), out.data() + header);
  out.resize(static_cast<std::size_t>(end - out.data()));
  return out;
}

// Welch PSDs of the residual on the true and the measured position, one row per frequency.
template <std::floating_point S>
[[nodiscard]] std::string spectrum_csv(const Spectrum<S>& true_position,
                                       const Spectrum<S>& measured) {
  std::string out = "frequency_hz,eta_psd_m2_per_hz,eta_measured_psd_m2_per_hz\n";
  const std::size_t n = std::min(true_position.frequency_hz.size(), measured.frequency_hz.size());
  for (std::size_t k = 0; k < n; ++k) {
    experiments_detail::append_number(out, double(true_position.frequency_hz[k]));
    out += ',';
    experiments_detail::append_number(out, double(true_position.density[k]));
    out += ',';
    experiments_detail::append_number(out, double(measured.density[k]));
    out += '\n';
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// Files: nothing half-written is left under its final name.

// Writes `content` to `directory/.tmp-<name>` and renames it to `directory/<name>` (atomic on
// POSIX within one file system); on failure removes the temporary and says why in `error`.
[[nodiscard]] inline bool write_file_atomically(const std::filesystem::path& path,
                                                std::string_view content, std::string& error) {
  const std::filesystem::path tmp = path.parent_path() / (".tmp-" + path.filename().string());
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (out) out.write(content.data(), static_cast<std::streamsize>(content.size()));
    if (out) out.close();
    if (!out) {
      std::error_code ignored;
      std::filesystem::remove(tmp, ignored);
      error = "cannot write " + path.string();
      return false;
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    error = "cannot write " + path.string();
    return false;
  }
  return true;
}

// trace_csv(trace) written as write_file_atomically would, formatted block by block into a
// fixed buffer (the CSV is never whole in memory).
template <std::floating_point S>
[[nodiscard]] bool write_trace_csv_atomically(const std::filesystem::path& path,
                                              const Trace<S>& trace, std::string& error) {
  const std::filesystem::path tmp = path.parent_path() / (".tmp-" + path.filename().string());
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  bool ok = f != nullptr;
  const std::string header = experiments_detail::trace_header();
  if (ok) ok = std::fwrite(header.data(), 1, header.size(), f) == header.size();
  constexpr std::size_t rows = 512;
  std::vector<char> buffer(rows * trace_columns.size() * 16);
  for (std::size_t k = 0; ok && k < trace.size(); k += rows) {
    const char* end =
        experiments_detail::trace_rows(trace, k, std::min(trace.size(), k + rows), buffer.data());
    const auto n = static_cast<std::size_t>(end - buffer.data());
    ok = std::fwrite(buffer.data(), 1, n, f) == n;
  }
  if (f != nullptr) ok = std::fclose(f) == 0 && ok;
  std::error_code ec;
  if (ok) std::filesystem::rename(tmp, path, ec);
  if (!ok || ec) {
    std::filesystem::remove(tmp, ec);
    error = "cannot write " + path.string();
    return false;
  }
  return true;
}

// Creates `directory` (and its parents) and proves it writable with a probe file.
[[nodiscard]] inline bool prepare_directory(const std::filesystem::path& directory,
                                            std::string& error) {
  std::error_code ec;
  std::filesystem::create_directories(directory, ec);
  if (ec || !std::filesystem::is_directory(directory, ec)) {
    error = "cannot create directory " + directory.string();
    return false;
  }
  const std::filesystem::path probe = directory / ".tmp-probe";
  if (!write_file_atomically(probe, "", error)) {
    error = "directory " + directory.string() + " is not writable";
    return false;
  }
  std::filesystem::remove(probe, ec);
  return true;
}

// ---------------------------------------------------------------------------------------------
// A fixed pool: job(i) for i in [0, count) on `workers` threads taking indices in order from one
// counter. Results must depend on i only (write them to slot i), so they do not depend on the
// number of workers.

template <class F>
void parallel_for(std::size_t count, unsigned workers, F&& job) {
  std::atomic<std::size_t> next{0};
  const auto work = [&] {
    for (std::size_t i = next++; i < count; i = next++) job(i);
  };
  std::vector<std::thread> pool;
  const std::size_t extra =
      std::min<std::size_t>(std::max(1U, workers), std::max<std::size_t>(count, 1)) - 1;
  pool.reserve(extra);
  for (std::size_t t = 0; t < extra; ++t) pool.emplace_back(work);
  work();
  for (std::thread& t : pool) t.join();
}

[[nodiscard]] inline unsigned default_workers() noexcept {
  return std::max(1U, std::thread::hardware_concurrency());
}

}  // namespace ehvalve
