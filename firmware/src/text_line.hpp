// A fixed-capacity line of text with integer fields: the scenario's output, the same on the
// target and on the host (no printf, no heap; floats are printed as rounded integers of small
// units, so the text does not depend on any C library's float formatting).
#pragma once
#include <cstddef>
#include <cstdint>

namespace fw {

class TextLine {
 public:
  TextLine& text(const char* s) noexcept {
    while (*s != '\0') put(*s++);
    return *this;
  }

  TextLine& integer(std::int32_t value) noexcept {
    char digits[10];
    std::size_t count = 0;
    // Work on the negative magnitude, which also holds INT32_MIN.
    std::int32_t rest = value < 0 ? value : -value;
    do {
      digits[count++] = static_cast<char>('0' - rest % 10);
      rest /= 10;
    } while (rest != 0);
    if (value < 0) put('-');
    while (count > 0) put(digits[--count]);
    return *this;
  }

  // " name=value" with value the nearest integer to quantity·scale, saturated to 32 bits (a
  // float to 64-bit conversion would pull in libgcc's soft-double helpers).
  TextLine& field(const char* name, float quantity, float scale) noexcept {
    constexpr float limit = 2147483520.0f;  // the largest float below 2^31
    float rounded = quantity * scale;
    rounded = rounded >= 0.0f ? rounded + 0.5f : rounded - 0.5f;
    if (!(rounded > -limit)) rounded = -limit;  // also NaN
    if (rounded > limit) rounded = limit;
    return text(" ").text(name).text("=").integer(static_cast<std::int32_t>(rounded));
  }

  // The NUL-terminated text, ending in a newline; the line is then empty again.
  const char* finish() noexcept {
    put('\n');
    buffer_[length_] = '\0';
    length_ = 0;
    return buffer_;
  }

 private:
  static constexpr std::size_t capacity = 160;

  void put(char c) noexcept {
    if (length_ + 1 < capacity) buffer_[length_++] = c;  // truncates rather than overflows
  }

  char buffer_[capacity];
  std::size_t length_ = 0;
};

}  // namespace fw
