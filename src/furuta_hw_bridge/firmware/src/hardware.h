// The board-specific layer under the firmware's logic. A port to another board (a Teensy, an
// STM32) implements this class and nothing else; boards/mega2560 is the reference, host/ the
// native build that the tests run against the project's plant model.
#pragma once

#include <stddef.h>
#include <stdint.h>

namespace furuta {

class HardwareLayer {
 public:
  // Microseconds since power-up (wraps after 71 min; the firmware only takes differences).
  virtual uint32_t micros_now() = 0;
  // Quadrature counters (x4 decoding), 0 at power-up; read atomically.
  virtual int32_t arm_counts() = 0;
  virtual int32_t pendulum_counts() = 0;
  // The e-stop input: true while pressed (and while its wire is cut: a normally-closed contact).
  virtual bool estop_pressed() = 0;
  // H-bridge output: duty in [-1, 1] (sign = direction); enabled false leaves the motor unpowered.
  virtual void set_output(float duty, bool enabled) = 0;
  // One received byte, or -1 when none is waiting; never blocks.
  virtual int serial_read() = 0;
  // Queue bytes for sending; returns how many were taken (a full line drops the rest).
  virtual size_t serial_write(const uint8_t* data, size_t length) = 0;

 protected:
  ~HardwareLayer() = default;
};

}  // namespace furuta
