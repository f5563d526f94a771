// Trident serial protocol v3 (docs/protocol.md): packet framing, the
// streaming deframer, and every message layout. The driver's protocol_vectors.txt is the judge.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>

#include "robot_params.h"

namespace trident {
namespace proto {

constexpr uint16_t kProtocolVersion = 3;
constexpr size_t kHeaderSize = 3;  // msg_type u8 + seq u16
constexpr size_t kCrcSize = 2;
constexpr size_t kMaxPayload = 240;
constexpr size_t kMinPacket = kHeaderSize + kCrcSize;
constexpr size_t kMaxPacket = kHeaderSize + kMaxPayload + kCrcSize;
constexpr size_t kMaxEncoded = kMaxPacket + 1 + kMaxPacket / 254;  // 246
constexpr size_t kMaxFrame = kMaxEncoded + 1;                       // with the 0x00

enum class MsgType : uint8_t {
  kHello = 0x01,
  kHeartbeat = 0x02,
  kEnable = 0x03,
  kDisable = 0x04,
  kEstop = 0x05,
  kPulse = 0x06,
  kGains = 0x07,
  kConfig = 0x08,
  kTelemetry = 0x80,
  kVersion = 0x81,
  kFwHeartbeat = 0x82,
  kAck = 0x83,
  kNack = 0x84,
  kPulseEvent = 0x85,
  kLog = 0x86,
};

enum class AbortReason : uint8_t {
  kNone = 0,
  kEstop = 1,
  kDisabled = 2,
  kWatchdog = 3,
  kHello = 4,
  kJointLimit = 5,   // protocol 2: a joint left its limit
  kDriverFault = 6,  // protocol 2: a motor driver reported a fault
  kRunaway = 7,      // protocol 3: a joint ran away from its setpoint against the PD
  kUndervoltage = 8, // protocol 3: the bus stayed below the battery's cutoff
};

enum class ErrorCode : uint8_t {
  kUnknownType = 1,
  kBadLength = 2,
  kBadValue = 3,
  kNotEnabled = 4,
  kBusy = 5,
  kEstopLatched = 6,
  kNoHandshake = 7,
  kVersionMismatch = 8,
};

enum StatusFlag : uint16_t {
  kFlagEnabled = 1u << 0,
  kFlagEstop = 1u << 1,       // latched until ENABLE
  kFlagWatchdog = 1u << 2,    // tripped since the last ENABLE
  kFlagPulseActive = 1u << 3,
  kFlagHandshake = 1u << 4,   // session open
  kFlagOvercurrent = 1u << 5, // a motor driver reports a fault (overcurrent / thermal)
  kFlagJointLimit = 1u << 6,  // a |gamma| is beyond the joint limit now
  kFlagLowVoltage = 1u << 7,  // bus below min_bus_voltage now: nothing is driven
  kFlagRunaway = 1u << 8,     // protocol 3: tripped since the last ENABLE
  kFlagUndervoltage = 1u << 9,    // protocol 3: filtered bus below the cutoff now
  kFlagCurrentOffset = 1u << 10,  // protocol 3: a current reads off zero with the motors off
};

enum class LogLevel : uint8_t { kDebug = 0, kInfo = 1, kWarn = 2, kError = 3 };

// Why a frame was rejected.
enum class RxError : uint8_t { kNone = 0, kCrc, kCobs, kLength };

struct Packet {
  uint8_t type = 0;
  uint16_t seq = 0;
  uint8_t len = 0;
  uint8_t payload[kMaxPayload] = {};
};

// header + payload + little-endian CRC into `out` (>= kMaxPacket bytes); 0 if len too big.
size_t encode_packet(uint8_t type, uint16_t seq, const uint8_t *payload, size_t len,
                     uint8_t *out);
// COBS(packet) + 0x00 into `out` (capacity `cap`, kMaxFrame always suffices); 0 on overflow.
size_t encode_frame(uint8_t type, uint16_t seq, const uint8_t *payload, size_t len, uint8_t *out,
                    size_t cap);
// Check length and CRC of a COBS-decoded packet.
RxError decode_packet(const uint8_t *raw, size_t len, Packet *out);

// Splits a byte stream into packets, resynchronising at the next 0x00 after any bad frame.
class Deframer {
 public:
  enum class Result : uint8_t { kNone, kPacket, kError };
  struct Stats {
    uint32_t packets = 0;
    uint32_t crc_errors = 0;
    uint32_t cobs_errors = 0;
    uint32_t length_errors = 0;  // includes overflows (frames longer than kMaxEncoded)
    uint32_t errors() const { return crc_errors + cobs_errors + length_errors; }
  };

  // Consume one byte. kPacket: `*out` holds a packet; kError: last_error() says why.
  Result push(uint8_t byte, Packet *out);
  RxError last_error() const { return last_error_; }
  const Stats &stats() const { return stats_; }
  void reset() {
    len_ = 0;
    overflowed_ = false;
  }

 private:
  uint8_t buf_[kMaxEncoded] = {};
  size_t len_ = 0;
  bool overflowed_ = false;
  RxError last_error_ = RxError::kNone;
  Stats stats_;
};

// ---- payload (de)serialisation: little-endian, packed, IEEE-754 binary32 ----

class Writer {
 public:
  explicit Writer(uint8_t *out) : out_(out) {}
  void operator()(const char *, uint8_t v) { out_[n_++] = v; }
  void operator()(const char *, uint16_t v) { put(v, 2); }
  void operator()(const char *, uint32_t v) { put(v, 4); }
  void operator()(const char *, int32_t v) { put(static_cast<uint32_t>(v), 4); }
  void operator()(const char *, float v) {
    uint32_t bits;
    std::memcpy(&bits, &v, 4);
    put(bits, 4);
  }
  void bytes(const char *, const uint8_t *data, uint8_t &len, size_t) {
    std::memcpy(out_ + n_, data, len);
    n_ += len;
  }
  size_t size() const { return n_; }

 private:
  void put(uint32_t v, int n) {
    for (int i = 0; i < n; ++i) out_[n_++] = static_cast<uint8_t>(v >> (8 * i));
  }
  uint8_t *out_;
  size_t n_ = 0;
};

class Reader {
 public:
  Reader(const uint8_t *in, size_t len) : in_(in), len_(len) {}
  void operator()(const char *, uint8_t &v) { v = static_cast<uint8_t>(get(1)); }
  void operator()(const char *, uint16_t &v) { v = static_cast<uint16_t>(get(2)); }
  void operator()(const char *, uint32_t &v) { v = get(4); }
  void operator()(const char *, int32_t &v) { v = static_cast<int32_t>(get(4)); }
  void operator()(const char *, float &v) {
    const uint32_t bits = get(4);
    std::memcpy(&v, &bits, 4);
  }
  // Variable tail: takes every remaining byte (at most `cap`).
  void bytes(const char *, uint8_t *data, uint8_t &len, size_t cap) {
    const size_t rest = len_ - n_;
    if (rest > cap) {
      ok_ = false;
      return;
    }
    std::memcpy(data, in_ + n_, rest);
    len = static_cast<uint8_t>(rest);
    n_ = len_;
  }
  // True when every field was present and no byte is left over.
  bool ok() const { return ok_ && n_ == len_; }

 private:
  uint32_t get(int n) {
    if (n_ + n > len_) {
      ok_ = false;
      return 0;
    }
    uint32_t v = 0;
    for (int i = 0; i < n; ++i) v |= static_cast<uint32_t>(in_[n_++]) << (8 * i);
    return v;
  }
  const uint8_t *in_;
  size_t len_;
  size_t n_ = 0;
  bool ok_ = true;
};

// ---- messages: fields in wire order, named as in protocol.md section 2 ----
// Each has kType and visit(v) calling v(name, field) per field.

struct Hello {
  static constexpr MsgType kType = MsgType::kHello;
  uint16_t protocol_version = kProtocolVersion;
  template <class V> void visit(V &v) { v("protocol_version", protocol_version); }
};

struct Heartbeat {
  static constexpr MsgType kType = MsgType::kHeartbeat;
  uint32_t host_time_ms = 0;  // [ms], informational
  template <class V> void visit(V &v) { v("host_time_ms", host_time_ms); }
};

struct Enable {
  static constexpr MsgType kType = MsgType::kEnable;
  template <class V> void visit(V &) {}
};

struct Disable {
  static constexpr MsgType kType = MsgType::kDisable;
  template <class V> void visit(V &) {}
};

struct Estop {
  static constexpr MsgType kType = MsgType::kEstop;
  template <class V> void visit(V &) {}
};

struct PulseCmd {
  static constexpr MsgType kType = MsgType::kPulse;
  uint32_t pulse_id = 0;
  float gamma_max = 0.0f;  // [rad]
  float omega_c = 0.0f;    // [rad/s], signed
  float omega_e = 0.0f;    // [rad/s]
  float rest_time = 0.0f;  // [s]
  template <class V> void visit(V &v) {
    v("pulse_id", pulse_id);
    v("gamma_max", gamma_max);
    v("omega_c", omega_c);
    v("omega_e", omega_e);
    v("rest_time", rest_time);
  }
};

struct Gains {
  static constexpr MsgType kType = MsgType::kGains;
  float kp = 1.0f;  // [N*m/rad]
  float kd = 0.1f;  // [N*m*s/rad]
  template <class V> void visit(V &v) {
    v("kp", kp);
    v("kd", kd);
  }
};

struct Config {
  static constexpr MsgType kType = MsgType::kConfig;
  uint16_t telemetry_rate_hz = 200;  // [Hz], 0 = off
  uint16_t watchdog_ms = robot::kWatchdogMs;  // [ms]
  template <class V> void visit(V &v) {
    v("telemetry_rate_hz", telemetry_rate_hz);
    v("watchdog_ms", watchdog_ms);
  }
};

struct Telemetry {
  static constexpr MsgType kType = MsgType::kTelemetry;
  uint32_t fw_time_us = 0;  // [us]
  int32_t count1 = 0;       // encoder counts, 0 = straight
  int32_t count2 = 0;
  float rate1 = 0.0f;  // [rad/s]
  float rate2 = 0.0f;
  float current1 = 0.0f;  // [A]
  float current2 = 0.0f;
  float bus_voltage = 0.0f;  // [V]
  float duty1 = 0.0f;        // [-1, 1]
  float duty2 = 0.0f;
  uint32_t pulse_id = 0;
  uint8_t phase = 0;
  uint16_t flags = 0;
  uint16_t rx_errors = 0;
  template <class V> void visit(V &v) {
    v("fw_time_us", fw_time_us);
    v("count1", count1);
    v("count2", count2);
    v("rate1", rate1);
    v("rate2", rate2);
    v("current1", current1);
    v("current2", current2);
    v("bus_voltage", bus_voltage);
    v("duty1", duty1);
    v("duty2", duty2);
    v("pulse_id", pulse_id);
    v("phase", phase);
    v("flags", flags);
    v("rx_errors", rx_errors);
  }
};

struct Version {
  static constexpr MsgType kType = MsgType::kVersion;
  uint16_t protocol_version = kProtocolVersion;
  uint32_t firmware_build = 0;
  float counts_per_rev = 0.0f;
  float joint_limit_lo = 0.0f;  // [rad]
  float joint_limit_hi = 0.0f;  // [rad]
  uint16_t max_telemetry_hz = 1000;
  template <class V> void visit(V &v) {
    v("protocol_version", protocol_version);
    v("firmware_build", firmware_build);
    v("counts_per_rev", counts_per_rev);
    v("joint_limit_lo", joint_limit_lo);
    v("joint_limit_hi", joint_limit_hi);
    v("max_telemetry_hz", max_telemetry_hz);
  }
};

struct FwHeartbeat {
  static constexpr MsgType kType = MsgType::kFwHeartbeat;
  uint32_t fw_time_us = 0;
  uint16_t flags = 0;
  template <class V> void visit(V &v) {
    v("fw_time_us", fw_time_us);
    v("flags", flags);
  }
};

struct Ack {
  static constexpr MsgType kType = MsgType::kAck;
  uint8_t acked_type = 0;
  uint16_t acked_seq = 0;
  template <class V> void visit(V &v) {
    v("acked_type", acked_type);
    v("acked_seq", acked_seq);
  }
};

struct Nack {
  static constexpr MsgType kType = MsgType::kNack;
  uint8_t nacked_type = 0;
  uint16_t nacked_seq = 0;
  uint8_t error = 0;
  template <class V> void visit(V &v) {
    v("nacked_type", nacked_type);
    v("nacked_seq", nacked_seq);
    v("error", error);
  }
};

struct PulseEventMsg {
  static constexpr MsgType kType = MsgType::kPulseEvent;
  uint32_t pulse_id = 0;
  uint8_t phase = 0;
  uint8_t reason = 0;
  uint32_t fw_time_us = 0;
  template <class V> void visit(V &v) {
    v("pulse_id", pulse_id);
    v("phase", phase);
    v("reason", reason);
    v("fw_time_us", fw_time_us);
  }
};

struct Log {
  static constexpr MsgType kType = MsgType::kLog;
  static constexpr size_t kMaxText = kMaxPayload - 1;
  uint8_t level = static_cast<uint8_t>(LogLevel::kInfo);
  uint8_t text_len = 0;
  uint8_t text[kMaxText] = {};
  template <class V> void visit(V &v) {
    v("level", level);
    v.bytes("text", text, text_len, kMaxText);
  }
};

// Payload bytes of `msg` into `out` (>= kMaxPayload); returns the length.
template <class M> size_t encode_payload(const M &msg, uint8_t *out) {
  M copy = msg;
  Writer w(out);
  copy.visit(w);
  return w.size();
}

// Fill `*msg` from a payload; false if the length does not fit the layout (BAD_LENGTH).
template <class M> bool decode_payload(const uint8_t *payload, size_t len, M *msg) {
  Reader r(payload, len);
  msg->visit(r);
  return r.ok();
}

// The wire frame (COBS + 0x00) of `msg` sent as `seq`; returns its length (<= kMaxFrame).
template <class M> size_t encode_message(const M &msg, uint16_t seq, uint8_t *out, size_t cap) {
  uint8_t payload[kMaxPayload] = {};  // zeroed: empty payloads (ENABLE) read nothing from it
  const size_t len = encode_payload(msg, payload);
  return encode_frame(static_cast<uint8_t>(M::kType), seq, payload, len, out, cap);
}

}  // namespace proto
}  // namespace trident
