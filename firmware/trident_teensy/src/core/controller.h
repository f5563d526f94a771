// PD joint control clipped to the linear DC-motor envelope and the joint limits, the motor
// voltage model that turns a torque into a PWM duty, and the encoder velocity estimator.
#pragma once

#include "params.h"

namespace trident {

// Torque range [N*m] the motor can give at joint speed `gamma_dot` [rad/s] on bus `v_bus` [V]
// (docs/model.md#controller): tau_max = max(0, V*tau_st - tau_st/omega_nl*max(gd, 0)), tau_min mirrored.
struct TorqueRange {
  float lo;
  float hi;
};
TorqueRange motor_envelope(float gamma_dot, float v_bus, const MotorParams &motor);

// PD torques [N*m] for both joints at command (gamma_c, omega_cmd), joint 2 mirrored:
//   tau1 = kp*( gamma_c - g1) + kd*( omega_cmd - gd1)
//   tau2 = kp*(-gamma_c - g2) + kd*(-omega_cmd - gd2)
// gamma_c is clamped to +-joint_limit, each torque to its motor envelope, and a torque that
// would push a joint already at its limit further out is cut to 0.
void pd_torque(float gamma_c, float omega_cmd, const float gamma[2], const float gamma_dot[2],
               float v_bus, const ControlParams &ctrl, const MotorParams &motor, float tau[2]);

// PWM duty in [-1, 1] that makes the motor produce `tau` [N*m] at `gamma_dot` [rad/s]:
// tau = tau_st*(V_applied/v_motor) - tau_st/omega_nl*gamma_dot, duty = V_applied / v_bus.
// 0 when the bus is below ctrl.min_bus_voltage.
float torque_to_duty(float tau, float gamma_dot, float v_bus, const ControlParams &ctrl,
                     const MotorParams &motor);

// Second-order tracking observer for one encoder: at 910 counts/rev a 1 ms difference is
// quantised to 6.9 rad/s, far too coarse for the Kd term, so velocity is tracked through a
// critically damped loop of natural frequency `omega_n` [rad/s].
class VelocityEstimator {
 public:
  explicit VelocityEstimator(float omega_n = 2.0f * kPi * 40.0f) : kp_(2.0f * omega_n),
      ki_(omega_n * omega_n) {}
  // Feed the measured angle [rad] every `dt` [s]; returns the velocity estimate [rad/s].
  float update(float angle, float dt);
  void reset(float angle);
  float angle() const { return angle_; }
  float velocity() const { return velocity_; }

 private:
  float kp_;
  float ki_;
  float angle_ = 0.0f;
  float velocity_ = 0.0f;
};

}  // namespace trident
