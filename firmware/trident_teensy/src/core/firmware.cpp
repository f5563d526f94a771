#include "firmware.h"

#include <cmath>
#include <cstdio>

namespace trident {

using proto::AbortReason;
using proto::ErrorCode;
using proto::LogLevel;
using proto::MsgType;

namespace {

// OMEGA_MAX (protocol.md 3): no-load speed at the supply voltage, binary32 0x429D6DBF.
constexpr float kOmegaMax = robot::kNoLoadSpeed * robot::kSupplyVoltage / robot::kSpecVoltage;
constexpr float kRestMax = 60.0f;  // [s]
constexpr float kKpMax = 20.0f;    // [N*m/rad], protocol.md GAINS range
constexpr float kKdMax = 2.0f;     // [N*m*s/rad]

// "-96.3": angle in degrees with one decimal, without float printf (not in every libc, and a
// float through varargs is a double).
void format_deg(float rad, char *buf, size_t cap) {
  const long tenths = std::lround(rad * (1800.0f / kPi));
  const long mag = tenths < 0 ? -tenths : tenths;
  std::snprintf(buf, cap, "%s%ld.%ld", tenths < 0 ? "-" : "", mag / 10, mag % 10);
}

}  // namespace

Firmware::Firmware() {
  const uint8_t zero = 0x00;  // leading delimiter after boot
  tx_.push(&zero, 1);
  log(LogLevel::kInfo, "trident fw ready: build %lu, protocol %u, motors disabled",
      static_cast<unsigned long>(TRIDENT_FW_BUILD), proto::kProtocolVersion);
}

Outputs Firmware::tick(uint32_t now_us, const Sensors &sensors) {
  ++ms_;
  now_us_ = now_us;
  if (port_opened_.exchange(false, std::memory_order_acq_rel)) {
    const uint8_t zero = 0x00;
    tx_.push(&zero, 1);
  }
  sensors_ = sensors;
  filter_sensors();
  float rate[2];
  for (int j = 0; j < 2; ++j) {
    gamma_[j] = static_cast<float>(sensors.count[j]) * kRadPerCount;
    rate[j] = est_[j].update(gamma_[j], kControlDt);
  }

  uint8_t chunk[64];
  size_t n;
  while ((n = rx_.pop(chunk, sizeof chunk)) > 0) {
    for (size_t i = 0; i < n; ++i) {
      const auto r = deframer_.push(chunk[i], &packet_);
      if (r == proto::Deframer::Result::kPacket) {
        handle(packet_);
      } else if (r == proto::Deframer::Result::kError) {
        ++rx_errors_;  // dropped silently, counted in TELEMETRY.rx_errors
      }
    }
  }

  const Trip trip = safety_.check(ms_, hazards(rate));
  if (trip != Trip::kNone) {
    report_trip(trip);
  }

  PulseSample cmd{0.0f, 0.0f, pulse_.phase()};
  if (safety_.enabled()) {
    PhaseChange changes[PulseRunner::kMaxStepChanges];
    const size_t k = pulse_.step(kControlDt, &cmd, changes);
    for (size_t i = 0; i < k; ++i) send_phase(changes[i].id, changes[i].phase, AbortReason::kNone);
  }

  if (safety_.enabled()) {
    pd_torque(cmd.gamma_c, cmd.omega_cmd, gamma_, rate, sensors.bus_voltage, ctrl_, motor_, tau_);
    setpoint_[0] = cmd.gamma_c;
    setpoint_[1] = -cmd.gamma_c;  // joint 2 mirrored, as pd_torque commands it
    for (int j = 0; j < 2; ++j) {
      out_.duty[j] = torque_to_duty(tau_[j], rate[j], sensors.bus_voltage, ctrl_, motor_);
    }
    out_.drive_enable = true;
  } else {
    out_ = Outputs{};
    tau_[0] = tau_[1] = 0.0f;
  }

  // Warn once per brown-out while enabled; torque_to_duty already drives nothing.
  const bool low = !(sensors.bus_voltage >= ctrl_.min_bus_voltage);
  if (low && safety_.enabled() && !low_voltage_logged_) {
    low_voltage_logged_ = true;
    log(LogLevel::kWarn, "bus voltage %ld dV below %ld dV: motors not driven",
        std::lround(sensors.bus_voltage * 10.0f), std::lround(ctrl_.min_bus_voltage * 10.0f));
  } else if (!low) {
    low_voltage_logged_ = false;
  }
  update_flags();

  if (session_) {
    telemetry_acc_ += rate_hz_;
    if (telemetry_acc_ >= 1000) {
      telemetry_acc_ -= 1000;
      proto::Telemetry t;
      t.fw_time_us = now_us_;
      t.count1 = sensors.count[0];
      t.count2 = sensors.count[1];
      t.rate1 = rate[0];
      t.rate2 = rate[1];
      t.current1 = sensors.current[0];
      t.current2 = sensors.current[1];
      t.bus_voltage = sensors.bus_voltage;
      t.duty1 = out_.duty[0];
      t.duty2 = out_.duty[1];
      t.pulse_id = pulse_.id();
      t.phase = static_cast<uint8_t>(pulse_.phase());
      t.flags = flags_;
      t.rx_errors = rx_errors_;
      send(t);
    }
    if (ms_ - last_fw_heartbeat_ms_ >= kFwHeartbeatMs) {
      last_fw_heartbeat_ms_ = ms_;
      proto::FwHeartbeat hb;
      hb.fw_time_us = now_us_;
      hb.flags = flags_;
      send(hb);
    }
  }
  if (tx_dropped_ != tx_dropped_reported_ && ms_ % 1000 == 0 &&
      tx_.size() < tx_.capacity() / 2) {
    tx_dropped_reported_ = tx_dropped_;
    log(LogLevel::kWarn, "tx buffer was full: %lu frames dropped so far (host not reading?)",
        static_cast<unsigned long>(tx_dropped_));
  }
  return out_;
}

template <class M> bool parse(const proto::Packet &p, M *msg) {
  return proto::decode_payload(p.payload, p.len, msg);
}

void Firmware::handle(const proto::Packet &p) {
  // Only packets the firmware accepts feed the watchdog (protocol.md 3, "Watchdog"): a
  // HEARTBEAT or HELLO of the right length and matching version, or a command it ACKs. A
  // stream of junk, NACKed or of firmware->host types, must not keep the motors enabled.
  switch (static_cast<MsgType>(p.type)) {
    case MsgType::kHello:
      handle_hello(p);
      return;
    case MsgType::kHeartbeat: {
      proto::Heartbeat hb;
      if (!parse(p, &hb)) return nack(p, ErrorCode::kBadLength);
      safety_.feed(ms_);
      return;  // never answered
    }
    case MsgType::kEnable:
      handle_enable(p);
      return;
    case MsgType::kDisable: {
      proto::Disable d;
      if (!parse(p, &d)) return nack(p, ErrorCode::kBadLength);
      safety_.disable();
      stop_pulse(AbortReason::kDisabled);
      return ack(p);
    }
    case MsgType::kEstop: {
      proto::Estop e;
      if (!parse(p, &e)) return nack(p, ErrorCode::kBadLength);
      safety_.estop();
      stop_pulse(AbortReason::kEstop);
      ack(p);
      log(LogLevel::kWarn, "ESTOP latched: motors off until the next ENABLE");
      return;
    }
    case MsgType::kPulse:
      handle_pulse(p);
      return;
    case MsgType::kGains:
      handle_gains(p);
      return;
    case MsgType::kConfig:
      handle_config(p);
      return;
    default:
      nack(p, ErrorCode::kUnknownType);
      return;
  }
}

void Firmware::handle_hello(const proto::Packet &p) {
  proto::Hello hello;
  if (!parse(p, &hello)) return nack(p, ErrorCode::kBadLength);
  proto::Version v;
  v.protocol_version = protocol_version_;
  v.firmware_build = build_;
  v.counts_per_rev = kCountsPerRev;
  v.joint_limit_lo = -ctrl_.joint_limit;
  v.joint_limit_hi = ctrl_.joint_limit;
  v.max_telemetry_hz = kMaxTelemetryHz;
  send(v);
  // A new session (or a refused one) starts from rest; gains and a latched ESTOP survive.
  safety_.disable();
  stop_pulse(AbortReason::kHello);
  if (hello.protocol_version != protocol_version_) {
    session_ = false;
    nack(p, ErrorCode::kVersionMismatch);
    log(LogLevel::kError, "HELLO speaks protocol %u, this firmware speaks %u: no session",
        hello.protocol_version, protocol_version_);
    return;
  }
  session_ = true;
  safety_.feed(ms_);
  rate_hz_ = kDefaultRateHz;
  telemetry_acc_ = 0;
  safety_.set_watchdog_ms(kDefaultWatchdogMs);
  last_fw_heartbeat_ms_ = ms_;
  log(LogLevel::kInfo, "session open: protocol %u, build %lu", protocol_version_,
      static_cast<unsigned long>(build_));
}

void Firmware::handle_enable(const proto::Packet &p) {
  proto::Enable e;
  if (!parse(p, &e)) return nack(p, ErrorCode::kBadLength);
  if (!session_) return nack(p, ErrorCode::kNoHandshake);
  Hazards now;
  now.joint_outside = joint_outside();
  now.driver_fault = sensors_.driver_fault;
  now.undervoltage = !(bus_filtered_ >= ctrl_.cutoff_voltage);
  const Trip refused = safety_.enable(ms_, now);
  if (refused == Trip::kJointLimit) {
    const int j = worst_joint();
    char at[24];
    char lim[24];
    format_deg(gamma_[j], at, sizeof at);
    format_deg(ctrl_.joint_limit + ctrl_.limit_margin, lim, sizeof lim);
    nack(p, ErrorCode::kBadValue);
    log(LogLevel::kError, "ENABLE refused: joint %d at %s deg is beyond +-%s deg; move it back "
        "by hand", j + 1, at, lim);
    return;
  }
  if (refused == Trip::kDriverFault) {
    nack(p, ErrorCode::kBadValue);
    log(LogLevel::kError, "ENABLE refused: a motor driver reports a fault (overcurrent or "
        "overtemperature)");
    return;
  }
  if (refused == Trip::kUndervoltage) {
    nack(p, ErrorCode::kBadValue);
    log(LogLevel::kError, "ENABLE refused: bus %ld dV (%ld dV filtered) is below the battery "
        "cutoff %ld dV; charge the battery", std::lround(sensors_.bus_voltage * 10.0f),
        static_cast<long>(std::floor(bus_filtered_ * 10.0f)),
        std::lround(ctrl_.cutoff_voltage * 10.0f));
    return;
  }
  runaway_[0].reset();
  runaway_[1].reset();
  ack(p);
}

void Firmware::handle_pulse(const proto::Packet &p) {
  proto::PulseCmd cmd;
  if (!parse(p, &cmd)) return nack(p, ErrorCode::kBadLength);
  if (!session_) return nack(p, ErrorCode::kNoHandshake);
  if (safety_.estopped()) return nack(p, ErrorCode::kEstopLatched);
  if (!safety_.enabled()) return nack(p, ErrorCode::kNotEnabled);
  const PulseSpec spec{cmd.pulse_id, cmd.gamma_max, cmd.omega_c, cmd.omega_e, cmd.rest_time};
  const char *why = pulse_reject_reason(spec, {ctrl_.joint_limit, kOmegaMax, kRestMax});
  if (why != nullptr) {
    nack(p, ErrorCode::kBadValue);
    log(LogLevel::kWarn, "PULSE %lu refused: %s", static_cast<unsigned long>(cmd.pulse_id), why);
    return;
  }
  if (!pulse_.start(spec)) return nack(p, ErrorCode::kBusy);
  ack(p);
}

void Firmware::handle_gains(const proto::Packet &p) {
  proto::Gains g;
  if (!parse(p, &g)) return nack(p, ErrorCode::kBadLength);
  if (!session_) return nack(p, ErrorCode::kNoHandshake);
  if (!(g.kp >= 0.0f && g.kp <= kKpMax && g.kd >= 0.0f && g.kd <= kKdMax)) {
    return nack(p, ErrorCode::kBadValue);  // also NaN: every comparison is false
  }
  ctrl_.kp = g.kp;
  ctrl_.kd = g.kd;
  ack(p);
}

void Firmware::handle_config(const proto::Packet &p) {
  proto::Config c;
  if (!parse(p, &c)) return nack(p, ErrorCode::kBadLength);
  if (!session_) return nack(p, ErrorCode::kNoHandshake);
  if (c.telemetry_rate_hz > kMaxTelemetryHz || c.watchdog_ms < 50 || c.watchdog_ms > 2000) {
    return nack(p, ErrorCode::kBadValue);
  }
  rate_hz_ = c.telemetry_rate_hz;
  safety_.set_watchdog_ms(c.watchdog_ms);
  ack(p);
}

void Firmware::stop_pulse(AbortReason reason) {
  if (pulse_.abort()) {
    send_phase(pulse_.id(), Phase::kAborted, reason);
  }
}

void Firmware::report_trip(Trip trip) {
  switch (trip) {
    case Trip::kWatchdog:
      stop_pulse(AbortReason::kWatchdog);
      log(LogLevel::kWarn, "watchdog: no host packet for %lu ms, motors disabled",
          static_cast<unsigned long>(safety_.watchdog_ms()));
      break;
    case Trip::kJointLimit: {
      stop_pulse(AbortReason::kJointLimit);
      const int j = worst_joint();
      char at[24];
      char lim[24];
      format_deg(gamma_[j], at, sizeof at);
      format_deg(ctrl_.joint_limit + ctrl_.limit_margin, lim, sizeof lim);
      log(LogLevel::kError, "joint %d at %s deg left its limit (trip at +-%s deg): motors "
          "disabled", j + 1, at, lim);
      break;
    }
    case Trip::kDriverFault:
      stop_pulse(AbortReason::kDriverFault);
      log(LogLevel::kError, "motor driver fault (overcurrent or overtemperature): motors "
          "disabled");
      break;
    case Trip::kRunaway: {
      stop_pulse(AbortReason::kRunaway);
      char err[24];
      char speed[24];
      format_deg(runaway_error_, err, sizeof err);
      format_deg(runaway_rate_, speed, sizeof speed);
      log(LogLevel::kError, "joint %d ran away: %s deg off its setpoint, moving away at %s "
          "deg/s against the PD's torque (encoder or motor wired the wrong way round): motors "
          "disabled", runaway_joint_ + 1, err, speed);
      break;
    }
    case Trip::kUndervoltage:
      stop_pulse(AbortReason::kUndervoltage);
      // The filtered value rounded down: it is below the cutoff, and says so.
      log(LogLevel::kError, "bus %ld dV (%ld dV filtered) below the battery cutoff %ld dV: "
          "motors disabled; charge the battery", std::lround(sensors_.bus_voltage * 10.0f),
          static_cast<long>(std::floor(bus_filtered_ * 10.0f)),
          std::lround(ctrl_.cutoff_voltage * 10.0f));
      break;
    case Trip::kNone:
      break;
  }
}

void Firmware::update_flags() {
  uint16_t f = 0;
  if (safety_.enabled()) f |= proto::kFlagEnabled;
  if (safety_.estopped()) f |= proto::kFlagEstop;
  if (safety_.watchdog_tripped()) f |= proto::kFlagWatchdog;
  if (pulse_.active()) f |= proto::kFlagPulseActive;
  if (session_) f |= proto::kFlagHandshake;
  if (sensors_.driver_fault) f |= proto::kFlagOvercurrent;
  if (std::fabs(gamma_[0]) > ctrl_.joint_limit || std::fabs(gamma_[1]) > ctrl_.joint_limit) {
    f |= proto::kFlagJointLimit;
  }
  if (!(sensors_.bus_voltage >= ctrl_.min_bus_voltage)) f |= proto::kFlagLowVoltage;
  if (safety_.runaway_tripped()) f |= proto::kFlagRunaway;
  if (!(bus_filtered_ >= ctrl_.cutoff_voltage)) f |= proto::kFlagUndervoltage;
  if (std::fabs(rest_current_[0]) > ctrl_.current_offset_max ||
      std::fabs(rest_current_[1]) > ctrl_.current_offset_max) {
    f |= proto::kFlagCurrentOffset;
  }
  flags_ = f;
}

void Firmware::filter_sensors() {
  // The bus through a first-order low-pass (started at the first reading, not at 0 V).
  const float v = sensors_.bus_voltage;
  if (!(bus_filtered_ >= 0.0f)) {  // unset, or NaN from a bad reading
    bus_filtered_ = v;
  } else {
    bus_filtered_ += (kControlDt / ctrl_.bus_filter_time) * (v - bus_filtered_);
  }
  // The current's mean while no current can flow: the drivers were asleep the last tick.
  if (!out_.drive_enable) {
    const float a = rest_current_set_ ? 1.0f / ctrl_.current_filter_ticks : 1.0f;
    for (int j = 0; j < 2; ++j) rest_current_[j] += a * (sensors_.current[j] - rest_current_[j]);
    rest_current_set_ = true;
  }
}

Hazards Firmware::hazards(const float rate[2]) {
  Hazards h;
  h.joint_outside = joint_outside();
  h.driver_fault = sensors_.driver_fault;
  h.undervoltage = !(bus_filtered_ >= ctrl_.cutoff_voltage);  // NaN too
  if (safety_.enabled()) {
    for (int j = 0; j < 2; ++j) {
      const float error = setpoint_[j] - gamma_[j];
      if (runaway_[j].update(error, rate[j], tau_[j]) && !h.runaway) {
        h.runaway = true;
        runaway_joint_ = j;
        runaway_error_ = error;
        runaway_rate_ = rate[j];
      }
    }
  } else {
    runaway_[0].reset();
    runaway_[1].reset();
  }
  return h;
}

bool Firmware::joint_outside() const {
  const float trip = ctrl_.joint_limit + ctrl_.limit_margin;
  return std::fabs(gamma_[0]) > trip || std::fabs(gamma_[1]) > trip;
}

int Firmware::worst_joint() const { return std::fabs(gamma_[1]) > std::fabs(gamma_[0]) ? 1 : 0; }

template <class M> void Firmware::send(const M &msg) {
  uint8_t frame[proto::kMaxFrame];
  const size_t n = proto::encode_message(msg, tx_seq_, frame, sizeof frame);
  // The seq advances even for a dropped frame, so the host sees the loss as a gap.
  ++tx_seq_;
  if (n == 0 || !tx_.push(frame, n)) {
    ++tx_dropped_;
  }
}

void Firmware::ack(const proto::Packet &p) {
  safety_.feed(ms_);  // an accepted command
  proto::Ack a;
  a.acked_type = p.type;
  a.acked_seq = p.seq;
  send(a);
}

void Firmware::nack(const proto::Packet &p, ErrorCode code) {
  proto::Nack a;
  a.nacked_type = p.type;
  a.nacked_seq = p.seq;
  a.error = static_cast<uint8_t>(code);
  send(a);
}

void Firmware::log(LogLevel level, const char *fmt, ...) {
  proto::Log msg;
  msg.level = static_cast<uint8_t>(level);
  char text[proto::Log::kMaxText + 1];
  va_list args;
  va_start(args, fmt);
  const int n = std::vsnprintf(text, sizeof text, fmt, args);
  va_end(args);
  const size_t len = n < 0 ? 0 : (static_cast<size_t>(n) > proto::Log::kMaxText
                                      ? proto::Log::kMaxText : static_cast<size_t>(n));
  std::memcpy(msg.text, text, len);
  msg.text_len = static_cast<uint8_t>(len);
  send(msg);
}

void Firmware::send_phase(uint32_t id, Phase phase, AbortReason reason) {
  proto::PulseEventMsg e;
  e.pulse_id = id;
  e.phase = static_cast<uint8_t>(phase);
  e.reason = static_cast<uint8_t>(reason);
  e.fw_time_us = now_us_;
  send(e);
}

}  // namespace trident
