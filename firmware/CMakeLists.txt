# The firmware readiness build: the ehvalve controller in a bare-metal Cortex-M4F image
# run by qemu-system-arm under CTest, and the same scenario built for the host, to compare with.
#   cmake --preset firmware && cmake --build build/firmware && ctest --test-dir build/firmware
# Without the toolchain file this project builds only the host scenario (ehvalve-fw-host).
cmake_minimum_required(VERSION 3.20)
project(ehvalve_firmware LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

# The library's headers (ehvalve::ehvalve, with Eigen's include path), nothing else of it.
set(EHVALVE_BUILD_TESTS OFF)
set(EHVALVE_BUILD_BENCHMARKS OFF)
set(EHVALVE_BUILD_EXAMPLES OFF)
add_subdirectory(${CMAKE_CURRENT_SOURCE_DIR}/.. ehvalve EXCLUDE_FROM_ALL)

# The firmware's warnings, on the host build too, so that both compile the same way.
add_library(fw_options INTERFACE)
target_compile_options(fw_options INTERFACE
  -fno-exceptions -fno-rtti -Wall -Wextra -Wconversion -Wdouble-promotion -Werror)
target_link_libraries(fw_options INTERFACE ehvalve::ehvalve)

# The plant's inner loop in the scenario: regulated_coil (the default: the coil under the measured
# current regulator, its tick at the PWM rate) or ideal (eq. 1, the paper's comparison).
set(EHVALVE_FW_INNER_LOOP regulated_coil CACHE STRING "the scenario's inner loop: ideal or regulated_coil")
set_property(CACHE EHVALVE_FW_INNER_LOOP PROPERTY STRINGS ideal regulated_coil)
if(NOT EHVALVE_FW_INNER_LOOP MATCHES "^(ideal|regulated_coil)$")
  message(FATAL_ERROR "EHVALVE_FW_INNER_LOOP must be ideal or regulated_coil")
endif()

# The controller tick, the regulator tick, the innovation and drift monitors' ticks and the coil's
# commissioning step, each alone in an object library: their symbols and disassembly are checked
# apart.
add_library(fw_tick OBJECT src/controller_tick.cpp)
target_link_libraries(fw_tick PRIVATE fw_options)
add_library(fw_regulator OBJECT src/regulator_tick.cpp)
target_link_libraries(fw_regulator PRIVATE fw_options)
add_library(fw_innovation OBJECT src/innovation_tick.cpp)
target_link_libraries(fw_innovation PRIVATE fw_options)
add_library(fw_drift OBJECT src/drift_tick.cpp)
target_link_libraries(fw_drift PRIVATE fw_options)
add_library(fw_commissioning OBJECT src/commissioning_tick.cpp)
target_link_libraries(fw_commissioning PRIVATE fw_options)
add_library(fw_supervisor OBJECT src/supervisor_tick.cpp)
target_link_libraries(fw_supervisor PRIVATE fw_options)
set(scenario_sources src/scenario.cpp $<TARGET_OBJECTS:fw_tick> $<TARGET_OBJECTS:fw_regulator>
  $<TARGET_OBJECTS:fw_innovation> $<TARGET_OBJECTS:fw_drift> $<TARGET_OBJECTS:fw_commissioning>
  $<TARGET_OBJECTS:fw_supervisor>)
if(EHVALVE_FW_INNER_LOOP STREQUAL "ideal")
  set_source_files_properties(src/scenario.cpp PROPERTIES COMPILE_DEFINITIONS EHVALVE_FW_REGULATED_COIL=0)
endif()

if(NOT CMAKE_CROSSCOMPILING)
  add_executable(ehvalve-fw-host src/main_host.cpp ${scenario_sources})
  target_link_libraries(ehvalve-fw-host PRIVATE fw_options)
  return()
endif()

# --- The image -------------------------------------------------------------------------------
# Each function and object in its own section, so that --gc-sections keeps only what is used.
target_compile_options(fw_options INTERFACE -ffunction-sections -fdata-sections)
set(linker_script ${CMAKE_CURRENT_SOURCE_DIR}/src/mps2_an386.ld)
add_executable(ehvalve-fw src/startup.cpp src/main_target.cpp ${scenario_sources})
target_link_libraries(ehvalve-fw PRIVATE fw_options)
target_link_options(ehvalve-fw PRIVATE -T ${linker_script} -Wl,--gc-sections
  -Wl,-Map=$<TARGET_FILE_DIR:ehvalve-fw>/ehvalve-fw.map)
set_target_properties(ehvalve-fw PROPERTIES SUFFIX .elf LINK_DEPENDS ${linker_script})

find_program(EHVALVE_FW_NM arm-none-eabi-nm REQUIRED)
find_program(EHVALVE_FW_OBJDUMP arm-none-eabi-objdump REQUIRED)
find_program(EHVALVE_FW_SIZE arm-none-eabi-size REQUIRED)
add_custom_command(TARGET ehvalve-fw POST_BUILD
  COMMAND ${EHVALVE_FW_SIZE} $<TARGET_FILE:ehvalve-fw> VERBATIM)

# --- The host build of the same scenario, configured apart with the host compiler --------------
include(ExternalProject)
set(host_dir ${CMAKE_CURRENT_BINARY_DIR}/host)
ExternalProject_Add(fw_host
  SOURCE_DIR ${CMAKE_CURRENT_SOURCE_DIR}
  BINARY_DIR ${host_dir}
  CMAKE_ARGS -DCMAKE_BUILD_TYPE=Release -DEHVALVE_FW_INNER_LOOP=${EHVALVE_FW_INNER_LOOP}
  BUILD_COMMAND ${CMAKE_COMMAND} --build ${host_dir} --target ehvalve-fw-host
  BUILD_ALWAYS ON
  INSTALL_COMMAND ""
  BUILD_BYPRODUCTS ${host_dir}/ehvalve-fw-host)

# --- Tests -----------------------------------------------------------------------------------
enable_testing()
# The image runs in the emulator (CMAKE_CROSSCOMPILING_EMULATOR) and exits 0 through SYS_EXIT.
add_test(NAME firmware_runs COMMAND ehvalve-fw)
# The innovation and drift monitors judge every tick of the nominal valve's scenario, and the
# supervisor every tick of its second run: any verdict but ok, or a latched fault, fails.
set_tests_properties(firmware_runs PROPERTIES TIMEOUT 120
  FAIL_REGULAR_EXPRESSION "innovation_alarms=[1-9];drift_alarms=[1-9];supervisor_faulted=1")

# Its output against the host float build's, field by field, within a tolerance per unit
# (justified in cmake/compare_outputs.cmake).
add_test(NAME firmware_matches_host COMMAND ${CMAKE_COMMAND}
  "-DEMULATOR=${CMAKE_CROSSCOMPILING_EMULATOR}" -DIMAGE=$<TARGET_FILE:ehvalve-fw>
  -DHOST=${host_dir}/ehvalve-fw-host -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/compare_outputs.cmake)
set_tests_properties(firmware_matches_host PROPERTIES TIMEOUT 180)

# No allocator, no exception machinery, no RTTI in the image; the controller needs no libm
# function and no soft-double helper.
add_test(NAME firmware_symbols COMMAND ${CMAKE_COMMAND}
  -DNM=${EHVALVE_FW_NM} -DOBJDUMP=${EHVALVE_FW_OBJDUMP} -DIMAGE=$<TARGET_FILE:ehvalve-fw>
  -DTICK_OBJECT=$<TARGET_OBJECTS:fw_tick> -DTICK_SYMBOL=_ZN2fw15controller_tickEff
  -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/check_symbols.cmake)
# The same for the current regulator's translation unit.
add_test(NAME firmware_regulator_symbols COMMAND ${CMAKE_COMMAND}
  -DNM=${EHVALVE_FW_NM} -DOBJDUMP=${EHVALVE_FW_OBJDUMP} -DIMAGE=$<TARGET_FILE:ehvalve-fw>
  -DTICK_OBJECT=$<TARGET_OBJECTS:fw_regulator> -DTICK_SYMBOL=_ZN2fw14regulator_tickEfff
  -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/check_symbols.cmake)
# The same for the innovation monitor's translation unit.
add_test(NAME firmware_innovation_symbols COMMAND ${CMAKE_COMMAND}
  -DNM=${EHVALVE_FW_NM} -DOBJDUMP=${EHVALVE_FW_OBJDUMP} -DIMAGE=$<TARGET_FILE:ehvalve-fw>
  -DTICK_OBJECT=$<TARGET_OBJECTS:fw_innovation> -DTICK_SYMBOL=_ZN2fw15innovation_tickEff
  -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/check_symbols.cmake)
# The same for the drift monitor's translation unit.
add_test(NAME firmware_drift_symbols COMMAND ${CMAKE_COMMAND}
  -DNM=${EHVALVE_FW_NM} -DOBJDUMP=${EHVALVE_FW_OBJDUMP} -DIMAGE=$<TARGET_FILE:ehvalve-fw>
  -DTICK_OBJECT=$<TARGET_OBJECTS:fw_drift> -DTICK_SYMBOL=_ZN2fw10drift_tickEff
  -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/check_symbols.cmake)
# The same for the whole supervised tick's translation unit.
add_test(NAME firmware_supervisor_symbols COMMAND ${CMAKE_COMMAND}
  -DNM=${EHVALVE_FW_NM} -DOBJDUMP=${EHVALVE_FW_OBJDUMP} -DIMAGE=$<TARGET_FILE:ehvalve-fw>
  -DTICK_OBJECT=$<TARGET_OBJECTS:fw_supervisor> -DTICK_SYMBOL=_ZN2fw15supervisor_tickEff
  -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/check_symbols.cmake)
# The same for the commissioning test's translation unit (linked with the regulated coil only).
if(EHVALVE_FW_INNER_LOOP STREQUAL "regulated_coil")
  add_test(NAME firmware_commissioning_symbols COMMAND ${CMAKE_COMMAND}
    -DNM=${EHVALVE_FW_NM} -DOBJDUMP=${EHVALVE_FW_OBJDUMP} -DIMAGE=$<TARGET_FILE:ehvalve-fw>
    -DTICK_OBJECT=$<TARGET_OBJECTS:fw_commissioning> -DTICK_SYMBOL=_ZN2fw18commissioning_tickEf
    -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/check_symbols.cmake)
endif()
