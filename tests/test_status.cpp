#include <array>
#include <cmath>
#include <limits>
#include <string_view>

#include <catch2/catch.hpp>

#include <ehvalve/field_range.hpp>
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

TEMPLATE_TEST_CASE("a field range checks finiteness, then each end as open or closed", "[status]",
                   float, double) {
  using S = TestType;
  using ehvalve::check_ranges, ehvalve::FieldRange, ehvalve::Status;
  const auto at = [](S value, bool low_open, bool high_open) {
    return FieldRange<S>{"x", value, S(1), S(2), low_open, high_open}.check();
  };
  CHECK(at(S(1), false, false).ok());
  CHECK(at(S(2), false, false).ok());
  CHECK(at(S(1), true, false).status == Status::out_of_range);
  CHECK(at(S(2), false, true).status == Status::out_of_range);
  CHECK(at(S(1.5), true, true).ok());
  CHECK(at(std::nextafter(S(1), S(0)), false, false).status == Status::out_of_range);
  CHECK(at(std::numeric_limits<S>::quiet_NaN(), false, false).status == Status::not_finite);
  CHECK(std::string_view(at(-std::numeric_limits<S>::infinity(), false, false).field) == "x");
  constexpr std::array<FieldRange<S>, 2> two{{{"a", S(1), S(0), S(2)}, {"b", S(3), S(0), S(2)}}};
  static_assert(std::string_view(check_ranges(two).field) == "b");
  CHECK(check_ranges(std::array<FieldRange<S>, 0>{}).ok());
}

TEST_CASE("the allocation counter sees operator new", "[support]") {
  const auto n = ehvalve::test::allocations_during([] {
    escaped = new int(3);
    delete escaped;
  });
  REQUIRE(n >= 1);
  REQUIRE(ehvalve::test::allocations_during([] {}) == 0);
}
