// The pure parts of the GPIO classes: quadrature and step/direction decoding, missed-edge
// counting from sequence numbers. The lines themselves are tested against gpio-sim in the VM.
#include <doctest/doctest.h>

#include <cstdint>

#include "ridgeline/port/gpio.hpp"

namespace ridgeline_test_gpio_logic {

using namespace ridgeline::port;

// Forward is A leading B: 00 -> 10 -> 11 -> 01 -> 00.
static_assert(quadrature_step(0b00, 0b10) == +1, "00 -> 10 is forward");
static_assert(quadrature_step(0b10, 0b11) == +1, "10 -> 11 is forward");
static_assert(quadrature_step(0b11, 0b01) == +1, "11 -> 01 is forward");
static_assert(quadrature_step(0b01, 0b00) == +1, "01 -> 00 is forward");
static_assert(quadrature_step(0b10, 0b00) == -1, "10 -> 00 is backward");
static_assert(quadrature_step(0b00, 0b01) == -1, "00 -> 01 is backward");
static_assert(quadrature_step(0b11, 0b11) == 0, "no change");
static_assert(quadrature_step(0b00, 0b11) == 2, "both lines at once cannot be decoded");
static_assert(quadrature_step(0b10, 0b01) == 2, "both lines at once cannot be decoded");

// Applies the edges that move (a, b) one step forward or backward.
void step(encoder_decoder& d, bool& a, bool& b, bool forward) {
  const int s = (a ? 2 : 0) | (b ? 1 : 0);
  const int fwd[4] = {2, 0, 3, 1};
  const int back[4] = {1, 3, 0, 2};
  const int n = forward ? fwd[s] : back[s];
  const bool na = (n & 2) != 0, nb = (n & 1) != 0;
  if (na != a) d.apply(0, na);
  if (nb != b) d.apply(1, nb);
  a = na;
  b = nb;
}

TEST_CASE("encoder_decoder: quadrature x4 counts every edge, forward and back") {
  encoder_decoder d(encoder_mode::quadrature_x4);
  bool a = false, b = false;
  d.reset(a, b);
  for (int i = 0; i < 12; ++i) step(d, a, b, true);
  CHECK(d.count() == 12);
  for (int i = 0; i < 20; ++i) step(d, a, b, false);
  CHECK(d.count() == -8);
  CHECK(d.invalid_transitions() == 0);
}

TEST_CASE("encoder_decoder: starts from any level pair") {
  encoder_decoder d;
  bool a = true, b = true;
  d.reset(a, b);
  step(d, a, b, true);
  CHECK(d.count() == 1);
  CHECK(d.state() == 0b01);
}

TEST_CASE("encoder_decoder: a lost edge is reported, not counted") {
  encoder_decoder d;
  d.reset(false, false);
  d.apply(0, true);   // 00 -> 10: +1
  d.apply(0, true);   // A rises again: its falling edge was lost
  CHECK(d.count() == 1);
  CHECK(d.invalid_transitions() == 1);
}

TEST_CASE("encoder_decoder: step/direction counts rising edges of A, signed by B") {
  encoder_decoder d(encoder_mode::step_direction);
  d.reset(false, false);
  for (int i = 0; i < 3; ++i) {
    d.apply(0, true);
    d.apply(0, false);
  }
  CHECK(d.count() == 3);
  d.apply(1, true);  // direction: backward
  for (int i = 0; i < 5; ++i) {
    d.apply(0, true);
    d.apply(0, false);
  }
  CHECK(d.count() == -2);
  CHECK(d.invalid_transitions() == 0);
}

TEST_CASE("missed_between: gaps in kernel line sequence numbers") {
  CHECK(missed_between(0, 1) == 0);   // first event
  CHECK(missed_between(0, 7) == 0);   // first event after open, whatever its number
  CHECK(missed_between(3, 4) == 0);
  CHECK(missed_between(3, 9) == 5);
  CHECK(missed_between(9, 9) == 0);   // not behind: no negative count
}

TEST_CASE("gpio: the build says whether the GPIO classes exist") {
  CHECK(gpio_available() == (gpiod_api_version() != 0));
#if defined(RIDGELINE_GPIOD_API)
  gpio_output out;
  bool on = true;
  CHECK(out.set(true) == ridgeline::status::out_of_order);
  CHECK(out.get(on) == ridgeline::status::out_of_order);
  gpio_line_config cfg;
  cfg.chip = "/nonexistent/gpiochip9";
  CHECK(out.open(cfg, false) == ridgeline::status::io_error);
  CHECK_FALSE(out.last_error().empty());
  gpio_trigger_input t;
  ridgeline::port::trigger_event ev{};
  CHECK(t.wait_edge(0, ev) == ridgeline::status::out_of_order);
  gpio_encoder e;
  cfg.offset = 3;
  CHECK(e.open(cfg, 3, encoder_mode::quadrature_x4) == ridgeline::status::invalid_argument);
#endif
}

}  // namespace ridgeline_test_gpio_logic
