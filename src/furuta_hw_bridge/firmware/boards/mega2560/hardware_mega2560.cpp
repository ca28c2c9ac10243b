#include "hardware_mega2560.h"

#include <Arduino.h>
#include <util/atomic.h>

#include "config.h"

namespace furuta {

namespace {

volatile int32_t arm_count = 0;
volatile int32_t pendulum_count = 0;
volatile uint8_t arm_state = 0;
volatile uint8_t pendulum_state = 0;

// x4 quadrature decoding: index (previous AB << 2 | current AB), +1 / -1 per valid edge, 0 for
// no change or a skipped state (both channels changed: an edge was missed, counted as nothing).
const int8_t kQuadrature[16] = {0, +1, -1, 0, -1, 0, 0, +1, +1, 0, 0, -1, 0, -1, +1, 0};

uint16_t pwm_top = 400;

// Pins 2 / 3 are PE4 / PE5, pins 18 / 19 are PD3 / PD2: a port read takes one cycle where
// digitalRead takes about 4 µs, and an edge interrupt must be short at tens of kHz of edges.
void on_arm_edge() {
  const uint8_t ab = static_cast<uint8_t>(((PINE >> 4) & 1) << 1 | ((PINE >> 5) & 1));
  arm_count += kQuadrature[(arm_state << 2) | ab];
  arm_state = ab;
}

void on_pendulum_edge() {
  const uint8_t ab = static_cast<uint8_t>(((PIND >> 3) & 1) << 1 | ((PIND >> 2) & 1));
  pendulum_count += kQuadrature[(pendulum_state << 2) | ab];
  pendulum_state = ab;
}

}  // namespace

void Mega2560Hardware::begin() {
  using namespace board;
  // outputs low first: the H-bridge stays off while the rest starts
  digitalWrite(kEnablePin, LOW);
  pinMode(kEnablePin, OUTPUT);
  digitalWrite(kPwmPin, LOW);
  pinMode(kPwmPin, OUTPUT);
  pinMode(kDirPin, OUTPUT);
  pinMode(kEstopPin, INPUT_PULLUP);
  const uint8_t encoder_pins[4] = {kArmA, kArmB, kPendulumA, kPendulumB};
  for (uint8_t pin : encoder_pins) pinMode(pin, INPUT_PULLUP);  // open-collector encoders
  arm_state = static_cast<uint8_t>(((PINE >> 4) & 1) << 1 | ((PINE >> 5) & 1));
  pendulum_state = static_cast<uint8_t>(((PIND >> 3) & 1) << 1 | ((PIND >> 2) & 1));
  attachInterrupt(digitalPinToInterrupt(kArmA), on_arm_edge, CHANGE);
  attachInterrupt(digitalPinToInterrupt(kArmB), on_arm_edge, CHANGE);
  attachInterrupt(digitalPinToInterrupt(kPendulumA), on_pendulum_edge, CHANGE);
  attachInterrupt(digitalPinToInterrupt(kPendulumB), on_pendulum_edge, CHANGE);
  // Timer1, mode 10: phase-correct PWM with TOP = ICR1, no prescaler, OC1A non-inverting
  pwm_top = static_cast<uint16_t>(F_CPU / (2UL * kPwmHz));
  TCCR1A = _BV(COM1A1) | _BV(WGM11);
  TCCR1B = _BV(WGM13) | _BV(CS10);
  ICR1 = pwm_top;
  OCR1A = 0;
  Serial.begin(kBaud);
}

uint32_t Mega2560Hardware::micros_now() { return micros(); }

int32_t Mega2560Hardware::arm_counts() {
  int32_t c;
  ATOMIC_BLOCK(ATOMIC_RESTORESTATE) { c = arm_count; }  // four bytes: not one instruction
  return c;
}

int32_t Mega2560Hardware::pendulum_counts() {
  int32_t c;
  ATOMIC_BLOCK(ATOMIC_RESTORESTATE) { c = pendulum_count; }
  return c;
}

bool Mega2560Hardware::estop_pressed() { return digitalRead(board::kEstopPin) == HIGH; }

void Mega2560Hardware::set_output(float duty, bool enabled) {
  const float magnitude = duty < 0 ? -duty : duty;
  OCR1A = enabled ? static_cast<uint16_t>(magnitude * pwm_top + 0.5f) : 0;
  digitalWrite(board::kDirPin, duty < 0 ? LOW : HIGH);
  digitalWrite(board::kEnablePin, enabled ? HIGH : LOW);
}

int Mega2560Hardware::serial_read() { return Serial.read(); }

size_t Mega2560Hardware::serial_write(const uint8_t* data, size_t length) {
  // never block the loop: a frame that does not fit the transmit buffer is dropped whole
  if (static_cast<size_t>(Serial.availableForWrite()) < length) return 0;
  return Serial.write(data, length);
}

}  // namespace furuta
