// ARM semihosting (the debugger's or the emulator's console and exit code), the only output of the
// image: newlib's printf would pull in malloc and _sbrk. On hardware without a debugger attached,
// bkpt 0xAB faults: this layer is for the emulator and bench runs.
#pragma once
#include <cstdint>

namespace fw::semihosting {

inline constexpr std::uint32_t sys_write0 = 0x04;  // print a NUL-terminated string
inline constexpr std::uint32_t sys_exit = 0x18;    // stop; r1 holds the reason on AArch32
inline constexpr std::uint32_t adp_stopped_application_exit = 0x20026;  // QEMU exits 0
inline constexpr std::uint32_t adp_stopped_run_time_error = 0x20023;    // QEMU exits 1

inline std::uint32_t call(std::uint32_t operation, const void* argument) noexcept {
  register std::uint32_t r0 asm("r0") = operation;
  register const void* r1 asm("r1") = argument;
  asm volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
  return r0;
}

inline void write0(const char* text) noexcept { call(sys_write0, text); }

// Ends the run: success makes qemu-system-arm exit 0, anything else exits 1.
[[noreturn]] inline void exit(bool success) noexcept {
  const std::uintptr_t reason = success ? adp_stopped_application_exit : adp_stopped_run_time_error;
  call(sys_exit, reinterpret_cast<const void*>(reason));
  for (;;) {
  }
}

}  // namespace fw::semihosting
