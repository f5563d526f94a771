// Robot constants the firmware uses, SI units, with their source (see /work/shared/MODEL.md).
#pragma once

#include <cstdint>

namespace trident {

constexpr float kPi = 3.14159265358979f;

// Pololu 75:1 HP micro metal gearmotor (part 2361) at its 6 V spec voltage, joint side.
struct MotorParams {
  float tau_stall = 0.127f;                  // [N*m], MODEL.md parameter table
  float omega_nl = 410.0f * 2.0f * kPi / 60.0f;  // [rad/s], 410 RPM, MODEL.md
  float v_motor = 6.0f;                      // [V], motor spec voltage
  float k_t = 0.127f / 1.6f;                 // [N*m/A], stall torque / 1.6 A stall (Pololu 2361)
};

struct ControlParams {
  float kp = 1.0f;                 // [N*m/rad], MODEL.md
  float kd = 0.1f;                 // [N*m*s/rad], MODEL.md
  float joint_limit = kPi / 2.0f;  // [rad], +-90 deg hardware range
  // A joint this far beyond the limit has left it: motors off. Covers PD overshoot at a 90 deg
  // pulse, short of the mechanical stop (100 deg). A trip inside an overshoot makes it worse: the
  // motors coast, and the PD no longer brakes. On the trident_sim plant (trident_emulator, this
  // core) the paper's vertical regime (90 deg, 1000 deg/s) overshoots to 98.3 deg; 5 deg tripped
  // it, and the joint coasted on to 120 deg.
  float limit_margin = 9.0f * kPi / 180.0f;  // [rad]
  float min_bus_voltage = 6.0f;    // [V], below this nothing is driven (3S LiPo is 9.0-12.6 V)
};

// Encoder: 12 CPR (quadrature, all edges) on the motor shaft x 75.81:1 gearbox.
constexpr float kCountsPerRev = 909.72f;  // [counts/rev], 12 x 75.81 (MODEL.md "about 910")
constexpr float kRadPerCount = 2.0f * kPi / kCountsPerRev;

constexpr uint32_t kControlPeriodUs = 1000;  // 1 kHz loop
constexpr float kControlDt = 1e-6f * kControlPeriodUs;  // [s]

}  // namespace trident
