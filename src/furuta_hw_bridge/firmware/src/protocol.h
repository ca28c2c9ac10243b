// Serial frame format of the interface board: the C++ side of furuta_hw_bridge/frames.py.
//
// The layouts are documented there (and in docs/firmware.md); tests check this code against that
// module byte for byte. No STL and no Arduino here: it builds with avr-g++ and with the host's g++.
#pragma once

#include <stddef.h>
#include <stdint.h>

namespace furuta {

constexpr uint8_t kSync0 = 0xA5;
constexpr uint8_t kSync1 = 0x5A;

constexpr uint8_t kTypeSensor = 0x01;          // thesis-style board, device -> host
constexpr uint8_t kTypeCommand = 0x02;         // host -> device, ±32767 = ±10 V
constexpr uint8_t kTypeEncoderSensor = 0x03;   // encoder board, device -> host
constexpr uint8_t kTypeInfoRequest = 0x04;     // host -> device
constexpr uint8_t kTypeInfo = 0x05;            // device -> host
constexpr uint8_t kTypeVoltageCommand = 0x06;  // host -> device, mV

constexpr uint8_t kFlagWatchdog = 0x01;  // sensor frames: output zeroed by the command watchdog
constexpr uint8_t kFlagEstop = 0x02;     // sensor frames: emergency stop pressed
constexpr uint8_t kFlagEnable = 0x01;    // command frames: drive the motor

constexpr size_t kSensorLength = 24;         // thesis-style board's sensor frame
constexpr size_t kCommandLength = 12;        // a command of either kind
constexpr size_t kInfoRequestLength = 6;
constexpr size_t kEncoderSensorLength = 20;
constexpr size_t kInfoLength = 24;
constexpr size_t kMaxFrameLength = 24;
constexpr uint8_t kProtocolVersion = 1;

// CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection); check value of "123456789" 0x29B1.
uint16_t crc16_ccitt(const uint8_t* data, size_t length);

// Length of a frame of this type in bytes, 0 for an unknown type.
size_t frame_length(uint8_t type);

struct EncoderSample {
  uint8_t flags;
  uint16_t seq;
  int32_t arm_counts;
  int32_t pendulum_counts;
  uint32_t device_time_us;
};

struct BoardInfo {
  uint32_t arm_counts_per_rev;
  uint32_t pendulum_counts_per_rev;
  uint16_t supply_mv;
  uint8_t fw_major, fw_minor, fw_patch;
  uint16_t watchdog_ms;
  uint16_t rate_hz;
};

// Write the frame into out (at least its length), return its length.
size_t encode_encoder_sensor(const EncoderSample& sample, uint8_t* out);
size_t encode_info(const BoardInfo& info, uint8_t* out);

// A frame the host sends: a command (either type) or an info request.
struct HostFrame {
  uint8_t type;
  uint8_t flags;
  uint16_t seq;
  int16_t value;  // counts (kTypeCommand) or mV (kTypeVoltageCommand); 0 for an info request
};

// Decode a complete, CRC-checked frame of a host type; false for any other type.
bool decode_host_frame(const uint8_t* frame, size_t length, HostFrame* out);

class FrameSink {
 public:
  virtual void on_frame(const uint8_t* frame, size_t length) = 0;

 protected:
  ~FrameSink() = default;
};

// Byte-stream parser with the same decisions and counters as frames.FrameParser: resynchronises
// on the sync bytes, drops a frame with a bad CRC or an unknown type and resumes one byte after
// its sync, so that a real frame starting inside a bad one is not lost.
class FrameParser {
 public:
  void feed(uint8_t byte, FrameSink& sink);

  uint32_t frames_ok = 0;
  uint32_t bad_crc = 0;
  uint32_t bad_type = 0;
  uint32_t bytes_skipped = 0;

 private:
  void drop_front(size_t n);
  uint8_t buffer_[2 * kMaxFrameLength];
  size_t size_ = 0;
};

}  // namespace furuta
