// Status values shared by every block: how a design, a parameter set or a measurement is judged,
// without exceptions (firmware builds have none).
#pragma once
#include <cstdint>

namespace ehvalve {

// Why something was rejected; `ok` means accepted.
enum class Status : std::uint8_t {
  ok = 0,
  out_of_range,   // a parameter outside its physical or admissible range
  not_finite,     // a NaN or an infinity
  unstable,       // a design whose eigenvalues leave the admissible region
  not_supported,  // a combination the block does not implement
};

// The verdict of a `validate()` call: the status and the name of the first bad field
// (a string literal with static storage, or nullptr when the status is ok).
struct Validation {
  Status status = Status::ok;
  const char* field = nullptr;

  [[nodiscard]] constexpr bool ok() const noexcept { return status == Status::ok; }
  [[nodiscard]] constexpr explicit operator bool() const noexcept { return ok(); }
};

// Shorthand for validators: `return reject(Status::out_of_range, "mass_kg");`.
[[nodiscard]] constexpr Validation reject(Status status, const char* field) noexcept {
  return Validation{status, field};
}

[[nodiscard]] constexpr const char* to_string(Status status) noexcept {
  switch (status) {
    case Status::ok:
      return "ok";
    case Status::out_of_range:
      return "out of range";
    case Status::not_finite:
      return "not finite";
    case Status::unstable:
      return "unstable";
    case Status::not_supported:
      return "not supported";
  }
  return "unknown";
}

}  // namespace ehvalve
