find_package(benchmark REQUIRED)

# One binary for every case, so a block's tick and its flat hand-written reference run side by
# side and a ratio can be read from one report: benchmarks/bench_<block>.cpp.
file(GLOB ehvalve_bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
if(NOT ehvalve_bench_sources)
  return()
endif()
add_executable(ehvalve-bench ${ehvalve_bench_sources})
target_link_libraries(ehvalve-bench PRIVATE ehvalve::ehvalve ehvalve_warnings benchmark::benchmark_main)
