// Self-test of the allocation counter: every form of operator new is counted,
// and so is every C allocation function where malloc is counted (not under AddressSanitizer).
#include <cerrno>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <malloc.h>
#include <new>

#include <catch2/catch.hpp>

#include "support/allocation_counter.hpp"

namespace {

// Keeps the compiler from eliding an allocation whose result is never used.
void escape(void* p) { asm volatile("" : : "g"(p) : "memory"); }

// operator new counts once, and the malloc or aligned_alloc it calls once more where counted.
std::size_t per_new() { return ehvalve::test::counts_malloc() ? 2 : 1; }
std::size_t per_malloc() { return ehvalve::test::counts_malloc() ? 1 : 0; }

struct alignas(64) Wide {
  unsigned char bytes[64];
};

}  // namespace

TEST_CASE("every form of operator new is counted once per call", "[support]") {
  using ehvalve::test::allocations_during;
  REQUIRE(allocations_during([] {}) == 0);
  CHECK(allocations_during([] {
          int* p = new int(3);
          escape(p);
          delete p;
        }) == per_new());
  CHECK(allocations_during([] {
          int* p = new int[8];
          escape(p);
          delete[] p;
        }) == per_new());
  CHECK(allocations_during([] {
          Wide* p = new Wide;  // alignas(64) > __STDCPP_DEFAULT_NEW_ALIGNMENT__: the aligned form
          escape(p);
          delete p;
        }) == per_new());
  CHECK(allocations_during([] {
          Wide* p = new Wide[2];
          escape(p);
          delete[] p;
        }) == per_new());
  CHECK(allocations_during([] {
          int* p = new (std::nothrow) int(3);
          escape(p);
          delete p;
        }) == per_new());
  CHECK(allocations_during([] {
          int* p = new (std::nothrow) int[8];
          escape(p);
          delete[] p;
        }) == per_new());
  CHECK(allocations_during([] {
          Wide* p = new (std::nothrow) Wide;
          escape(p);
          delete p;
        }) == per_new());
  CHECK(allocations_during([] {
          Wide* p = new (std::nothrow) Wide[2];
          escape(p);
          delete[] p;
        }) == per_new());
}

TEST_CASE("the aligned forms return aligned memory", "[support]") {
  Wide* p = new Wide;
  Wide* q = new (std::nothrow) Wide[3];
  CHECK(reinterpret_cast<std::uintptr_t>(p) % 64 == 0);
  CHECK(reinterpret_cast<std::uintptr_t>(q) % 64 == 0);
  delete p;
  delete[] q;
}

TEST_CASE("every C allocation function is counted where malloc is", "[support]") {
  using ehvalve::test::allocations_during;
  CHECK(allocations_during([] {
          void* p = std::malloc(24);
          escape(p);
          std::free(p);
        }) == per_malloc());
  CHECK(allocations_during([] {
          void* p = std::calloc(3, 8);
          escape(p);
          std::free(p);
        }) == per_malloc());
  CHECK(allocations_during([] {
          void* p = std::realloc(nullptr, 24);
          escape(p);
          std::free(p);
        }) == per_malloc());
  CHECK(allocations_during([] {
          void* p = std::aligned_alloc(64, 128);
          escape(p);
          std::free(p);
        }) == per_malloc());
  CHECK(allocations_during([] {
          void* p = nullptr;
          if (posix_memalign(&p, 64, 128) == 0) escape(p);
          std::free(p);
        }) == per_malloc());
  CHECK(allocations_during([] {
          void* p = memalign(64, 128);
          escape(p);
          std::free(p);
        }) == per_malloc());
}

TEST_CASE("the intercepted aligned C functions keep their contracts", "[support]") {
  void* a = std::aligned_alloc(64, 128);
  void* m = memalign(128, 40);
  void* p = nullptr;
  REQUIRE(posix_memalign(&p, 256, 100) == 0);
  CHECK(reinterpret_cast<std::uintptr_t>(a) % 64 == 0);
  CHECK(reinterpret_cast<std::uintptr_t>(m) % 128 == 0);
  CHECK(reinterpret_cast<std::uintptr_t>(p) % 256 == 0);
  if (ehvalve::test::counts_malloc()) {  // the interposed one; AddressSanitizer's aborts instead
    void* bad = &bad;
    CHECK(posix_memalign(&bad, 3, 16) == EINVAL);  // not a power of two: *bad is left as it was
    CHECK(bad == &bad);
  }
  std::free(a);
  std::free(m);
  std::free(p);
}
