// furuta_firmware_host: the firmware's logic (src/) built natively over the host hardware layer.
//
//   furuta_firmware_host [--link PATH] [--rate-hz N] [--watchdog-ms N] [--supply-mv N]
//                        [--arm-cpr N] [--pendulum-cpr N] [--dead-band-mv N]
//       the board: prints the pty's device path as the first line on stderr, then runs one device
//       period per record from the plant on stdin (hardware_host.h), until stdin ends.
//   furuta_firmware_host --codec
//       the frame code alone, one request per line on stdin, answers on stdout (the tests'
//       byte-for-byte comparison with frames.py):
//         S flags seq arm pendulum t_us                 -> S <encoder sensor frame, hex>
//         I arm_cpr pend_cpr supply_mv maj min pat wd_ms rate_hz -> I <info frame, hex>
//         P <hex stream>   -> per accepted frame F <hex> (and H type flags seq value for a host
//                             frame), then C frames_ok bad_crc bad_type bytes_skipped
//                             (a fresh parser per line)
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../src/device.h"
#include "../src/protocol.h"
#include "hardware_host.h"

namespace {

using furuta::FrameParser;

void print_hex(const char* tag, const uint8_t* data, size_t n) {
  printf("%s ", tag);
  for (size_t i = 0; i < n; ++i) printf("%02x", data[i]);
  printf("\n");
}

class PrintingSink final : public furuta::FrameSink {
 public:
  void on_frame(const uint8_t* frame, size_t length) override {
    print_hex("F", frame, length);
    furuta::HostFrame f;
    if (furuta::decode_host_frame(frame, length, &f)) {
      printf("H %u %u %u %d\n", f.type, f.flags, f.seq, f.value);
    }
  }
};

int hex_digit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

int run_codec() {
  static char line[1 << 20];
  uint8_t out[furuta::kMaxFrameLength];
  while (fgets(line, sizeof line, stdin) != nullptr) {
    if (line[0] == 'S') {
      unsigned flags, seq;
      long arm, pendulum;
      unsigned long t_us;
      if (sscanf(line + 1, "%u %u %ld %ld %lu", &flags, &seq, &arm, &pendulum, &t_us) != 5) return 2;
      const furuta::EncoderSample s{static_cast<uint8_t>(flags), static_cast<uint16_t>(seq),
                                    static_cast<int32_t>(arm), static_cast<int32_t>(pendulum),
                                    static_cast<uint32_t>(t_us)};
      print_hex("S", out, furuta::encode_encoder_sensor(s, out));
    } else if (line[0] == 'I') {
      unsigned long arm, pend;
      unsigned supply, major, minor, patch, wd, rate;
      if (sscanf(line + 1, "%lu %lu %u %u %u %u %u %u", &arm, &pend, &supply, &major, &minor, &patch, &wd,
                 &rate) != 8) {
        return 2;
      }
      const furuta::BoardInfo info{static_cast<uint32_t>(arm), static_cast<uint32_t>(pend),
                                   static_cast<uint16_t>(supply), static_cast<uint8_t>(major),
                                   static_cast<uint8_t>(minor), static_cast<uint8_t>(patch),
                                   static_cast<uint16_t>(wd), static_cast<uint16_t>(rate)};
      print_hex("I", out, furuta::encode_info(info, out));
    } else if (line[0] == 'P') {
      FrameParser parser;
      PrintingSink sink;
      for (const char* p = line + 2; hex_digit(p[0]) >= 0 && hex_digit(p[1]) >= 0; p += 2) {
        parser.feed(static_cast<uint8_t>(hex_digit(p[0]) * 16 + hex_digit(p[1])), sink);
      }
      printf("C %lu %lu %lu %lu\n", static_cast<unsigned long>(parser.frames_ok),
             static_cast<unsigned long>(parser.bad_crc), static_cast<unsigned long>(parser.bad_type),
             static_cast<unsigned long>(parser.bytes_skipped));
    } else {
      fprintf(stderr, "furuta_firmware_host --codec: unknown request %.20s\n", line);
      return 2;
    }
  }
  return 0;
}

unsigned long option(int argc, char** argv, const char* name, unsigned long fallback, unsigned long lo,
                     unsigned long hi) {
  for (int i = 1; i + 1 < argc; ++i) {
    if (strcmp(argv[i], name) == 0) {
      char* end = nullptr;
      const unsigned long v = strtoul(argv[i + 1], &end, 10);
      if (*end != '\0' || v < lo || v > hi) {
        fprintf(stderr, "furuta_firmware_host: %s = %s: must be an integer in [%lu, %lu]\n", name, argv[i + 1],
                lo, hi);
        exit(2);
      }
      return v;
    }
  }
  return fallback;
}

const char* text_option(int argc, char** argv, const char* name) {
  for (int i = 1; i + 1 < argc; ++i) {
    if (strcmp(argv[i], name) == 0) return argv[i + 1];
  }
  return "";
}

}  // namespace

int main(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    if (strcmp(argv[i], "--codec") == 0) return run_codec();
  }
  const furuta::DeviceConfig config{
      static_cast<uint32_t>(option(argc, argv, "--arm-cpr", 4096, 4, 1UL << 30)),
      static_cast<uint32_t>(option(argc, argv, "--pendulum-cpr", 4096, 4, 1UL << 30)),
      static_cast<uint16_t>(option(argc, argv, "--supply-mv", 12000, 1000, 32767)),
      static_cast<uint16_t>(option(argc, argv, "--rate-hz", 1000, 10, 10000)),
      static_cast<uint16_t>(option(argc, argv, "--watchdog-ms", 50, 1, 60000)),
      static_cast<uint16_t>(option(argc, argv, "--dead-band-mv", 0, 0, 32767)),
  };
  furuta::HostHardware hw(text_option(argc, argv, "--link"));
  fprintf(stderr, "%s\n", hw.device_path());
  fflush(stderr);
  if (!hw.read_inputs()) return 0;  // the clock starts with the plant's first record
  furuta::Device device(hw, config);
  do {
    device.poll();
    if (!hw.write_output(device.commands())) break;
  } while (hw.read_inputs());
  fprintf(stderr, "furuta_firmware_host: %lu periods, %lu late, %lu commands, %lu bad crc\n",
          static_cast<unsigned long>(device.periods()), static_cast<unsigned long>(device.late_periods()),
          static_cast<unsigned long>(device.commands()), static_cast<unsigned long>(device.parser().bad_crc));
  return 0;
}
