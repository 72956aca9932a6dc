// Counts heap allocations so tests can prove that a block allocates nothing.
#pragma once
#include <cstddef>

namespace ehvalve::test {

// Calls to the global operator new (every form: plain, array, aligned, nothrow) and, outside
// sanitizer builds, to malloc, calloc, realloc, aligned_alloc, posix_memalign and memalign,
// since the start of the program.
std::size_t allocation_count() noexcept;

// True where malloc itself is counted (it is not under AddressSanitizer, which owns malloc).
bool counts_malloc() noexcept;

// Number of allocations made while running f(); Eigen's own allocator is also forbidden then
// (EIGEN_RUNTIME_NO_MALLOC), so a dynamic-size temporary asserts rather than passing unseen.
template <class F>
std::size_t allocations_during(F&& f);

}  // namespace ehvalve::test

#include <Eigen/Core>

template <class F>
std::size_t ehvalve::test::allocations_during(F&& f) {
  const std::size_t before = allocation_count();
  Eigen::internal::set_is_malloc_allowed(false);
  f();
  Eigen::internal::set_is_malloc_allowed(true);
  return allocation_count() - before;
}
