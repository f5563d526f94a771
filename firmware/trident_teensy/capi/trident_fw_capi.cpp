// C ABI over trident::Firmware (see trident_fw_capi.h).
#include "trident_fw_capi.h"

#include <new>

#include "../src/core/firmware.h"

struct trident_fw {
  trident::Firmware core;
};

extern "C" {

int trident_fw_abi_version(void) { return TRIDENT_FW_ABI_VERSION; }

trident_fw *trident_fw_new(void) { return new (std::nothrow) trident_fw(); }

void trident_fw_free(trident_fw *fw) { delete fw; }

void trident_fw_set_identity(trident_fw *fw, uint16_t protocol_version, uint32_t build) {
  fw->core.set_identity(protocol_version, build);
}

size_t trident_fw_rx_free(const trident_fw *fw) {
  return const_cast<trident_fw *>(fw)->core.rx().free_space();
}

size_t trident_fw_feed(trident_fw *fw, const uint8_t *data, size_t len) {
  const size_t room = fw->core.rx().free_space();
  const size_t n = len < room ? len : room;
  if (n > 0) fw->core.rx().push(data, n);
  return n;
}

size_t trident_fw_take(trident_fw *fw, uint8_t *out, size_t cap) {
  return fw->core.tx().pop(out, cap);
}

void trident_fw_tick(trident_fw *fw, uint32_t now_us, const trident_fw_sensors *sensors,
                     trident_fw_outputs *outputs) {
  trident::Sensors s;
  for (int j = 0; j < 2; ++j) {
    s.count[j] = sensors->count[j];
    s.current[j] = sensors->current[j];
  }
  s.bus_voltage = sensors->bus_voltage;
  s.driver_fault = sensors->driver_fault != 0;
  const trident::Outputs o = fw->core.tick(now_us, s);
  outputs->duty[0] = o.duty[0];
  outputs->duty[1] = o.duty[1];
  outputs->drive_enable = o.drive_enable ? 1 : 0;
}

void trident_fw_port_opened(trident_fw *fw) { fw->core.port_opened(); }

uint16_t trident_fw_flags(const trident_fw *fw) { return fw->core.flags(); }

uint16_t trident_fw_rx_errors(const trident_fw *fw) { return fw->core.rx_errors(); }

uint32_t trident_fw_tx_dropped(const trident_fw *fw) { return fw->core.tx_dropped(); }

int trident_fw_session(const trident_fw *fw) { return fw->core.session() ? 1 : 0; }

float trident_fw_rad_per_count(void) { return trident::kRadPerCount; }

}  // extern "C"
