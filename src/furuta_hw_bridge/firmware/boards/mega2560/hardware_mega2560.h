// The hardware layer of the reference board, an Arduino Mega 2560 (ATmega2560, 16 MHz).
#pragma once

#include "../../src/hardware.h"

namespace furuta {

class Mega2560Hardware final : public HardwareLayer {
 public:
  // Pins, interrupts, Timer1 PWM and the serial port; call once from setup().
  void begin();

  uint32_t micros_now() override;
  int32_t arm_counts() override;
  int32_t pendulum_counts() override;
  bool estop_pressed() override;
  void set_output(float duty, bool enabled) override;
  int serial_read() override;
  size_t serial_write(const uint8_t* data, size_t length) override;
};

}  // namespace furuta
