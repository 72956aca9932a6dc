#include "scenario.hpp"

#include "controller_tick.hpp"
#include "text_line.hpp"

namespace fw {

int run_scenario(Write write) noexcept {
  constexpr int ticks = 2000;
  constexpr int print_every = 250;
  // A 50 Hz sine of 0.5 mm sampled at 10 kHz, by an exact rotation (no libm on either side).
  constexpr float amplitude_m = 0.5e-3f;
  constexpr float cos_step = 0.99950656f;   // cos(2π·50·100 µs)
  constexpr float sin_step = 0.031410759f;  // sin(2π·50·100 µs)
  float c = 1.0f, s = 0.0f;

  TextLine line;
  write(line.text("scenario: EMC predictor tracking a 50 Hz sine, ticks=").integer(ticks).finish());
  controller_start(0.0f, 0.0f, 0.0f);
  float sum_square_error = 0.0f;
  for (int tick = 0; tick < ticks; ++tick) {
    const float y = amplitude_m * s;
    const float estimate = controller_tick(0.0f, y);
    sum_square_error += (estimate - y) * (estimate - y);
    if (tick % print_every == print_every - 1)
      write(line.text("tick=").integer(tick).field("measured_nm", y, 1e9f).field("estimate_nm", estimate, 1e9f).finish());
    const float c_next = c * cos_step - s * sin_step;
    s = s * cos_step + c * sin_step;
    c = c_next;
  }
  write(line.text("summary").field("sum_square_error_nm2", sum_square_error, 1e18f).finish());
  return 0;
}

}  // namespace fw
