// Built against an installed ehvalve; exits 0 when the umbrella header is usable.
#include <ehvalve/ehvalve.hpp>

int main() {
  constexpr ehvalve::Validation v{};
  return v.ok() ? 0 : 1;
}
