// Instructions per control tick on the Cortex-M4F (QEMU mps2-an386 with -icount shift=0: one
// instruction = 1 ns of virtual time; SysTick counts the 25 MHz system clock, 40 ns each).
// Ticks a session at 1 kHz telemetry with heartbeats, idle and through a pulse.
#include <cstdio>

#include "../src/core/firmware.h"

namespace {
volatile uint32_t *const kSyst = reinterpret_cast<volatile uint32_t *>(0xE000E010);
trident::Firmware fw;
uint16_t seq = 0;

template <class M> void send(const M &msg) {
  uint8_t frame[trident::proto::kMaxFrame];
  fw.rx().push(frame, trident::proto::encode_message(msg, seq++, frame, sizeof frame));
}

uint32_t now() { return kSyst[2]; }  // SYST_CVR, counts down
}  // namespace

int main() {
  kSyst[1] = 0xFFFFFF;  // SYST_RVR
  kSyst[2] = 0;
  kSyst[0] = 5;  // enable, processor clock
  trident::Sensors s;
  s.bus_voltage = 11.1f;
  trident::proto::Hello hello;
  send(hello);
  trident::proto::Config config;
  config.telemetry_rate_hz = 1000;
  config.watchdog_ms = 250;
  send(config);
  send(trident::proto::Enable{});
  uint8_t sink[256];
  uint32_t us = 0;
  for (int phase = 0; phase < 2; ++phase) {
    if (phase == 1) {
      trident::proto::PulseCmd p;
      p.pulse_id = 1;
      p.gamma_max = 1.0f;
      p.omega_c = 10.0f;
      p.omega_e = 10.0f;
      p.rest_time = 0.05f;
      send(p);
    }
    uint64_t total = 0;
    uint32_t worst = 0;
    const int n = 200;
    for (int i = 0; i < n; ++i) {
      if (i % 50 == 0) send(trident::proto::Heartbeat{});
      s.count[0] = i % 7;  // moving encoders
      const uint32_t t0 = now();
      fw.tick(us, s);
      const uint32_t dt = (t0 - now()) & 0xFFFFFF;
      total += dt;
      if (dt > worst) worst = dt;
      while (fw.tx().pop(sink, sizeof sink) > 0) {
      }
      us += 1000;
    }
    // 40 instructions per SysTick count at -icount shift=0 (1 ns each, 25 MHz clock).
    std::printf("%s: %lu instructions per tick (mean), %lu (max), 1 kHz budget 120000 "
                "(120 MHz)\n", phase ? "pulse" : "idle", static_cast<unsigned long>(total * 40 / n),
                static_cast<unsigned long>(worst * 40));
  }
  return 0;
}
