#include "plant_records.h"

#include <errno.h>
#include <string.h>
#include <unistd.h>

namespace furuta {

namespace {

bool read_exactly(int fd, uint8_t* out, size_t n) {
  size_t got = 0;
  while (got < n) {
    const ssize_t r = read(fd, out + got, n - got);
    if (r == 0) return false;
    if (r < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    got += static_cast<size_t>(r);
  }
  return true;
}

bool write_exactly(int fd, const uint8_t* data, size_t n) {
  size_t done = 0;
  while (done < n) {
    const ssize_t w = write(fd, data + done, n - done);
    if (w < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    done += static_cast<size_t>(w);
  }
  return true;
}

uint32_t le32(const uint8_t* p) {
  return static_cast<uint32_t>(p[0]) | (static_cast<uint32_t>(p[1]) << 8) |
         (static_cast<uint32_t>(p[2]) << 16) | (static_cast<uint32_t>(p[3]) << 24);
}

}  // namespace

bool read_plant_inputs(int fd, PlantInputs* inputs) {
  uint8_t record[13];
  if (!read_exactly(fd, record, sizeof record)) return false;
  inputs->t_us = le32(record);
  inputs->arm_counts = static_cast<int32_t>(le32(record + 4));
  inputs->pendulum_counts = static_cast<int32_t>(le32(record + 8));
  inputs->estop = record[12];
  return true;
}

bool write_plant_output(int fd, float duty, bool enabled, uint32_t commands) {
  uint8_t record[9];
  memcpy(record, &duty, 4);  // IEEE float, little endian on every host this builds on
  record[4] = enabled ? 1 : 0;
  for (int i = 0; i < 4; ++i) record[5 + i] = static_cast<uint8_t>(commands >> (8 * i));
  return write_exactly(fd, record, sizeof record);
}

}  // namespace furuta
