// The firmware core linked for the Teensy 3.5's CPU (Cortex-M4F) without the Arduino board
// layer: one Firmware instance ticked forever, so the linker keeps everything the board keeps
// and arm-none-eabi-size reports the core's flash and RAM. Not run (see Makefile `cross`).
#include "../src/core/firmware.h"

namespace {
trident::Firmware fw;  // static, as in the sketch
volatile int32_t counts[2];
volatile float duty;
}  // namespace

int main() {
  uint32_t now_us = 0;
  for (;;) {
    trident::Sensors s;
    s.count[0] = counts[0];
    s.count[1] = counts[1];
    s.bus_voltage = 11.1f;
    const trident::Outputs out = fw.tick(now_us, s);
    duty = out.duty[0];
    uint8_t b[64];
    fw.tx().pop(b, sizeof b);
    now_us += trident::kControlPeriodUs;
  }
}
