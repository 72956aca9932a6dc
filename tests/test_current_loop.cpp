#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>
#include <support/allocation_counter.hpp>

#include <catch2/catch.hpp>

#include <ehvalve/plant/current_loop.hpp>

// Bit-identical: what "reproducible" and "exactly" mean here (and no -Wfloat-equal).
template <class S>
bool identical(S a, S b) {
  return std::memcmp(&a, &b, sizeof(S)) == 0;
}

using ehvalve::CurrentLoop;
using ehvalve::CurrentLoopParams;

TEMPLATE_TEST_CASE("current loop delays by tau in exact samples", "[current]", float, double) {
  using S = TestType;
  CurrentLoopParams<S> p{};
  p.jitter_a = S(0);
  CurrentLoop<S, 64> loop(p, S(5e-6), 1);
  REQUIRE(loop.validation().ok());
  REQUIRE(loop.delay_samples() == 40);  // 0.2 ms / 5 us
  loop.reset(S(0.5));
  for (int n = 0; n < 200; ++n) {
    const S reference = n >= 10 ? S(2) : S(0.5);  // a step at sample 10
    const S out = loop.step(reference);
    REQUIRE(identical(out, n >= 50 ? S(2) : S(0.5)));
  }
  // Half the step: twice the samples, the same delay in seconds.
  CurrentLoop<S, 128> fine(p, S(2.5e-6), 1);
  REQUIRE(fine.delay_samples() == 80);
}

TEMPLATE_TEST_CASE("current loop clamps to [0, I_max] and reports a delay that does not fit",
                   "[current]", float, double) {
  using S = TestType;
  CurrentLoopParams<S> p{};
  p.jitter_a = S(0);
  p.delay_s = S(0);
  CurrentLoop<S, 4> loop(p, S(5e-6), 1);
  REQUIRE(identical(loop.step(S(5)), S(3)));
  REQUIRE(identical(loop.step(S(-1)), S(0)));
  REQUIRE(identical(loop.step(S(1.25)), S(1.25)));

  CurrentLoop<S, 40> small(CurrentLoopParams<S>{}, S(5e-6), 1);  // 40 samples need 41 slots
  REQUIRE(small.validation().status == ehvalve::Status::out_of_range);
  REQUIRE(std::string(small.validation().field) == "current.delay_s");
  REQUIRE(small.delay_samples() == 39);
}

TEMPLATE_TEST_CASE("current jitter is bounded, spans its range and is held over a tick",
                   "[current]", float, double) {
  using S = TestType;
  const CurrentLoopParams<S> p{};
  CurrentLoop<S, 64> loop(p, S(5e-6), 7);
  loop.reset(S(1.5));
  S lowest = S(1), highest = S(-1);
  S largest_error = S(0), largest_change_in_tick = S(0);
  double sum = 0;
  constexpr int ticks = 20000;
  const std::size_t allocations = ehvalve::test::allocations_during([&] {
    for (int tick = 0; tick < ticks; ++tick) {
      loop.draw_jitter();
      const S held = loop.jitter_a();
      for (int k = 0; k < 20; ++k) {
        const S error = loop.step(S(1.5)) - S(1.5);
        largest_error = std::max(largest_error, std::abs(error));
        largest_change_in_tick = std::max(largest_change_in_tick, std::abs(error - held));
      }
      lowest = std::min(lowest, held);
      highest = std::max(highest, held);
      sum += static_cast<double>(held);
    }
  });
  REQUIRE(allocations == 0);
  REQUIRE(largest_error <= p.jitter_a * (S(1) + S(1e-4)));
  REQUIRE(largest_change_in_tick <= S(1e-6));  // the same value over the whole tick
  REQUIRE(highest > S(0.99) * p.jitter_a);
  REQUIRE(lowest < -S(0.99) * p.jitter_a);
  // Uniform: standard error of the mean 1.5 mA/sqrt(3*ticks) = 6e-6 A.
  REQUIRE(sum / ticks == Approx(0).margin(5 * 6.2e-6));
}

TEMPLATE_TEST_CASE("current slew limit bounds dI/dt", "[current]", float, double) {
  using S = TestType;
  CurrentLoopParams<S> p{};
  p.jitter_a = S(0);
  p.slew_rate_a_per_s = S(800);
  CurrentLoop<S, 64> loop(p, S(5e-6), 1);
  loop.reset(S(0));
  S previous = S(0);
  int reached = -1;
  for (int n = 0; n < 400; ++n) {
    const S out = loop.step(S(1));
    REQUIRE(out - previous <= S(800) * S(5e-6) * (S(1) + S(1e-5)));
    if (reached < 0 && out >= S(1)) reached = n;
    previous = out;
  }
  // 40 samples of delay, then 1 A at 4 mA per step: 250 steps.
  REQUIRE(reached >= 40 + 249);
  REQUIRE(reached <= 40 + 251);
}
