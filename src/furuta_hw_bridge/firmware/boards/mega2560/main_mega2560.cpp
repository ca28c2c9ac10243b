// Entry points of the reference firmware for the Arduino core (setup / loop).
#include <Arduino.h>

#include "../../src/device.h"
#include "config.h"
#include "hardware_mega2560.h"

namespace {

furuta::Mega2560Hardware hardware;
const furuta::DeviceConfig kConfig{furuta::board::kArmCountsPerRev, furuta::board::kPendulumCountsPerRev,
                                   furuta::board::kSupplyMillivolts, furuta::board::kRateHz,
                                   furuta::board::kWatchdogMs, furuta::board::kDeadBandMillivolts};
furuta::Device device(hardware, kConfig);

}  // namespace

void setup() { hardware.begin(); }

void loop() { device.poll(); }
