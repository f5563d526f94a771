// Generated from trident_description/config/robot.yaml by
// `python -m trident_common.firmware_header`; do not edit (a test checks it).
// Installed motor: 75:1. Sources of each value: the robot file.
#pragma once

#include <cstdint>

namespace trident {
namespace robot {

constexpr float kStallTorque = 0.127f;  // [N*m] motor.presets.75:1.stall_torque
constexpr float kNoLoadSpeed = 42.9350996f;  // [rad/s] motor.presets.75:1.no_load_speed
constexpr float kStallCurrent = 1.6f;  // [A] motor.presets.75:1.stall_current
constexpr float kTorqueConstant = 0.079375f;  // [N*m/A] stall torque / stall current
constexpr float kSpecVoltage = 6.0f;  // [V] motor.spec_voltage
constexpr float kSupplyVoltage = 11.0f;  // [V] supply.voltage
constexpr float kSupplyCutoffVoltage = 9.0f;  // [V] supply.cutoff_voltage
constexpr float kKp = 1.0f;  // [N*m/rad] control.kp
constexpr float kKd = 0.1f;  // [N*m*s/rad] control.kd
constexpr float kJointLimit = 1.57079633f;  // [rad] joint.limit
constexpr float kJointTripMargin = 0.0872664626f;  // [rad] joint.trip_margin
constexpr float kCountsPerRev = 909.72f;  // [counts/rev] encoder.counts_per_motor_rev x motor.presets.75:1.gear_ratio
constexpr float kLinkLength = 0.182f;  // [m] link.length
constexpr float kLinkMass = 0.054f;  // [kg] link.mass
constexpr float kInertiaScale = 2.0f;  // [-] link.inertia_scale
constexpr float kDragVertical = 0.45f;  // [N] drag.vertical
constexpr uint16_t kWatchdogMs = 250;  // [ms] control.watchdog_timeout

}  // namespace robot
}  // namespace trident
