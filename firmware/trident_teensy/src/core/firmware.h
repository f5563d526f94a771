// The firmware application: protocol session, commands, safety, pulse, PD and telemetry.
// Everything runs in tick(), called once per 1 kHz control period (the Teensy's IntervalTimer
// ISR, or the host program's loop); bytes come and go through two SPSC rings.
#pragma once

#include <atomic>
#include <cstdarg>
#include <cstdint>

#include "controller.h"
#include "params.h"
#include "protocol.h"
#include "pulse.h"
#include "ring.h"
#include "runaway.h"
#include "safety.h"

#ifndef TRIDENT_FW_BUILD
#define TRIDENT_FW_BUILD 20261213  // build date YYYYMMDD; override with -DTRIDENT_FW_BUILD=
#endif

namespace trident {

struct Sensors {
  int32_t count[2] = {0, 0};  // encoder counts since boot, + = gamma_j positive
  float current[2] = {0.0f, 0.0f};  // [A], signed like the duty
  float bus_voltage = 0.0f;  // [V]
  bool driver_fault = false;  // either motor driver's fault line
};

struct Outputs {
  float duty[2] = {0.0f, 0.0f};  // [-1, 1], + drives gamma_j positive
  bool drive_enable = false;  // driver sleep/enable pins: false = coast
};

class Firmware {
 public:
  static constexpr size_t kRxRing = 1024;
  static constexpr size_t kTxRing = 8192;  // ~140 ms of 1 kHz telemetry
  static constexpr uint16_t kDefaultRateHz = 200;
  static constexpr uint16_t kDefaultWatchdogMs = robot::kWatchdogMs;
  static constexpr uint16_t kMaxTelemetryHz = 1000;
  static constexpr uint32_t kFwHeartbeatMs = 100;

  Firmware();

  // One control period. `now_us` is the free-running microsecond clock (mod 2^32).
  Outputs tick(uint32_t now_us, const Sensors &sensors);
  // The host (re)opened the port (USB DTR rose): the next tick sends a 0x00 so the host's
  // deframer drops any partial frame. Safe to call from loop() while tick() runs in the ISR.
  void port_opened() { port_opened_.store(true, std::memory_order_release); }

  ByteRing<kRxRing> &rx() { return rx_; }  // board pushes received bytes
  ByteRing<kTxRing> &tx() { return tx_; }  // board pops bytes to send

  // Speak as another firmware would (the emulator's --protocol-version / --firmware-build,
  // to test a version mismatch): what HELLO is checked against and VERSION reports.
  void set_identity(uint16_t protocol_version, uint32_t build) {
    protocol_version_ = protocol_version;
    build_ = build;
  }

  // For tests and the host program.
  bool session() const { return session_; }
  bool enabled() const { return safety_.enabled(); }
  uint16_t flags() const { return flags_; }
  const ControlParams &control() const { return ctrl_; }
  uint16_t telemetry_rate_hz() const { return rate_hz_; }
  uint32_t tx_dropped() const { return tx_dropped_; }
  uint16_t rx_errors() const { return rx_errors_; }

 private:
  void handle(const proto::Packet &p);
  void handle_hello(const proto::Packet &p);
  void handle_enable(const proto::Packet &p);
  void handle_pulse(const proto::Packet &p);
  void handle_gains(const proto::Packet &p);
  void handle_config(const proto::Packet &p);
  void stop_pulse(proto::AbortReason reason);
  void report_trip(Trip trip);
  void update_flags();
  // Step the bus filter and the at-rest current means with this tick's sensors.
  void filter_sensors();
  // What stops the motors now; `rate` [rad/s] of this tick. Also steps the runaway detectors.
  Hazards hazards(const float rate[2]);
  bool joint_outside() const;
  // Which joint (0/1) is farthest out, and by how much it exceeds `limit`.
  int worst_joint() const;

  template <class M> void send(const M &msg);
  void ack(const proto::Packet &p);
  void nack(const proto::Packet &p, proto::ErrorCode code);
  void log(proto::LogLevel level, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
  void send_phase(uint32_t id, Phase phase, proto::AbortReason reason);

  ByteRing<kRxRing> rx_;
  ByteRing<kTxRing> tx_;
  proto::Deframer deframer_;
  proto::Packet packet_;
  ControlParams ctrl_;
  MotorParams motor_;
  Safety safety_{kDefaultWatchdogMs};
  PulseRunner pulse_;
  VelocityEstimator est_[2];
  RunawayDetector runaway_[2];

  std::atomic<bool> port_opened_{false};
  uint16_t protocol_version_ = proto::kProtocolVersion;
  uint32_t build_ = TRIDENT_FW_BUILD;
  bool session_ = false;
  uint16_t tx_seq_ = 0;
  uint16_t rx_errors_ = 0;
  uint32_t tx_dropped_ = 0;
  uint32_t tx_dropped_reported_ = 0;
  uint16_t rate_hz_ = kDefaultRateHz;
  uint32_t telemetry_acc_ = 0;
  uint32_t ms_ = 0;  // control ticks since boot = ms clock
  uint32_t now_us_ = 0;
  uint32_t last_fw_heartbeat_ms_ = 0;
  uint16_t flags_ = 0;
  bool low_voltage_logged_ = false;
  float bus_filtered_ = -1.0f;  // [V] low-pass bus (ControlParams::bus_filter_time); <0: unset
  float rest_current_[2] = {0.0f, 0.0f};  // [A] mean current while the motors are off
  bool rest_current_set_ = false;
  // The PD's last command, for the runaway check of the next tick.
  float setpoint_[2] = {0.0f, 0.0f};  // [rad]
  float tau_[2] = {0.0f, 0.0f};  // [N*m]
  // The runaway of the last trip: joint (0/1), error [rad] and rate [rad/s] when it tripped.
  int runaway_joint_ = 0;
  float runaway_error_ = 0.0f;
  float runaway_rate_ = 0.0f;

  // Latest sample, for telemetry and checks.
  Sensors sensors_;
  float gamma_[2] = {0.0f, 0.0f};
  Outputs out_;
};

}  // namespace trident
