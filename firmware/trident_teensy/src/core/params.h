// Constants the firmware uses, SI units. The robot's own (motor, gains, joint range, encoder,
// watchdog) come from robot_params.h, generated from trident_description/config/robot.yaml;
// what is left here are the firmware's choices.
#pragma once

#include <cstdint>

#include "robot_params.h"

namespace trident {

constexpr float kPi = 3.14159265358979f;

// The installed gearmotor at its spec voltage, joint side.
struct MotorParams {
  float tau_stall = robot::kStallTorque;    // [N*m]
  float omega_nl = robot::kNoLoadSpeed;     // [rad/s]
  float v_motor = robot::kSpecVoltage;      // [V], motor spec voltage
  float k_t = robot::kTorqueConstant;       // [N*m/A], stall torque / stall current
};

struct ControlParams {
  float kp = robot::kKp;                    // [N*m/rad]
  float kd = robot::kKd;                    // [N*m*s/rad]
  float joint_limit = robot::kJointLimit;   // [rad], +- hardware range
  // A joint this far beyond the limit has left it: motors off. Covers PD overshoot at a 90 deg
  // pulse, short of the mechanical stop (100 deg). A trip inside an overshoot makes it worse: the
  // motors coast, and the PD no longer brakes. On the trident_sim plant (trident_emulator, this
  // core) the paper's vertical regime (90 deg, 1000 deg/s) overshoots to 98.3 deg; 5 deg tripped
  // it, and the joint coasted on to 120 deg.
  float limit_margin = 9.0f * kPi / 180.0f;  // [rad]
  float min_bus_voltage = 6.0f;    // [V], below this nothing is driven (3S LiPo is 9.0-12.6 V)
};

// Encoder: quadrature, all edges, on the motor shaft, times the gear ratio.
constexpr float kCountsPerRev = robot::kCountsPerRev;  // [counts/rev]
constexpr float kRadPerCount = 2.0f * kPi / kCountsPerRev;

constexpr uint32_t kControlPeriodUs = 1000;  // 1 kHz loop
constexpr float kControlDt = 1e-6f * kControlPeriodUs;  // [s]

}  // namespace trident
