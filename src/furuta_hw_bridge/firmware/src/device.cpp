#include "device.h"

namespace furuta {

Device::Device(HardwareLayer& hw, const DeviceConfig& config)
    : hw_(hw),
      config_(config),
      period_us_(1000000UL / config.rate_hz),
      watchdog_us_(1000UL * config.watchdog_ms) {}

void Device::poll() {
  for (int c = hw_.serial_read(); c >= 0; c = hw_.serial_read()) {
    parser_.feed(static_cast<uint8_t>(c), *this);
  }
  const uint32_t now = hw_.micros_now();
  if (!started_) {
    started_ = true;
    next_due_us_ = now;
  }
  if (static_cast<int32_t>(now - next_due_us_) < 0) return;
  next_due_us_ += period_us_;
  if (static_cast<int32_t>(now - next_due_us_) >= 0) {  // a whole period behind: start over from now
    ++late_periods_;
    next_due_us_ = now + period_us_;
  }
  run_period(now);
}

void Device::on_frame(const uint8_t* frame, size_t length) {
  HostFrame f;
  if (!decode_host_frame(frame, length, &f)) return;  // device-side types: not for us
  if (f.type == kTypeInfoRequest) {
    info_pending_ = true;
    return;
  }
  // kTypeCommand is the thesis board's ±32767 = ±10 V; kTypeVoltageCommand is in mV
  voltage_mv_ = (f.type == kTypeCommand) ? static_cast<int32_t>(f.value) * INT32_C(10000) / INT32_C(32767) : f.value;
  enable_ = (f.flags & kFlagEnable) != 0;
  last_command_us_ = hw_.micros_now();
  have_command_ = true;
  ++commands_;
}

float Device::commanded_duty() const {
  // the bridge's drivers and the motor's start-up voltage swallow the first dead_band_mv of a
  // command: adding them in the command's direction gives the motor what was asked (zero stays zero)
  int32_t mv = voltage_mv_;
  if (mv > 0) mv += config_.dead_band_mv;
  if (mv < 0) mv -= config_.dead_band_mv;
  const float duty = static_cast<float>(mv) / static_cast<float>(config_.supply_mv);
  return duty > 1.0f ? 1.0f : (duty < -1.0f ? -1.0f : duty);
}

void Device::run_period(uint32_t now_us) {
  // sample first, so that the frame's time is the sample's
  const int32_t arm = hw_.arm_counts();
  // the board starts with the pendulum hanging: θ = π there, half a revolution of counts
  const int32_t pendulum = hw_.pendulum_counts() + static_cast<int32_t>(config_.pendulum_counts_per_rev / 2);
  const bool fresh = have_command_ && (now_us - last_command_us_) <= watchdog_us_;
  const bool estop = hw_.estop_pressed();
  if (estop) {
    have_command_ = false;  // after the release, only a new command drives the motor again
  }
  const bool drive = fresh && !estop && enable_;
  hw_.set_output(drive ? commanded_duty() : 0.0f, drive);

  uint8_t flags = 0;
  if (!fresh) flags |= kFlagWatchdog;
  if (estop) flags |= kFlagEstop;
  uint8_t out[kMaxFrameLength];
  const EncoderSample sample{flags, seq_++, arm, pendulum, now_us};
  hw_.serial_write(out, encode_encoder_sensor(sample, out));
  if (info_pending_) {
    const BoardInfo info{config_.arm_counts_per_rev, config_.pendulum_counts_per_rev, config_.supply_mv,
                         kFirmwareMajor, kFirmwareMinor, kFirmwarePatch, config_.watchdog_ms, config_.rate_hz};
    hw_.serial_write(out, encode_info(info, out));
    info_pending_ = false;
  }
  ++periods_;
}

}  // namespace furuta
