// The record protocol between a board in simulation and the plant process behind it
// (furuta_hw_bridge.firmware_plant), one record each way per device period: the native build
// (host/) and the Mega image under simavr (simavr/) both speak it.
//
//   stdin, 13 bytes per period:  uint32 t_us, int32 arm_counts, int32 pendulum_counts, uint8 estop
//   stdout, 9 bytes per period:  float32 duty, uint8 enabled, uint32 commands (the command frames
//                                accepted so far: the plant tells a new command from a held one)
//   (little endian, as on x86 and ARM)
#pragma once

#include <stddef.h>
#include <stdint.h>

namespace furuta {

struct PlantInputs {
  uint32_t t_us;
  int32_t arm_counts;
  int32_t pendulum_counts;
  uint8_t estop;
};

// Blocks for the plant's next record on fd; false at the end of its stream.
bool read_plant_inputs(int fd, PlantInputs* inputs);
// One period's H-bridge output and command count to the plant on fd; false when it is gone.
bool write_plant_output(int fd, float duty, bool enabled, uint32_t commands);

}  // namespace furuta
