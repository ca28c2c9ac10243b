// The firmware's logic, board-independent: sample both encoders at the device rate, send an
// encoder sensor frame every period, answer info requests, drive the H-bridge with the commanded
// voltage as PWM scaled by the supply voltage (a nonzero command plus the H-bridge's dead band in its
// own direction, the dead-zone inverse), and zero the output when no valid command came
// for the watchdog period or while the e-stop is pressed (both flagged in the sensor frame).
#pragma once

#include <stdint.h>

#include "hardware.h"
#include "protocol.h"

namespace furuta {

struct DeviceConfig {
  uint32_t arm_counts_per_rev;
  uint32_t pendulum_counts_per_rev;
  uint16_t supply_mv;
  uint16_t rate_hz;
  uint16_t watchdog_ms;
  uint16_t dead_band_mv;  // what the H-bridge loses of every command: added to a nonzero one
};

constexpr uint8_t kFirmwareMajor = 1;
constexpr uint8_t kFirmwareMinor = 0;
constexpr uint8_t kFirmwarePatch = 0;

class Device : private FrameSink {
 public:
  Device(HardwareLayer& hw, const DeviceConfig& config);

  // Call as often as possible: reads the bytes that came, runs a period when one is due.
  void poll();

  // What the board saw, for a host build's report (a board has no one to tell).
  uint32_t periods() const { return periods_; }
  uint32_t late_periods() const { return late_periods_; }
  uint32_t commands() const { return commands_; }
  const FrameParser& parser() const { return parser_; }

 private:
  void on_frame(const uint8_t* frame, size_t length) override;
  void run_period(uint32_t now_us);
  float commanded_duty() const;

  HardwareLayer& hw_;
  const DeviceConfig config_;
  const uint32_t period_us_;
  const uint32_t watchdog_us_;
  FrameParser parser_;
  uint32_t next_due_us_ = 0;
  bool started_ = false;  // the first poll starts the clock (a board's constructor runs before init())
  uint16_t seq_ = 0;
  bool info_pending_ = false;
  bool have_command_ = false;  // a valid command came since power-up and since the last e-stop
  bool enable_ = false;
  int32_t voltage_mv_ = 0;
  uint32_t last_command_us_ = 0;
  uint32_t periods_ = 0, late_periods_ = 0, commands_ = 0;
};

}  // namespace furuta
