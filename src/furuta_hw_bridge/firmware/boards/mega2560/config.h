// Configuration of the reference build (docs/firmware.md, "Configuration"). Change these to match
// your rig and flash again; the board reports them in its info frame, so hw_bridge follows.
#pragma once

#include <stdint.h>

namespace furuta {
namespace board {

constexpr uint32_t kArmCountsPerRev = 4096;       // x4 decoding: a 1024-line encoder
constexpr uint32_t kPendulumCountsPerRev = 4096;
constexpr uint16_t kSupplyMillivolts = 12000;     // H-bridge supply: duty = commanded volts / this
constexpr uint16_t kRateHz = 1000;                // sample and frame rate
constexpr uint16_t kWatchdogMs = 50;              // zero the output after this long without a command
constexpr uint16_t kDeadBandMillivolts = 0;       // the H-bridge's dead band: added to a nonzero command
constexpr uint32_t kBaud = 1000000;               // exact at 16 MHz; 921600 is 3.5 % off there
constexpr uint32_t kPwmHz = 20000;                // above hearing; TOP = 16 MHz / (2 kPwmHz) = 400 steps

// Pins (Arduino Mega 2560). Encoder channels on external-interrupt pins, read by port registers.
constexpr uint8_t kArmA = 2, kArmB = 3;              // PE4 / INT4, PE5 / INT5
constexpr uint8_t kPendulumA = 18, kPendulumB = 19;  // PD3 / INT3, PD2 / INT2
constexpr uint8_t kPwmPin = 11;                      // OC1A (Timer1, phase-correct PWM)
constexpr uint8_t kDirPin = 12;
constexpr uint8_t kEnablePin = 10;                   // H-bridge enable; 10 kΩ to GND on the board side
constexpr uint8_t kEstopPin = 7;                     // normally-closed contact to GND, internal pull-up

}  // namespace board
}  // namespace furuta
