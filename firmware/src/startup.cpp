// Reset handler and vector table of a bare-metal Cortex-M4F: enable the FPU, copy .data, clear
// .bss, run the static constructors, call main() and report its verdict over semihosting.
#include <cstdint>

#include "semihosting.hpp"

extern "C" {
// Defined by the linker script.
extern std::uint32_t __data_start[], __data_end[], __data_load[], __bss_start[], __bss_end[];
extern std::uint32_t __stack_top[];
extern void (*__init_array_start[])();
extern void (*__init_array_end[])();

int main();
[[noreturn]] void Reset_Handler() noexcept;
[[noreturn]] void Fault_Handler() noexcept;
}

namespace {
// System Control Block: CPACR grants access to the coprocessors CP10/CP11 (the FPU).
volatile std::uint32_t& cpacr = *reinterpret_cast<volatile std::uint32_t*>(0xE000ED88u);
constexpr std::uint32_t cp10_cp11_full_access = 0xFu << 20;
}  // namespace

void Reset_Handler() noexcept {
  // Before any floating-point instruction: without it the first one raises a UsageFault.
  cpacr = cpacr | cp10_cp11_full_access;
  asm volatile("dsb\n\tisb" ::: "memory");

  const std::uint32_t* source = __data_load;
  for (std::uint32_t* word = __data_start; word < __data_end; ++word) *word = *source++;
  for (std::uint32_t* word = __bss_start; word < __bss_end; ++word) *word = 0;
  for (auto* constructor = __init_array_start; constructor < __init_array_end; ++constructor)
    (*constructor)();

  fw::semihosting::exit(main() == 0);
}

// Any fault or unexpected exception ends the run with a failure instead of hanging CTest.
void Fault_Handler() noexcept {
  fw::semihosting::write0("fault: unexpected exception\n");
  fw::semihosting::exit(false);
}

namespace {
using Handler = void (*)() noexcept;

// The Cortex-M4 system exceptions (ARMv7-M vector table; no peripheral interrupt is enabled).
struct VectorTable {
  std::uint32_t* initial_stack;
  Handler reset, nmi, hard_fault, mem_manage, bus_fault, usage_fault;
  Handler reserved[4];
  Handler sv_call, debug_monitor, reserved_13, pend_sv, sys_tick;
};

[[gnu::section(".vectors"), gnu::used]] const VectorTable vector_table{
    __stack_top,   Reset_Handler, Fault_Handler, Fault_Handler,
    Fault_Handler, Fault_Handler, Fault_Handler, {},
    Fault_Handler, Fault_Handler, nullptr,       Fault_Handler,
    Fault_Handler,
};
}  // namespace
