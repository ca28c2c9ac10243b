#include "protocol.h"

#include <string.h>

namespace furuta {

namespace {

void put_u16(uint8_t* p, uint16_t v) {
  p[0] = static_cast<uint8_t>(v);
  p[1] = static_cast<uint8_t>(v >> 8);
}

void put_u32(uint8_t* p, uint32_t v) {
  put_u16(p, static_cast<uint16_t>(v));
  put_u16(p + 2, static_cast<uint16_t>(v >> 16));
}

uint16_t get_u16(const uint8_t* p) { return static_cast<uint16_t>(p[0] | (p[1] << 8)); }

// Sync bytes in front, CRC over type .. last field behind.
size_t finish_frame(uint8_t* out, size_t length) {
  out[0] = kSync0;
  out[1] = kSync1;
  put_u16(out + length - 2, crc16_ccitt(out + 2, length - 4));
  return length;
}

}  // namespace

uint16_t crc16_ccitt(const uint8_t* data, size_t length) {
  uint16_t crc = 0xFFFF;
  for (size_t i = 0; i < length; ++i) {
    crc ^= static_cast<uint16_t>(data[i]) << 8;
    for (int bit = 0; bit < 8; ++bit) {
      crc = (crc & 0x8000) ? static_cast<uint16_t>((crc << 1) ^ 0x1021) : static_cast<uint16_t>(crc << 1);
    }
  }
  return crc;
}

size_t frame_length(uint8_t type) {
  switch (type) {
    case kTypeSensor: return kSensorLength;
    case kTypeCommand: return kCommandLength;
    case kTypeEncoderSensor: return kEncoderSensorLength;
    case kTypeInfoRequest: return kInfoRequestLength;
    case kTypeInfo: return kInfoLength;
    case kTypeVoltageCommand: return kCommandLength;
    default: return 0;
  }
}

size_t encode_encoder_sensor(const EncoderSample& s, uint8_t* out) {
  out[2] = kTypeEncoderSensor;
  out[3] = s.flags;
  put_u16(out + 4, s.seq);
  put_u32(out + 6, static_cast<uint32_t>(s.arm_counts));
  put_u32(out + 10, static_cast<uint32_t>(s.pendulum_counts));
  put_u32(out + 14, s.device_time_us);
  return finish_frame(out, kEncoderSensorLength);
}

size_t encode_info(const BoardInfo& info, uint8_t* out) {
  out[2] = kTypeInfo;
  out[3] = kProtocolVersion;
  put_u32(out + 4, info.arm_counts_per_rev);
  put_u32(out + 8, info.pendulum_counts_per_rev);
  put_u16(out + 12, info.supply_mv);
  out[14] = info.fw_major;
  out[15] = info.fw_minor;
  out[16] = info.fw_patch;
  out[17] = 0;
  put_u16(out + 18, info.watchdog_ms);
  put_u16(out + 20, info.rate_hz);
  return finish_frame(out, kInfoLength);
}

bool decode_host_frame(const uint8_t* frame, size_t length, HostFrame* out) {
  const uint8_t type = frame[2];
  if (type == kTypeInfoRequest && length == kInfoRequestLength) {
    *out = HostFrame{type, 0, 0, 0};
    return true;
  }
  if ((type == kTypeCommand || type == kTypeVoltageCommand) && length == kCommandLength) {
    *out = HostFrame{type, frame[3], get_u16(frame + 4), static_cast<int16_t>(get_u16(frame + 6))};
    return true;
  }
  return false;
}

void FrameParser::drop_front(size_t n) {
  memmove(buffer_, buffer_ + n, size_ - n);
  size_ -= n;
}

void FrameParser::feed(uint8_t byte, FrameSink& sink) {
  buffer_[size_++] = byte;
  for (;;) {
    if (size_ == 0) return;
    size_t start = 0;
    while (start + 1 < size_ && !(buffer_[start] == kSync0 && buffer_[start + 1] == kSync1)) ++start;
    if (start + 1 >= size_) {  // no sync: keep a last A5, it may be the first half of one
      const size_t keep = (buffer_[size_ - 1] == kSync0) ? 1 : 0;
      bytes_skipped += static_cast<uint32_t>(size_ - keep);
      drop_front(size_ - keep);
      return;
    }
    if (start) {
      bytes_skipped += static_cast<uint32_t>(start);
      drop_front(start);
    }
    if (size_ < 3) return;
    const size_t length = frame_length(buffer_[2]);
    if (length == 0) {
      ++bad_type;
      ++bytes_skipped;
      drop_front(1);
      continue;
    }
    if (size_ < length) return;
    if (crc16_ccitt(buffer_ + 2, length - 4) != get_u16(buffer_ + length - 2)) {
      ++bad_crc;
      ++bytes_skipped;
      drop_front(1);
      continue;
    }
    ++frames_ok;
    sink.on_frame(buffer_, length);
    drop_front(length);
  }
}

}  // namespace furuta
