// The firmware application end to end through its byte rings: handshake, every command,
// telemetry rates, watchdog, ESTOP latch, joint-limit trip and logging.
#include <cmath>
#include <string>

#include "check.h"
#include "fw_link.h"

using namespace trident;
using namespace trident::proto;

namespace {
const float kDeg = kPi / 180.0f;
constexpr int kNoHandshake = static_cast<int>(ErrorCode::kNoHandshake);
PulseCmd pulse(uint32_t id, float gmax_deg, float wc_deg, float we_deg, float rest) {
  PulseCmd p;
  p.pulse_id = id;
  p.gamma_max = gmax_deg * kDeg;
  p.omega_c = wc_deg * kDeg;
  p.omega_e = we_deg * kDeg;
  p.rest_time = rest;
  return p;
}
// A heartbeat every 100 ms for `ms` ticks, as the driver sends.
void run_with_heartbeats(FwLink &l, int ms) {
  for (int t = 0; t < ms; ++t) {
    if (t % 100 == 0) l.send(Heartbeat{});
    l.tick();
  }
}
}  // namespace

TEST(boot_sends_a_leading_delimiter_and_a_log_and_keeps_the_motors_off) {
  Firmware fw;
  uint8_t first = 0xFF;
  CHECK_EQ(fw.tx().pop(&first, 1), 1u);
  CHECK_EQ(first, 0x00);
  FwLink l;
  l.tick(500);
  CHECK(l.any_log_contains("ready"));
  CHECK(l.all<Telemetry>().empty());  // nothing but VERSION/NACK/LOG before a session
  CHECK(l.all<FwHeartbeat>().empty());
  CHECK(!l.out.drive_enable);
  CHECK_EQ(l.out.duty[0], 0.0f);
}

TEST(a_reopened_port_gets_a_delimiter_on_the_next_tick) {
  Firmware fw;
  uint8_t buf[512];
  while (fw.tx().pop(buf, sizeof buf) > 0) {
  }
  Sensors s;
  fw.tick(1000, s);
  CHECK_EQ(fw.tx().size(), 0u);
  fw.port_opened();
  fw.tick(2000, s);
  CHECK_EQ(fw.tx().pop(buf, sizeof buf), 1u);
  CHECK_EQ(buf[0], 0x00);
}

TEST(commands_before_the_handshake_are_refused_but_estop_and_disable_act) {
  FwLink l;
  const uint16_t en = l.send(Enable{});
  const uint16_t pu = l.send(pulse(1, 45, 500, 500, 0));
  const uint16_t ga = l.send(Gains{});
  const uint16_t co = l.send(Config{});
  const uint16_t es = l.send(Estop{});
  const uint16_t di = l.exchange(Disable{});
  CHECK_EQ(l.nack_of(en), kNoHandshake);
  CHECK_EQ(l.nack_of(pu), kNoHandshake);
  CHECK_EQ(l.nack_of(ga), kNoHandshake);
  CHECK_EQ(l.nack_of(co), kNoHandshake);
  CHECK(l.acked(es));
  CHECK(l.acked(di));
  CHECK(!l.fw.enabled());
}

TEST(hello_answers_version_and_opens_a_session) {
  FwLink l;
  l.open_session();
  const auto v = l.all<Version>();
  CHECK_EQ(v.size(), 1u);
  CHECK_EQ(v[0].protocol_version, 3);
  CHECK_EQ(v[0].counts_per_rev, 909.72f);
  CHECK_EQ(v[0].joint_limit_hi, kPi / 2);
  CHECK_EQ(v[0].joint_limit_lo, -kPi / 2);
  CHECK_EQ(v[0].max_telemetry_hz, 1000);
  CHECK(l.fw.session());
  l.tick(5);  // 200 Hz: one TELEMETRY per 5 ticks
  CHECK((l.last<Telemetry>().flags & kFlagHandshake) != 0);
}

TEST(hello_with_another_version_is_nacked_and_closes_the_session) {
  FwLink l;
  l.open_session();
  Hello h;
  h.protocol_version = 1;  // the previous version
  const uint16_t s = l.exchange(h);
  CHECK_EQ(l.nack_of(s), static_cast<int>(ErrorCode::kVersionMismatch));
  CHECK_EQ(l.all<Version>().size(), 2u);  // VERSION is always sent
  CHECK(!l.fw.session());
  CHECK(l.any_log_contains("HELLO speaks protocol 1"));
}

TEST(telemetry_runs_at_200_hz_by_default_and_heartbeat_at_10_hz) {
  FwLink l;
  l.open_session();
  l.clear();
  run_with_heartbeats(l, 1000);
  CHECK_EQ(l.all<Telemetry>().size(), 200u);
  CHECK_EQ(l.all<FwHeartbeat>().size(), 10u);
}

TEST(telemetry_rate_is_configurable_up_to_1_khz_and_averages_exactly) {
  const uint16_t rates[] = {1000, 333, 7, 0};
  for (uint16_t rate : rates) {
    FwLink l;
    l.open_session();
    Config c;
    c.telemetry_rate_hz = rate;
    const uint16_t s = l.send(c);
    l.tick();
    CHECK(l.acked(s));
    l.clear();
    run_with_heartbeats(l, 1000);
    CHECK_EQ(l.all<Telemetry>().size(), static_cast<size_t>(rate));
  }
}

TEST(config_and_gains_out_of_range_are_bad_value) {
  FwLink l;
  l.open_session();
  Config c;
  c.telemetry_rate_hz = 1001;
  const uint16_t s1 = l.send(c);
  c.telemetry_rate_hz = 100;
  c.watchdog_ms = 49;
  const uint16_t s2 = l.send(c);
  Gains g;
  g.kp = NAN;
  const uint16_t s3 = l.send(g);
  g.kp = 2.0f;
  g.kd = 2.5f;
  const uint16_t s4 = l.send(g);
  g.kd = 0.05f;
  const uint16_t s5 = l.exchange(g);
  const int bad = static_cast<int>(ErrorCode::kBadValue);
  CHECK_EQ(l.nack_of(s1), bad);
  CHECK_EQ(l.nack_of(s2), bad);
  CHECK_EQ(l.nack_of(s3), bad);
  CHECK_EQ(l.nack_of(s4), bad);
  CHECK(l.acked(s5));
  CHECK_EQ(l.fw.control().kp, 2.0f);
  CHECK_EQ(l.fw.control().kd, 0.05f);
  CHECK_EQ(l.fw.telemetry_rate_hz(), 200);
}

TEST(unknown_types_and_wrong_lengths_are_nacked) {
  FwLink l;
  l.open_session();
  uint8_t frame[kMaxFrame];
  const uint8_t junk[3] = {1, 2, 3};
  size_t n = encode_frame(0x42, 900, junk, 0, frame, sizeof frame);
  l.send_raw({frame, frame + n});
  n = encode_frame(static_cast<uint8_t>(MsgType::kPulse), 901, junk, 3, frame, sizeof frame);
  l.send_raw({frame, frame + n});
  n = encode_frame(static_cast<uint8_t>(MsgType::kTelemetry), 902, junk, 0, frame, sizeof frame);
  l.send_raw({frame, frame + n});
  l.tick();
  CHECK_EQ(l.nack_of(900), static_cast<int>(ErrorCode::kUnknownType));
  CHECK_EQ(l.nack_of(901), static_cast<int>(ErrorCode::kBadLength));
  CHECK_EQ(l.nack_of(902), static_cast<int>(ErrorCode::kUnknownType));
}

TEST(corrupt_frames_are_dropped_and_counted_in_rx_errors) {
  FwLink l;
  l.open_session();
  l.send_raw({0x03, 0x03, 0x03, 0x03, 0x9f, 0xc1, 0x00});  // ENABLE with a bad CRC
  l.send_raw({0x05, 0x03, 0x00});                          // COBS overrun
  run_with_heartbeats(l, 10);
  CHECK_EQ(l.fw.rx_errors(), 2);
  CHECK_EQ(l.last<Telemetry>().rx_errors, 2);
  CHECK(!l.fw.enabled());
  CHECK(l.all<Ack>().empty());
}

TEST(pulse_needs_enabled_motors_then_runs_every_phase_with_mirrored_duty) {
  FwLink l;
  l.open_session();
  const uint16_t early = l.exchange(pulse(1, 45, 500, 500, 0));
  CHECK_EQ(l.nack_of(early), static_cast<int>(ErrorCode::kNotEnabled));
  const uint16_t en = l.exchange(Enable{});
  CHECK(l.acked(en));
  CHECK(l.out.drive_enable);
  const uint16_t p1 = l.exchange(pulse(5, 45, 500, 500, 0.05f));
  CHECK(l.acked(p1));
  const uint16_t busy = l.send(pulse(6, 45, 500, 500, 0));
  l.tick(5);
  CHECK_EQ(l.nack_of(busy), static_cast<int>(ErrorCode::kBusy));
  // Compressing towards +gamma on joint 1: joint 1 driven +, joint 2 (mirrored) driven -.
  CHECK(l.out.duty[0] > 0.0f);
  CHECK(l.out.duty[1] < 0.0f);
  CHECK((l.fw.flags() & kFlagPulseActive) != 0);
  run_with_heartbeats(l, 300);  // 90 + 90 + 50 ms
  const auto ev = l.all<PulseEventMsg>();
  CHECK_EQ(ev.size(), 4u);
  const Phase want[] = {Phase::kCompressing, Phase::kExtending, Phase::kResting, Phase::kDone};
  for (size_t i = 0; i < std::min<size_t>(ev.size(), 4); ++i) {
    CHECK_EQ(ev[i].pulse_id, 5u);
    CHECK_EQ(ev[i].phase, static_cast<uint8_t>(want[i]));
  }
  // Compression lasts gamma_max / omega_c = 90 ms.
  if (ev.size() >= 2) CHECK_NEAR((ev[1].fw_time_us - ev[0].fw_time_us) * 1e-3, 90.0, 1.5);
  const Telemetry last = l.last<Telemetry>();
  CHECK_EQ(last.pulse_id, 5u);
  CHECK_EQ(last.phase, static_cast<uint8_t>(Phase::kDone));
  CHECK((last.flags & kFlagPulseActive) == 0);
  const uint16_t next = l.exchange(pulse(6, 45, -500, 500, 0));
  CHECK(l.acked(next));
}

TEST(invalid_pulses_are_bad_value_with_a_log_naming_the_field) {
  FwLink l;
  l.open_session();
  l.send(Enable{});
  const uint16_t s1 = l.send(pulse(9, 91, 500, 500, 0));
  const uint16_t s2 = l.send(pulse(10, 45, 0, 500, 0));
  const uint16_t s3 = l.send(pulse(11, 45, 5000, 500, 0));
  const uint16_t s4 = l.exchange(pulse(12, 45, 500, 500, 61));
  const int bad = static_cast<int>(ErrorCode::kBadValue);
  CHECK_EQ(l.nack_of(s1), bad);
  CHECK_EQ(l.nack_of(s2), bad);
  CHECK_EQ(l.nack_of(s3), bad);
  CHECK_EQ(l.nack_of(s4), bad);
  CHECK(l.any_log_contains("PULSE 9 refused: gamma_max"));
  CHECK(l.any_log_contains("PULSE 11 refused: |omega_c|"));
}

TEST(watchdog_disables_the_motors_aborts_the_pulse_and_reports_why) {
  FwLink l;
  l.open_session();
  l.send(Enable{});
  l.send(pulse(3, 90, 100, 100, 1.0f));  // 3.8 s long
  run_with_heartbeats(l, 500);
  CHECK(l.fw.enabled());
  l.clear();
  l.tick(249);  // silence: the last heartbeat was at t = 400 ms, so < 350 ms tolerated
  l.tick(200);
  CHECK(!l.fw.enabled());
  CHECK(!l.out.drive_enable);
  const auto ev = l.all<PulseEventMsg>();
  CHECK_EQ(ev.size(), 1u);
  if (!ev.empty()) {
    CHECK_EQ(ev[0].phase, static_cast<uint8_t>(Phase::kAborted));
    CHECK_EQ(ev[0].reason, static_cast<uint8_t>(AbortReason::kWatchdog));
  }
  CHECK(l.any_log_contains("watchdog"));
  const Telemetry t = l.last<Telemetry>();
  CHECK((t.flags & kFlagWatchdog) != 0);
  CHECK((t.flags & kFlagEnabled) == 0);
  CHECK((t.flags & kFlagHandshake) != 0);  // session stays open
  const uint16_t en = l.exchange(Enable{});
  CHECK(l.acked(en));
  CHECK((l.fw.flags() & kFlagWatchdog) == 0);
}

TEST(watchdog_trips_exactly_after_the_configured_period) {
  FwLink l;
  l.open_session();
  Config c;
  c.watchdog_ms = 100;
  l.send(c);
  l.send(Enable{});
  l.tick();  // both handled in this tick: the watchdog is fed now
  l.tick(99);
  CHECK(l.fw.enabled());
  l.tick(2);
  CHECK(!l.fw.enabled());
}

TEST(refused_commands_do_not_feed_the_watchdog) {
  FwLink l;
  l.open_session();
  Config c;
  c.watchdog_ms = 100;
  l.send(c);
  l.send(Enable{});
  l.tick();  // the watchdog is fed now
  Gains bad;
  bad.kp = 100.0f;  // above the 20 N*m/rad range: NACK BAD_VALUE
  for (int i = 0; i < 10; ++i) {
    const uint16_t s = l.send(bad);
    l.tick(10);
    CHECK_EQ(l.nack_of(s), static_cast<int>(ErrorCode::kBadValue));
  }
  l.tick(2);
  CHECK(!l.fw.enabled());  // tripped at 100 ms although a valid packet came every 10 ms
  CHECK((l.fw.flags() & kFlagWatchdog) != 0);
}

TEST(estop_latches_refuses_pulses_and_enable_clears_it) {
  FwLink l;
  l.open_session();
  l.send(Enable{});
  l.send(pulse(4, 45, 500, 500, 0));
  l.tick(20);
  l.send(Estop{});
  l.tick();
  CHECK(!l.fw.enabled());
  CHECK_EQ(l.last<PulseEventMsg>().reason, static_cast<uint8_t>(AbortReason::kEstop));
  l.send(Disable{});
  const uint16_t s = l.send(pulse(5, 45, 500, 500, 0));
  run_with_heartbeats(l, 10);
  CHECK_EQ(l.nack_of(s), static_cast<int>(ErrorCode::kEstopLatched));
  CHECK((l.last<Telemetry>().flags & kFlagEstop) != 0);
  l.open_session();  // a new session keeps the latch
  CHECK((l.fw.flags() & kFlagEstop) != 0);
  l.exchange(Enable{});
  CHECK(l.fw.enabled());
  CHECK((l.fw.flags() & kFlagEstop) == 0);
}

TEST(disable_aborts_the_running_pulse_with_reason_disabled) {
  FwLink l;
  l.open_session();
  l.send(Enable{});
  l.send(pulse(8, 45, 500, 500, 0));
  l.tick(10);
  const uint16_t s = l.exchange(Disable{});
  CHECK(l.acked(s));
  CHECK_EQ(l.last<PulseEventMsg>().phase, static_cast<uint8_t>(Phase::kAborted));
  CHECK_EQ(l.last<PulseEventMsg>().reason, static_cast<uint8_t>(AbortReason::kDisabled));
  CHECK(!l.out.drive_enable);
}

TEST(joint_leaving_its_limit_stops_the_motors_and_logs_which_joint) {
  FwLink l;
  l.open_session();
  l.send(Enable{});
  l.send(pulse(2, 90, 500, 500, 0));
  l.tick(10);
  // into the stop but within the 5 deg trip margin (robot file joint.trip_margin): running
  l.sensors.count[1] = static_cast<int32_t>(-94.5f / 360.0f * kCountsPerRev);
  l.tick();
  CHECK(l.fw.enabled());
  CHECK((l.fw.flags() & kFlagJointLimit) != 0);
  l.sensors.count[1] = static_cast<int32_t>(-95.5f / 360.0f * kCountsPerRev);  // joint 2 out
  l.tick();
  CHECK(!l.fw.enabled());
  CHECK(!l.out.drive_enable);
  CHECK(l.any_log_contains("joint 2 at -95."));
  CHECK(l.any_log_contains("left its limit"));
  CHECK((l.fw.flags() & kFlagJointLimit) != 0);
  CHECK_EQ(l.last<PulseEventMsg>().phase, static_cast<uint8_t>(Phase::kAborted));
  CHECK_EQ(l.last<PulseEventMsg>().reason, static_cast<uint8_t>(AbortReason::kJointLimit));
  const uint16_t s = l.exchange(Enable{});
  CHECK_EQ(l.nack_of(s), static_cast<int>(ErrorCode::kBadValue));
  CHECK(l.any_log_contains("ENABLE refused: joint 2"));
  l.sensors.count[1] = 0;
  const uint16_t s2 = l.exchange(Enable{});
  CHECK(l.acked(s2));
  CHECK((l.fw.flags() & kFlagJointLimit) == 0);
}

TEST(driver_fault_and_low_voltage_are_flagged) {
  FwLink l;
  l.open_session();
  l.exchange(Enable{});
  l.sensors.bus_voltage = 4.0f;
  l.tick();
  CHECK((l.fw.flags() & kFlagLowVoltage) != 0);
  CHECK_EQ(l.out.duty[0], 0.0f);
  CHECK(l.any_log_contains("bus voltage 40 dV"));
  l.sensors.bus_voltage = 11.0f;
  l.sensors.driver_fault = true;
  l.tick();
  CHECK(!l.fw.enabled());
  CHECK((l.fw.flags() & kFlagOvercurrent) != 0);
  CHECK(l.any_log_contains("motor driver fault"));
}

TEST(a_host_that_stops_reading_loses_whole_frames_only) {
  FwLink l;
  l.open_session();
  Config c;
  c.telemetry_rate_hz = 1000;
  c.watchdog_ms = 2000;
  l.send(c);
  for (int i = 0; i < 1000; ++i) {  // 1 s of 1 kHz telemetry without reading
    l.now_us += 1000;
    l.fw.tick(l.now_us, l.sensors);
  }
  CHECK(l.fw.tx_dropped() > 0);
  l.drain();
  run_with_heartbeats(l, 1001);
  CHECK_EQ(l.deframer.stats().errors(), 0u);
  CHECK(l.any_log_contains("frames dropped"));
}

TEST(a_new_hello_aborts_the_running_pulse_and_disables) {
  FwLink l;
  l.open_session();
  l.exchange(Enable{});
  l.exchange(pulse(21, 45, 500, 500, 0));
  l.tick(10);
  l.open_session();
  CHECK(!l.fw.enabled());
  CHECK_EQ(l.last<PulseEventMsg>().pulse_id, 21u);
  CHECK_EQ(l.last<PulseEventMsg>().reason, static_cast<uint8_t>(AbortReason::kHello));
  CHECK_EQ(l.fw.telemetry_rate_hz(), 200);
}

TEST(random_bytes_never_enable_the_motors_or_break_the_stream) {
  FwLink l;
  l.open_session();
  uint32_t x = 12345;
  std::vector<uint8_t> noise(200);
  for (int t = 0; t < 2000; ++t) {
    for (auto &b : noise) {
      x = x * 1664525u + 1013904223u;  // LCG: reproducible noise
      b = static_cast<uint8_t>(x >> 24);
      if (b == 0x01) b = 0x00;  // more delimiters: more (bad) frames
    }
    l.send_raw(noise);
    if (t % 50 == 0) l.send(Heartbeat{});
    l.tick();
    CHECK(!l.out.drive_enable);
  }
  CHECK(l.fw.rx_errors() > 1000);
  CHECK(l.fw.session());
  CHECK_EQ(l.deframer.stats().errors(), 0u);  // everything it sent still deframes
  l.send_raw({0x00});  // end the noise's partial frame, as a host does after opening the port
  const uint16_t s = l.exchange(Enable{});
  CHECK(l.acked(s));  // and it still listens
}

TEST(a_joint_speeding_away_against_the_torque_trips_runaway_but_an_overshoot_does_not) {
  FwLink l;
  l.open_session();
  l.exchange(Enable{});
  // Overshoot: joint 1 moves out from 10 deg, slowing down (the PD brakes it): no trip.
  double g = 10.0 * kDeg, w = 2.0;
  for (int t = 0; t < 100; ++t) {
    w = std::max(0.0, w - 0.05);
    g += w * 1e-3;
    l.sensors.count[0] = static_cast<int32_t>(g / kRadPerCount);
    l.tick();
  }
  CHECK(l.fw.enabled());
  // Runaway: out from there, faster and faster (a reversed loop's exponential growth).
  const uint16_t p = l.send(pulse(9, 45, 45, 45, 5.0f));
  l.tick();
  CHECK(l.acked(p));
  g = -10.0 * kDeg;  // the pulse commands gamma_c > 0; joint 1 runs to -
  for (int t = 0; t < 100 && l.fw.enabled(); ++t) {
    g *= std::exp(1e-3 / 0.035);
    l.sensors.count[0] = static_cast<int32_t>(g / kRadPerCount);
    l.tick();
  }
  CHECK(!l.fw.enabled());
  CHECK(g > -60.0 * kDeg);
  CHECK((l.fw.flags() & kFlagRunaway) != 0);
  CHECK(l.any_log_contains("joint 1 ran away"));
  CHECK_EQ(l.last<PulseEventMsg>().reason, static_cast<uint8_t>(AbortReason::kRunaway));
}

TEST(a_bus_below_the_cutoff_trips_undervoltage_after_the_filter_and_refuses_enable) {
  FwLink l;
  l.open_session();
  l.exchange(Enable{});
  l.sensors.bus_voltage = 5.0f;  // a 20 ms dip (a loose connector) is filtered out
  for (int t = 0; t < 20; ++t) l.tick();
  l.sensors.bus_voltage = 11.1f;
  l.tick(200);
  CHECK(l.fw.enabled());
  CHECK((l.fw.flags() & kFlagUndervoltage) == 0);
  const uint16_t p = l.send(pulse(3, 45, 45, 45, 5.0f));
  l.tick();
  CHECK(l.acked(p));
  l.sensors.bus_voltage = 8.5f;  // a flat pack
  int ticks = 0;
  for (; ticks < 1000 && l.fw.enabled(); ++ticks) {
    if (ticks % 100 == 0) l.send(Heartbeat{});
    l.tick();
  }
  CHECK(ticks > 100 && ticks < 250);  // 0.1 s filter: 2.6 V above down to 0.5 V above
  CHECK((l.fw.flags() & kFlagUndervoltage) != 0);
  CHECK(l.any_log_contains("below the battery cutoff 90 dV"));
  CHECK_EQ(l.last<PulseEventMsg>().reason, static_cast<uint8_t>(AbortReason::kUndervoltage));
  const uint16_t s = l.exchange(Enable{});
  CHECK_EQ(l.nack_of(s), static_cast<int>(ErrorCode::kBadValue));
  CHECK(l.any_log_contains("ENABLE refused: bus"));
  l.sensors.bus_voltage = 11.1f;  // charged
  l.tick(300);
  CHECK((l.fw.flags() & kFlagUndervoltage) == 0);
  CHECK(l.acked(l.exchange(Enable{})));
}

TEST(a_current_reading_off_zero_with_the_motors_off_is_flagged_current_offset) {
  FwLink l;
  l.open_session();
  l.sensors.current[1] = -0.3f;
  l.tick(300);
  CHECK((l.fw.flags() & kFlagCurrentOffset) != 0);
  CHECK(l.acked(l.exchange(Enable{})));  // not a trip: the PD does not use the current
  l.sensors.current[1] = 1.5f;  // the motor's own current while driven is not an offset
  run_with_heartbeats(l, 300);
  CHECK(l.fw.enabled());
  CHECK((l.fw.flags() & kFlagCurrentOffset) != 0);  // the at-rest mean, kept while driven
  l.exchange(Disable{});
  l.sensors.current[1] = 0.01f;  // re-zeroed
  l.tick(500);
  CHECK((l.fw.flags() & kFlagCurrentOffset) == 0);
}
