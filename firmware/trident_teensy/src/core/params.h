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
  // A joint this far beyond the limit has left it: motors off (robot file joint.trip_margin,
  // docs/protocol.md#firmware). The links collide at the limit, so a sound joint stays within the
  // stop's penetration (91.4 deg at the paper's vertical regime on the trident_sim plant); a trip
  // means a broken stop or a slipped encoder, and it must not fire inside a normal overshoot,
  // where cutting the motors would also cut the PD's braking.
  float limit_margin = robot::kJointTripMargin;  // [rad]
  float min_bus_voltage = 6.0f;    // [V], below this nothing is driven (3S LiPo is 9.0-12.6 V)
  // A bus that stays below the battery's cutoff (robot file supply.cutoff_voltage, 3.0 V per
  // cell) trips UNDERVOLTAGE: a flat pack, which further discharge damages. The bus is
  // low-pass filtered first, so a jump's sag (0.15 V at 3 A on the pack's 50 mOhm) does not
  // trip a pack that is merely low.
  float cutoff_voltage = robot::kSupplyCutoffVoltage;  // [V]
  float bus_filter_time = 0.1f;    // [s], time constant of that filter
  // With the motors off no current flows: a reading beyond this is a sensor offset (the
  // ACS724's zero is ~10 mA; the sketch zeroes it at boot), flagged CURRENT_OFFSET. Not a
  // trip: the PD does not use the current. The driver's and doctor's CURRENT_OFFSET use it.
  float current_offset_max = 0.1f;  // [A]
  float current_filter_ticks = 64.0f;  // the at-rest mean follows over ~64 ms
};

// Encoder: quadrature, all edges, on the motor shaft, times the gear ratio.
constexpr float kCountsPerRev = robot::kCountsPerRev;  // [counts/rev]
constexpr float kRadPerCount = 2.0f * kPi / kCountsPerRev;

constexpr uint32_t kControlPeriodUs = 1000;  // 1 kHz loop
constexpr float kControlDt = 1e-6f * kControlPeriodUs;  // [s]

}  // namespace trident
