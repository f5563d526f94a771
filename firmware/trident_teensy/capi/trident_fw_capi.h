// A small C ABI over the firmware core, for the emulator (Python ctypes) and any other host
// program that supplies its own plant: the same core the board runs, byte for byte.
//
// One instance is one board: feed it the host's bytes, tick it at 1 kHz with the sensor
// readings, take the bytes it sends and apply its drive outputs to the plant.
#pragma once

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define TRIDENT_FW_ABI_VERSION 1

typedef struct trident_fw trident_fw;

typedef struct {
  int32_t count[2];     // encoder counts since boot, + = gamma_j positive
  float current[2];     // [A], signed like the duty
  float bus_voltage;    // [V]
  uint8_t driver_fault; // either motor driver's fault line (0/1)
} trident_fw_sensors;

typedef struct {
  float duty[2];         // [-1, 1], + drives gamma_j positive
  uint8_t drive_enable;  // 0 = coast
} trident_fw_outputs;

int trident_fw_abi_version(void);
// Boot: the tx ring already holds the leading 0x00 and the boot LOG.
trident_fw *trident_fw_new(void);
void trident_fw_free(trident_fw *fw);
// Speak as another firmware (to test a version mismatch); before the first tick.
void trident_fw_set_identity(trident_fw *fw, uint16_t protocol_version, uint32_t build);
// Bytes the rx ring can take now (what the board's loop() reads from USB).
size_t trident_fw_rx_free(const trident_fw *fw);
// Push up to `len` received bytes; returns how many were taken (at most rx_free).
size_t trident_fw_feed(trident_fw *fw, const uint8_t *data, size_t len);
// Pop up to `cap` bytes to send; returns how many were written to `out`.
size_t trident_fw_take(trident_fw *fw, uint8_t *out, size_t cap);
// One 1 kHz control period at the free-running microsecond clock `now_us`.
void trident_fw_tick(trident_fw *fw, uint32_t now_us, const trident_fw_sensors *sensors,
                     trident_fw_outputs *outputs);
// The host reopened the port: the next tick sends a leading 0x00.
void trident_fw_port_opened(trident_fw *fw);
uint16_t trident_fw_flags(const trident_fw *fw);
uint16_t trident_fw_rx_errors(const trident_fw *fw);
uint32_t trident_fw_tx_dropped(const trident_fw *fw);
int trident_fw_session(const trident_fw *fw);
float trident_fw_rad_per_count(void);

#ifdef __cplusplus
}
#endif
