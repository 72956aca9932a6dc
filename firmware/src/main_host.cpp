// The host float build of the same scenario, the reference the image's output is compared with.
#include <cstdio>

#include "scenario.hpp"

int main() {
  return fw::run_scenario([](const char* text) noexcept { std::fputs(text, stdout); });
}
