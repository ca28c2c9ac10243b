// The hardware layer of the native build: the serial port is a pseudo-terminal that hw_bridge
// opens like the board's USB port; the clock, the encoder counters and the e-stop come from a
// plant process (furuta_hw_bridge.firmware_plant: the project's own plant model) over stdin, one
// record per device period, and the H-bridge output goes back to it over stdout (the layout in
// plant_records.h).
#pragma once

#include <stddef.h>
#include <stdint.h>

#include "../src/hardware.h"
#include "plant_records.h"

namespace furuta {

class HostHardware final : public HardwareLayer {
 public:
  // Opens the pty (raw mode); link_path, when not empty, becomes a symlink to its device.
  explicit HostHardware(const char* link_path);
  ~HostHardware();
  const char* device_path() const { return device_path_; }

  // Blocks for the plant's next record; false at the end of its stream.
  bool read_inputs();
  // The output of this period and the device's command count back to the plant; false when it is gone.
  bool write_output(uint32_t commands);

  uint32_t micros_now() override { return inputs_.t_us; }
  int32_t arm_counts() override { return inputs_.arm_counts; }
  int32_t pendulum_counts() override { return inputs_.pendulum_counts; }
  bool estop_pressed() override { return inputs_.estop != 0; }
  void set_output(float duty, bool enabled) override;
  int serial_read() override;
  size_t serial_write(const uint8_t* data, size_t length) override;

 private:
  int master_ = -1;
  int slave_ = -1;  // kept open: the master reads EIO while no one holds the slave
  char device_path_[128] = {0};
  PlantInputs inputs_{0, 0, 0, 0};
  float duty_ = 0.0f;
  bool enabled_ = false;
  uint8_t rx_[512];
  size_t rx_size_ = 0, rx_next_ = 0;
};

}  // namespace furuta
