# Toolchain for a bare-metal Cortex-M4F (single-precision FPU), Debian's gcc-arm-none-eabi with
# newlib-nano. `ctest` runs the images in qemu-system-arm (mps2-an386, semihosting).
set(CMAKE_SYSTEM_NAME Generic)
set(CMAKE_SYSTEM_PROCESSOR arm)

set(CMAKE_C_COMPILER arm-none-eabi-gcc)
set(CMAKE_CXX_COMPILER arm-none-eabi-g++)
# No _sbrk, no syscalls: the compiler checks can only build static libraries.
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)

set(EHVALVE_FW_ARCH_FLAGS "-mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard")
set(CMAKE_C_FLAGS_INIT "${EHVALVE_FW_ARCH_FLAGS} -Wall -Wextra -Wconversion -Wdouble-promotion -Werror")
set(CMAKE_CXX_FLAGS_INIT
    "${EHVALVE_FW_ARCH_FLAGS} -fno-exceptions -fno-rtti -Wall -Wextra -Wconversion -Wdouble-promotion -Werror")
# newlib-nano and our own startup code; no _sbrk is provided, so anything that allocates fails to link.
set(CMAKE_EXE_LINKER_FLAGS_INIT "${EHVALVE_FW_ARCH_FLAGS} --specs=nano.specs -nostartfiles")

# Headers (Eigen) come from the host; programs run on the host.
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)

# Semihosting output on a stdio chardev: without one, QEMU 7.2 writes it to stdout or stderr
# depending on how it was started.
find_program(EHVALVE_FW_QEMU qemu-system-arm REQUIRED)
set(CMAKE_CROSSCOMPILING_EMULATOR ${EHVALVE_FW_QEMU} -M mps2-an386 -nographic -monitor none -serial none
    -chardev stdio,id=semihosting -semihosting -semihosting-config enable=on,target=native,chardev=semihosting
    -kernel)
