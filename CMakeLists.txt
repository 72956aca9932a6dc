cmake_minimum_required(VERSION 3.20)
project(ehvalve VERSION 0.1.0 DESCRIPTION "Digital position control of proportional electro-hydraulic valves" LANGUAGES CXX)

if(CMAKE_SOURCE_DIR STREQUAL PROJECT_SOURCE_DIR)
  set(EHVALVE_TOP_LEVEL ON)
else()
  set(EHVALVE_TOP_LEVEL OFF)
endif()
option(EHVALVE_BUILD_TESTS "Build the unit tests" ${EHVALVE_TOP_LEVEL})
option(EHVALVE_BUILD_BENCHMARKS "Build the Google Benchmark cases" ${EHVALVE_TOP_LEVEL})
option(EHVALVE_BUILD_EXAMPLES "Build ehvalve-design and ehvalve-sim" ${EHVALVE_TOP_LEVEL})
option(EHVALVE_WARNINGS_AS_ERRORS "Treat warnings as errors in the project's own targets" OFF)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
# Before the target: its install interface names CMAKE_INSTALL_INCLUDEDIR.
include(GNUInstallDirs)

# The library: header-only, fixed-size Eigen only.
add_library(ehvalve INTERFACE)
add_library(ehvalve::ehvalve ALIAS ehvalve)
target_include_directories(ehvalve INTERFACE
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(ehvalve INTERFACE cxx_std_20)
target_link_libraries(ehvalve INTERFACE Eigen3::Eigen)

# Strict warnings for the project's own binaries (never forced on consumers).
add_library(ehvalve_warnings INTERFACE)
target_compile_options(ehvalve_warnings INTERFACE
  -Wall -Wextra -Wpedantic -Wconversion -Wsign-conversion -Wshadow -Wdouble-promotion
  -Wfloat-equal -Wold-style-cast -Wnon-virtual-dtor
  $<$<BOOL:${EHVALVE_WARNINGS_AS_ERRORS}>:-Werror>)

if(EHVALVE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(EHVALVE_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
if(EHVALVE_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()

# Installation and the CMake package, so that find_package(ehvalve) works from a prefix.
include(CMakePackageConfigHelpers)
install(DIRECTORY include/ehvalve DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS ehvalve EXPORT ehvalveTargets)
install(EXPORT ehvalveTargets NAMESPACE ehvalve:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/ehvalve)
configure_package_config_file(cmake/ehvalveConfig.cmake.in
  ${PROJECT_BINARY_DIR}/ehvalveConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/ehvalve)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/ehvalveConfigVersion.cmake
  COMPATIBILITY SameMinorVersion ARCH_INDEPENDENT)
install(FILES ${PROJECT_BINARY_DIR}/ehvalveConfig.cmake ${PROJECT_BINARY_DIR}/ehvalveConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/ehvalve)
