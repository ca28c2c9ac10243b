#include "hardware_host.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <termios.h>
#include <unistd.h>

namespace furuta {

namespace {

[[noreturn]] void fail(const char* what) {
  fprintf(stderr, "furuta_firmware_host: %s: %s\n", what, strerror(errno));
  exit(2);
}

}  // namespace

HostHardware::HostHardware(const char* link_path) {
  master_ = posix_openpt(O_RDWR | O_NOCTTY);
  if (master_ < 0 || grantpt(master_) != 0 || unlockpt(master_) != 0) fail("posix_openpt");
  const char* name = ptsname(master_);
  if (name == nullptr) fail("ptsname");
  snprintf(device_path_, sizeof device_path_, "%s", name);
  slave_ = open(device_path_, O_RDWR | O_NOCTTY);
  if (slave_ < 0) fail(device_path_);
  termios tio;
  if (tcgetattr(slave_, &tio) != 0) fail("tcgetattr");
  cfmakeraw(&tio);
  if (tcsetattr(slave_, TCSANOW, &tio) != 0) fail("tcsetattr");
  fcntl(master_, F_SETFL, fcntl(master_, F_GETFL) | O_NONBLOCK);
  if (link_path != nullptr && link_path[0] != '\0') {
    unlink(link_path);
    if (symlink(device_path_, link_path) != 0) fail(link_path);
  }
}

HostHardware::~HostHardware() {
  if (slave_ >= 0) close(slave_);
  if (master_ >= 0) close(master_);
}

bool HostHardware::read_inputs() { return read_plant_inputs(STDIN_FILENO, &inputs_); }

bool HostHardware::write_output(uint32_t commands) {
  return write_plant_output(STDOUT_FILENO, duty_, enabled_, commands);
}

void HostHardware::set_output(float duty, bool enabled) {
  duty_ = duty;
  enabled_ = enabled;
}

int HostHardware::serial_read() {
  if (rx_next_ == rx_size_) {
    const ssize_t r = read(master_, rx_, sizeof rx_);
    if (r <= 0) return -1;  // nothing waiting (EAGAIN), or no one on the other end yet (EIO)
    rx_size_ = static_cast<size_t>(r);
    rx_next_ = 0;
  }
  return rx_[rx_next_++];
}

size_t HostHardware::serial_write(const uint8_t* data, size_t length) {
  const ssize_t w = write(master_, data, length);
  return w < 0 ? 0 : static_cast<size_t>(w);  // a full line drops frames, as a board's does
}

}  // namespace furuta
