#include <catch2/catch.hpp>

#include <ehvalve/status.hpp>

#include "support/allocation_counter.hpp"

TEST_CASE("a validation is ok only with status ok", "[status]") {
  constexpr ehvalve::Validation good{};
  constexpr auto bad = ehvalve::reject(ehvalve::Status::out_of_range, "mass_kg");
  STATIC_REQUIRE(good.ok());
  STATIC_REQUIRE_FALSE(bad.ok());
  REQUIRE(std::string(bad.field) == "mass_kg");
  REQUIRE(std::string(ehvalve::to_string(bad.status)) == "out of range");
}

int* volatile escaped = nullptr;  // keeps the compiler from eliding the new/delete pair

TEST_CASE("the allocation counter sees operator new", "[support]") {
  const auto n = ehvalve::test::allocations_during([] {
    escaped = new int(3);
    delete escaped;
  });
  REQUIRE(n >= 1);
  REQUIRE(ehvalve::test::allocations_during([] {}) == 0);
}
