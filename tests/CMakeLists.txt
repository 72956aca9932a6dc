find_package(Catch2 2.13 REQUIRED)
include(Catch)
# constexpr designs that must not compile (unstable or out-of-range eigenvalues), at configure time.
include(${CMAKE_CURRENT_SOURCE_DIR}/compile_fail/compile_fail.cmake)

# Shared by every test binary: Catch2's main and the allocation counter (global operator new
# and, outside sanitizer builds, malloc), so any test can prove a block allocates nothing.
add_library(ehvalve_test_support OBJECT support/test_main.cpp support/allocation_counter.cpp)
target_link_libraries(ehvalve_test_support PUBLIC ehvalve::ehvalve Catch2::Catch2 ehvalve_warnings)
target_include_directories(ehvalve_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
# GCC 12 at -fsanitize reports false maybe-uninitialized warnings inside libstdc++'s std::function
# as Catch2's main instantiates it; the warning stays on for every test and library header.
set_source_files_properties(support/test_main.cpp PROPERTIES COMPILE_OPTIONS -Wno-maybe-uninitialized)
# Eigen asserts if it would allocate while set_is_malloc_allowed(false) is in force.
target_compile_definitions(ehvalve_test_support PUBLIC EIGEN_RUNTIME_NO_MALLOC
  EHVALVE_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")

# Precompiled once and reused by every test binary: Catch2 and Eigen dominate the parse time.
# Catch2's main defines CATCH_CONFIG_MAIN before its include, so it stays out of the header.
target_precompile_headers(ehvalve_test_support PRIVATE
  <catch2/catch.hpp> <Eigen/Dense> <algorithm> <array> <cmath> <complex> <vector>)
set_source_files_properties(support/test_main.cpp PROPERTIES SKIP_PRECOMPILE_HEADERS ON)

# One test binary per block: tests/test_<block>.cpp.
file(GLOB ehvalve_test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(source IN LISTS ehvalve_test_sources)
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE ehvalve_test_support)
  target_precompile_headers(${name} REUSE_FROM ehvalve_test_support)
  catch_discover_tests(${name} TEST_PREFIX "${name}: ")
endforeach()

# The whole library must compile for firmware: no exceptions, no RTTI.
add_library(ehvalve_firmware_flags_check OBJECT firmware_flags_check.cpp)
target_link_libraries(ehvalve_firmware_flags_check PRIVATE ehvalve::ehvalve ehvalve_warnings)
target_compile_options(ehvalve_firmware_flags_check PRIVATE -fno-exceptions -fno-rtti)

# Generator of tests/data/digital_controller_iref_*.txt (see its header); not a test.
add_executable(golden_digital_controller_iref golden/digital_controller_iref.cpp)
target_link_libraries(golden_digital_controller_iref PRIVATE ehvalve::ehvalve ehvalve_warnings)
