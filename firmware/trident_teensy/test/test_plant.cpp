// The host program's plant, and the firmware closing the loop on it.
#include <cmath>

#include "../host/plant.h"
#include "check.h"
#include "fw_link.h"

using namespace trident;
using namespace trident::host;

TEST(plant_reaches_the_no_load_speed_at_full_duty) {
  Outputs out;
  out.drive_enable = true;
  out.duty[0] = 1.0f;
  out.duty[1] = -1.0f;
  PlantParams p;
  p.hard_stop = 1e9;  // no stop and no wall: the motor alone
  p.drag = 0.0;
  Plant free_plant(p);
  for (int k = 0; k < 3000; ++k) free_plant.step(1e-3, out);
  const MotorParams m;
  // Steady state: tau_st*V/v_m = slope*w + viscous*w, with the bus sagging a little.
  const double w = free_plant.rate(0);
  CHECK(w > 0.9 * m.omega_nl * 11.1 / 6.0);
  CHECK(w < m.omega_nl * 11.1 / 6.0);
  CHECK_NEAR(free_plant.rate(1), -w, 1e-9);
}

TEST(plant_coasts_when_disabled_and_quantises_the_encoder) {
  Plant plant;
  plant.set_gamma(0, 3.5 * kRadPerCount);
  plant.set_gamma(1, -0.5 * kRadPerCount);
  const Sensors s = plant.sensors();
  CHECK_EQ(s.count[0], 3);
  CHECK_EQ(s.count[1], -1);
  plant.step(1e-3, Outputs{});
  CHECK_EQ(plant.rate(0), 0.0);
  CHECK_EQ(plant.sensors().current[0], 0.0f);
}

TEST(firmware_on_the_plant_follows_a_pulse_with_joint_2_mirrored) {
  FwLink l;
  Plant plant;
  l.open_session();
  l.send(proto::Enable{});
  proto::PulseCmd cmd;
  cmd.pulse_id = 1;
  cmd.gamma_max = kPi / 2;
  cmd.omega_c = 1000.0f * kPi / 180.0f;
  cmd.omega_e = 900.0f * kPi / 180.0f;
  l.send(cmd);
  double peak[2] = {0.0, 0.0};
  for (int t = 0; t < 800; ++t) {
    if (t % 100 == 0) l.send(proto::Heartbeat{});
    l.sensors = plant.sensors();
    l.tick();
    plant.step(1e-3, l.out);
    peak[0] = std::max(peak[0], plant.gamma(0));
    peak[1] = std::min(peak[1], plant.gamma(1));
  }
  CHECK(l.fw.enabled());
  CHECK(peak[0] > 0.4 * kPi / 2);  // a loaded joint lags the 90 ms compression
  CHECK(peak[0] < kPi / 2);
  CHECK_NEAR(peak[1], -peak[0], 0.02);
  CHECK_NEAR(plant.gamma(0), 0.0, 0.1);  // back near straight (wall drag leaves a dead band)
  const auto tel = l.all<proto::Telemetry>();
  CHECK(tel.size() > 100);
  float max_current = 0.0f;
  for (const auto &t : tel) max_current = std::max(max_current, std::fabs(t.current1));
  CHECK(max_current > 0.5f);  // telemetry carries the motor current
}

namespace {
// Closed loop for `ms` ticks with heartbeats; returns the largest |gamma_j| [rad] while enabled.
double run_loop(FwLink &l, Plant &plant, int ms, int j) {
  double peak = 0.0;
  for (int t = 0; t < ms; ++t) {
    if (t % 100 == 0) l.send(proto::Heartbeat{});
    l.sensors = plant.sensors();
    l.tick();
    plant.step(1e-3, l.out);
    if (l.fw.enabled()) peak = std::max(peak, std::fabs(plant.gamma(j)));
  }
  return peak;
}
}  // namespace

TEST(a_reversed_encoder_or_motor_trips_runaway_long_before_the_stop) {
  for (int kind = 0; kind < 2; ++kind) {
    PlantParams p;
    (kind == 0 ? p.encoder_sign : p.motor_sign)[1] = -1;
    Plant plant(p);
    plant.set_gamma(1, 10.0 * kPi / 180.0);  // off straight a little, as a real joint is
    FwLink l;
    l.open_session();
    l.send(proto::Enable{});
    const double peak = run_loop(l, plant, 500, 1);
    CHECK(!l.fw.enabled());
    CHECK((l.fw.flags() & proto::kFlagRunaway) != 0);
    CHECK(l.any_log_contains("joint 2 ran away"));
    CHECK(peak < 60.0 * kPi / 180.0);  // the links collide at 90 deg
    const uint16_t s = l.exchange(proto::Enable{});  // ENABLE judges the drive afresh
    CHECK(l.acked(s));
    CHECK((l.fw.flags() & proto::kFlagRunaway) == 0);
  }
}

TEST(a_sound_joint_never_trips_runaway_through_fast_pulses_and_their_overshoot) {
  Plant plant;
  FwLink l;
  l.open_session();
  l.send(proto::Enable{});
  proto::Gains g;  // the stiffest gains the protocol takes: the most overshoot
  g.kp = 20.0f;
  g.kd = 0.0f;
  l.send(g);
  for (uint32_t id = 1; id <= 4; ++id) {
    proto::PulseCmd cmd;
    cmd.pulse_id = id;
    cmd.gamma_max = kPi / 2;
    cmd.omega_c = (id % 2 ? 1.0f : -1.0f) * 78.0f;
    cmd.omega_e = 78.0f;
    l.send(cmd);
    run_loop(l, plant, 400, 0);
  }
  CHECK(l.fw.enabled());
  CHECK((l.fw.flags() & proto::kFlagRunaway) == 0);
  CHECK(!l.any_log_contains("ran away"));
  CHECK_EQ(l.all<proto::PulseEventMsg>().back().phase, static_cast<uint8_t>(Phase::kDone));
}
