// furuta_firmware_avr: the Arduino Mega 2560 image (the .elf `make setup` builds) running under
// simavr, wired as the reference board is (boards/mega2560/config.h, docs/firmware.md "Wiring"):
//
//   UART0 (the Mega's USB serial)  <-> a pseudo-terminal that hw_bridge opens like /dev/ttyACM0;
//                                      opening it resets the MCU, as the Mega's DTR line does
//   pins 2 / 3 (PE4 / PE5)         <-  arm encoder A / B, quadrature edges from the plant's counts
//   pins 18 / 19 (PD3 / PD2)       <-  pendulum encoder A / B
//   pin 11 (OC1A, PB5)             ->  PWM duty: OCR1A / ICR1 while OC1A drives the pin
//   pin 12 (PB6) / pin 10 (PB4)    ->  direction (high = positive) / H-bridge enable
//   pin 7 (PH4)                    <-  e-stop, normally closed to GND: high while pressed
//
// The wiring above is the board's, fixed here as copper is: an image built with another pin map
// in config.h is the wrong image for this board, and the tests see it.
//
//   furuta_firmware_avr ELF [--link PATH] [--period-us N] [--probe HEX] [--profile]
//
// It speaks furuta_firmware_host's record protocol (host/plant_records.h) on stdin / stdout, one
// record per device period, with one difference: the device's clock is the simulated MCU's cycle
// count, so a record at t_us runs the MCU up to that time (the first record, one period) while the
// encoder edges from the last record's counts to this one's come evenly spread over those cycles.
// The commands field counts the command frames whose last byte the MCU's UART was handed (the
// image's own counter is not visible from outside, as on a real board). Before the first stderr
// line (the pty's path) it boots the image, sends it the --probe bytes (hw_bridge's info request)
// and prints "probe <hex>" with everything the image sent back as the second line, then resets.
// --profile adds the timing of the encoder interrupts and of commands to its exit report.
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <deque>
#include <string>
#include <vector>

#include "sim_avr.h"
#include "sim_elf.h"
#include "sim_irq.h"
#include "sim_io.h"
#include "avr_ioport.h"
#include "avr_uart.h"

#include "../host/plant_records.h"
#include "../src/protocol.h"

namespace {

constexpr uint32_t kCpuHz = 16000000;
constexpr uint64_t kCyclesPerUs = kCpuHz / 1000000;
// ATmega2560 data-space addresses (datasheet, "Register Summary")
constexpr uint16_t kDdrb = 0x24, kPortb = 0x25, kTccr1a = 0x80, kIcr1 = 0x86, kOcr1a = 0x88;
constexpr uint8_t kCom1a1 = 1 << 7;
constexpr uint8_t kPwmBit = 5, kEnableBit = 4, kDirBit = 6;
// interrupt vectors are 4 bytes apart; INTn is vector n + 1
constexpr uint32_t kVectorInt2 = 3 * 4, kVectorInt5 = 6 * 4;

[[noreturn]] void fail(const char* what) {
  fprintf(stderr, "furuta_firmware_avr: %s\n", what);
  exit(2);
}

// A wire from outside onto an input pin: the level it drives, held against the image's pull-up
// (simavr's "external" port state is what an input pin reads when its port register changes).
struct Wire {
  avr_t* avr = nullptr;
  char port = 0;
  uint8_t bit = 0;
  avr_irq_t* irq = nullptr;

  void attach(avr_t* a, char p, uint8_t b) {
    avr = a;
    port = p;
    bit = b;
    irq = avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ(p), b);
  }
  void set(bool level) const {
    static uint8_t mask[128], value[128];  // per port: which pins the board drives, and how
    const int p = port & 0x7f;
    const uint8_t m = static_cast<uint8_t>(1u << bit);
    mask[p] |= m;
    value[p] = static_cast<uint8_t>(level ? value[p] | m : value[p] & ~m);
    avr_ioport_external_t e;
    e.name = static_cast<unsigned>(p);
    e.mask = mask[p];
    e.value = value[p];
    avr_ioctl(avr, AVR_IOCTL_IOPORT_SET_EXTERNAL(port), &e);
    avr_raise_irq(irq, level ? 1 : 0);
  }
};

// One incremental encoder: its two channels on two pins, Gray code 00 01 11 10 forward (A is the
// high bit, as the board's interrupt reads it).
struct Encoder {
  Wire a, b;
  int64_t count = 0;   // edges the harness has put on the wires
  int64_t target = 0;  // where this record's edges lead
  uint64_t first_edge = 0, spacing = 0;
  uint64_t edges_left = 0;

  void drive() const {
    static const uint8_t kGray[4] = {0, 1, 3, 2};
    const uint8_t ab = kGray[count & 3];
    a.set((ab >> 1) & 1);
    b.set(ab & 1);
  }
  void plan(int64_t to, uint64_t start, uint64_t cycles) {
    target = to;
    edges_left = static_cast<uint64_t>(to > count ? to - count : count - to);
    spacing = edges_left ? std::max<uint64_t>(1, cycles / edges_left) : 0;
    first_edge = start + spacing / 2;
  }
  uint64_t next_edge() const { return edges_left ? first_edge : UINT64_MAX; }
  void edge() {
    count += target > count ? 1 : -1;
    drive();
    --edges_left;
    first_edge += spacing;
  }
};

struct Stats {
  uint64_t n = 0, sum = 0, max = 0;
  void add(uint64_t v) { ++n; sum += v; max = std::max(max, v); }
};

class Board final : private furuta::FrameSink {
 public:
  Board(const char* elf_path, bool profile) : profile_(profile) {
    elf_firmware_t fw;
    memset(&fw, 0, sizeof fw);
    if (elf_read_firmware(elf_path, &fw) != 0) fail("cannot read the ELF image");
    avr_ = avr_make_mcu_by_name("atmega2560");
    if (avr_ == nullptr) fail("this simavr has no atmega2560 core");
    avr_init(avr_);
    avr_load_firmware(avr_, &fw);
    avr_->frequency = kCpuHz;
    avr_->sleep = [](avr_t*, avr_cycle_count_t) {};  // simulated time only: never wait on the wall clock
    uint32_t flags = 0;  // no console echo, no sleeping while the image polls an empty UART
    avr_ioctl(avr_, AVR_IOCTL_UART_GET_FLAGS('0'), &flags);
    flags &= ~(AVR_UART_FLAG_STDIO | AVR_UART_FLAG_POLL_SLEEP);
    avr_ioctl(avr_, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);
    avr_irq_register_notify(avr_io_getirq(avr_, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT),
                            [](avr_irq_t*, uint32_t v, void* p) {
                              static_cast<Board*>(p)->tx_.push_back(static_cast<uint8_t>(v));
                            }, this);
    avr_irq_register_notify(avr_io_getirq(avr_, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XON),
                            [](avr_irq_t*, uint32_t, void* p) { static_cast<Board*>(p)->xon_ = true; }, this);
    avr_irq_register_notify(avr_io_getirq(avr_, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XOFF),
                            [](avr_irq_t*, uint32_t, void* p) { static_cast<Board*>(p)->xon_ = false; }, this);
    uart_in_ = avr_io_getirq(avr_, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
    arm_.a.attach(avr_, 'E', 4);
    arm_.b.attach(avr_, 'E', 5);
    pendulum_.a.attach(avr_, 'D', 3);
    pendulum_.b.attach(avr_, 'D', 2);
    estop_.attach(avr_, 'H', 4);
    drive_inputs();
  }

  // Power-on or reset: the MCU starts over, the wires keep their levels.
  void reset() {
    avr_reset(avr_);
    drive_inputs();
    rx_.clear();
    parser_ = furuta::FrameParser();
    xon_ = true;
  }

  // Run the MCU for `cycles`, the encoders moving to the given counts on the way.
  void run(uint64_t cycles, int64_t arm_to, int64_t pendulum_to, bool estop) {
    if (estop != estop_level_) {
      estop_level_ = estop;
      estop_.set(estop);
    }
    const uint64_t start = avr_->cycle, end = start + cycles;
    arm_.plan(arm_to, start, cycles);
    pendulum_.plan(pendulum_to, start, cycles);
    while (avr_->cycle < end) {
      if (avr_->state == cpu_Crashed || avr_->state == cpu_Done) fail("the simulated MCU stopped");
      while (arm_.next_edge() <= avr_->cycle) edge(arm_);
      while (pendulum_.next_edge() <= avr_->cycle) edge(pendulum_);
      if (xon_ && !rx_.empty()) feed_uart();
      avr_run(avr_);
      if (profile_) watch();
    }
    // edges the spacing rounded past the end of the record come now
    while (arm_.edges_left) edge(arm_);
    while (pendulum_.edges_left) edge(pendulum_);
  }

  // The H-bridge as the pins drive it: duty in [-1, 1], enabled.
  void output(float* duty, bool* enabled) const {
    const uint8_t ddrb = avr_->data[kDdrb], portb = avr_->data[kPortb];
    const auto pin_high = [&](uint8_t bit) { return (ddrb >> bit & 1) && (portb >> bit & 1); };
    float magnitude = 0.0f;
    if ((avr_->data[kTccr1a] & kCom1a1) && (ddrb >> kPwmBit & 1)) {
      const unsigned top = avr_->data[kIcr1] | avr_->data[kIcr1 + 1] << 8;
      const unsigned compare = avr_->data[kOcr1a] | avr_->data[kOcr1a + 1] << 8;
      magnitude = top ? std::min(1.0f, static_cast<float>(compare) / static_cast<float>(top)) : 0.0f;
    } else if (pin_high(kPwmBit)) {
      magnitude = 1.0f;  // the pin held high: full duty
    }
    *enabled = pin_high(kEnableBit);
    *duty = pin_high(kDirBit) ? magnitude : -magnitude;
  }

  std::deque<uint8_t> rx_;     // bytes from the port, waiting for the UART
  std::vector<uint8_t> tx_;    // bytes the UART sent, for the port
  uint32_t commands_ = 0;      // command frames whose last byte the UART was handed
  avr_t* avr_ = nullptr;

  std::string profile_report() const {
    char text[400];
    const auto mean = [](const Stats& s) { return s.n ? static_cast<double>(s.sum) / static_cast<double>(s.n) : 0.0; };
    snprintf(text, sizeof text,
             "; encoder interrupts: %llu, %.1f cycles mean / %llu max from the edge to the return "
             "(%.1f / %llu in the handler); commands: %llu changed the output, %.0f cycles mean / %llu max "
             "from the last byte to the new output",
             static_cast<unsigned long long>(edge_to_return_.n), mean(edge_to_return_),
             static_cast<unsigned long long>(edge_to_return_.max), mean(in_handler_),
             static_cast<unsigned long long>(in_handler_.max), static_cast<unsigned long long>(latency_.n),
             mean(latency_), static_cast<unsigned long long>(latency_.max));
    return text;
  }

 private:
  void drive_inputs() {
    arm_.drive();
    pendulum_.drive();
    estop_.set(estop_level_);
  }

  void edge(Encoder& e) {
    e.edge();
    if (profile_ && pending_edge_ == 0) pending_edge_ = avr_->cycle;
  }

  void feed_uart() {
    const uint8_t byte = rx_.front();
    rx_.pop_front();
    avr_raise_irq(uart_in_, byte);
    parser_.feed(byte, *this);
  }

  void on_frame(const uint8_t* frame, size_t length) override {
    furuta::HostFrame f;
    if (!furuta::decode_host_frame(frame, length, &f)) return;
    if (f.type == furuta::kTypeCommand || f.type == furuta::kTypeVoltageCommand) {
      ++commands_;
      if (profile_) {
        command_at_ = avr_->cycle;
        output_at_command_ = output_bytes();
      }
    }
  }

  uint32_t output_bytes() const {
    return static_cast<uint32_t>(avr_->data[kOcr1a]) | avr_->data[kOcr1a + 1] << 8 |
           static_cast<uint32_t>(avr_->data[kPortb] & (1 << kEnableBit | 1 << kDirBit)) << 16;
  }

  // Profiling, after each instruction: an encoder interrupt from its vector to its return (the
  // I flag set again by reti), and a command from its last byte to the output changing.
  void watch() {
    const bool interrupts_on = avr_->sreg[S_I] != 0;
    if (handler_since_ == 0 && avr_->pc >= kVectorInt2 && avr_->pc <= kVectorInt5 && avr_->pc % 4 == 0) {
      handler_since_ = avr_->cycle;
    } else if (handler_since_ != 0 && interrupts_on) {
      in_handler_.add(avr_->cycle - handler_since_);
      if (pending_edge_ != 0) edge_to_return_.add(avr_->cycle - pending_edge_);
      handler_since_ = pending_edge_ = 0;
    }
    if (command_at_ != 0 && output_bytes() != output_at_command_) {
      latency_.add(avr_->cycle - command_at_);
      command_at_ = 0;
    }
  }

  bool profile_;
  bool xon_ = true;
  bool estop_level_ = false;
  avr_irq_t* uart_in_ = nullptr;
  Wire estop_;
  Encoder arm_, pendulum_;
  furuta::FrameParser parser_;
  uint64_t pending_edge_ = 0, handler_since_ = 0, command_at_ = 0;
  uint32_t output_at_command_ = 0;
  Stats edge_to_return_, in_handler_, latency_;
};

class Port {
 public:
  explicit Port(const char* link) {
    master_ = posix_openpt(O_RDWR | O_NOCTTY);
    if (master_ < 0 || grantpt(master_) != 0 || unlockpt(master_) != 0) fail("posix_openpt");
    const char* name = ptsname(master_);
    if (name == nullptr) fail("ptsname");
    path_ = name;
    // raw once, then closed: while no one holds the other end the master reports a hang-up,
    // which is how an open (the Mega's reset) is seen
    const int slave = open(name, O_RDWR | O_NOCTTY);
    if (slave < 0) fail(name);
    termios tio;
    if (tcgetattr(slave, &tio) != 0) fail("tcgetattr");
    cfmakeraw(&tio);
    if (tcsetattr(slave, TCSANOW, &tio) != 0) fail("tcsetattr");
    close(slave);
    fcntl(master_, F_SETFL, fcntl(master_, F_GETFL) | O_NONBLOCK);
    if (link != nullptr && link[0] != '\0') {
      unlink(link);
      if (symlink(name, link) != 0) fail(link);
    }
  }
  ~Port() { close(master_); }

  // Whether someone has the port open now.
  bool open_now() const {
    pollfd p{master_, POLLIN, 0};
    poll(&p, 1, 0);
    return (p.revents & POLLHUP) == 0;
  }
  void read_into(std::deque<uint8_t>* rx) const {
    uint8_t buf[4096];
    for (ssize_t r; (r = read(master_, buf, sizeof buf)) > 0;) rx->insert(rx->end(), buf, buf + r);
  }
  void write_out(std::vector<uint8_t>* tx) const {
    if (!tx->empty()) {
      const ssize_t w = write(master_, tx->data(), tx->size());  // a full line drops, as USB's does
      (void)w;
    }
    tx->clear();
  }
  const std::string& path() const { return path_; }

 private:
  int master_ = -1;
  std::string path_;
};

std::vector<uint8_t> from_hex(const char* hex) {
  std::vector<uint8_t> out;
  for (size_t i = 0; hex[i] && hex[i + 1]; i += 2) {
    unsigned v;
    if (sscanf(hex + i, "%2x", &v) != 1) fail("--probe: not hex");
    out.push_back(static_cast<uint8_t>(v));
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  const char* elf = nullptr;
  const char* link = "";
  const char* probe = "";
  uint64_t period_us = 1000;
  bool profile = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--link" && i + 1 < argc) link = argv[++i];
    else if (a == "--probe" && i + 1 < argc) probe = argv[++i];
    else if (a == "--period-us" && i + 1 < argc) period_us = strtoull(argv[++i], nullptr, 10);
    else if (a == "--profile") profile = true;
    else if (a[0] != '-' && elf == nullptr) elf = argv[i];
    else {
      fprintf(stderr, "furuta_firmware_avr: unknown argument %s\n", argv[i]);
      return 2;
    }
  }
  if (elf == nullptr) fail("usage: furuta_firmware_avr ELF [--link PATH] [--period-us N] [--probe HEX] [--profile]");
  if (period_us == 0) fail("--period-us = 0: must be positive");
  signal(SIGPIPE, SIG_IGN);
  Board board(elf, profile);
  // boot, the probe's answer, then power-on again: the MCU the port's user meets is a fresh one
  board.run(20000 * kCyclesPerUs, 0, 0, false);
  board.tx_.clear();
  const std::vector<uint8_t> probe_bytes = from_hex(probe);
  board.rx_.assign(probe_bytes.begin(), probe_bytes.end());
  board.run(10000 * kCyclesPerUs, 0, 0, false);
  std::string answer;
  for (uint8_t b : board.tx_) {
    char h[3];
    snprintf(h, sizeof h, "%02x", b);
    answer += h;
  }
  board.tx_.clear();
  board.commands_ = 0;
  board.reset();
  Port port(link);
  fprintf(stderr, "%s\nprobe %s\n", port.path().c_str(), answer.c_str());
  fflush(stderr);

  bool was_open = false;
  uint64_t records = 0, resets = 0;
  uint32_t last_t_us = 0;
  const uint64_t started_at = board.avr_->cycle;
  furuta::PlantInputs in;
  while (furuta::read_plant_inputs(STDIN_FILENO, &in)) {
    const bool open_now = port.open_now();
    if (open_now && !was_open) {  // the Mega's DTR reset: the port's user meets a fresh MCU
      board.reset();
      ++resets;
    }
    was_open = open_now;
    if (open_now) port.read_into(&board.rx_);
    const uint64_t us = records == 0 ? period_us : static_cast<uint32_t>(in.t_us - last_t_us);
    last_t_us = in.t_us;
    board.run(us * kCyclesPerUs, in.arm_counts, in.pendulum_counts, in.estop != 0);
    if (open_now) port.write_out(&board.tx_);
    else board.tx_.clear();  // no one listening: what the USB side cannot deliver is gone
    float duty;
    bool enabled;
    board.output(&duty, &enabled);
    if (!furuta::write_plant_output(STDOUT_FILENO, duty, enabled, board.commands_)) break;
    ++records;
  }
  fprintf(stderr, "furuta_firmware_avr: %llu records, %.3f s simulated, %llu resets by a port open, %u commands%s\n",
          static_cast<unsigned long long>(records),
          static_cast<double>(board.avr_->cycle - started_at) / kCpuHz,
          static_cast<unsigned long long>(resets), board.commands_,
          profile ? board.profile_report().c_str() : "");
  if (link[0] != '\0') unlink(link);
  return 0;
}
