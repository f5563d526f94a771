// A simple plant for the host program: each joint is a DC gearmotor (docs/model.md's linear
// model, joint side) driving an inertia, read through the quadrature encoder. Enough to make
// telemetry plausible; the wall-climbing dynamics live in trident_sim.
#pragma once

#include <cmath>
#include <cstdint>

#include "../src/core/firmware.h"

namespace trident {
namespace host {

struct PlantParams {
  // Each joint swings one link (mass m, length L, k_isf for the gearbox's reflected inertia,
  // from the robot file) about its end, k_isf*m*L^2/3, against the microspines' wall drag C_y
  // at mid-link. Mechanical time constant ~0.4 s.
  double inertia = static_cast<double>(robot::kInertiaScale) * robot::kLinkMass *
                   robot::kLinkLength * robot::kLinkLength / 3.0;  // [kg*m^2]
  double drag = static_cast<double>(robot::kDragVertical) * robot::kLinkLength / 2.0;  // [N*m]
  double drag_eps = 0.05;       // [rad/s]
  double viscous = 1e-4;        // [N*m*s/rad], gearbox friction
  double v_battery = 11.1;      // [V], 3S LiPo at rest
  double r_battery = 0.05;      // [ohm], pack + wiring sag
  double hard_stop = 100.0 * M_PI / 180.0;  // [rad], mechanical stop beyond the trip angle
  // Wiring faults (trident_fw_host's flags, as the emulator's BoardFaults): -1 = that
  // encoder's A/B or that motor's leads swapped; a current sensor reading off by an offset.
  int encoder_sign[2] = {1, 1};
  int motor_sign[2] = {1, 1};
  double current_offset[2] = {0.0, 0.0};  // [A]
};

class Plant {
 public:
  explicit Plant(const PlantParams &p = PlantParams{}, const MotorParams &m = MotorParams{})
      : p_(p), m_(m), bus_(p.v_battery) {}

  // Integrate `dt` [s] with the drive outputs held (zero-order hold, like the PWM).
  void step(double dt, const Outputs &out) {
    const int sub = 4;
    const double h = dt / sub;
    const double slope = m_.tau_stall / m_.omega_nl;
    for (int k = 0; k < sub; ++k) {
      double total_current = 0.0;
      for (int j = 0; j < 2; ++j) {
        double tau = -p_.viscous * rate_[j] - p_.drag * std::tanh(rate_[j] / p_.drag_eps);
        current_[j] = 0.0;
        if (out.drive_enable) {
          const double v_applied = p_.motor_sign[j] * out.duty[j] * bus_;
          const double tau_motor = m_.tau_stall * v_applied / m_.v_motor - slope * rate_[j];
          current_[j] = p_.motor_sign[j] * tau_motor / m_.k_t;  // the sensor is before the leads
          tau += tau_motor;
        }
        total_current += std::fabs(current_[j]);
        rate_[j] += h * tau / p_.inertia;  // semi-implicit Euler
        gamma_[j] += h * rate_[j];
        if (std::fabs(gamma_[j]) > p_.hard_stop) {  // plastic stop
          gamma_[j] = std::copysign(p_.hard_stop, gamma_[j]);
          rate_[j] = 0.0;
        }
      }
      bus_ = p_.v_battery - p_.r_battery * total_current;
    }
  }

  // What the board layer would read: quantised encoder counts, currents, bus voltage.
  Sensors sensors() const {
    Sensors s;
    for (int j = 0; j < 2; ++j) {
      s.count[j] = p_.encoder_sign[j] *
                   static_cast<int32_t>(std::floor(gamma_[j] / kRadPerCount));
      s.current[j] = static_cast<float>(current_[j] + p_.current_offset[j]);
    }
    s.bus_voltage = static_cast<float>(bus_);
    return s;
  }

  double gamma(int j) const { return gamma_[j]; }
  double rate(int j) const { return rate_[j]; }
  // Move a joint by force (a hand, a test): at rest at `g` [rad].
  void set_gamma(int j, double g) {
    gamma_[j] = g;
    rate_[j] = 0.0;
  }

 private:
  PlantParams p_;
  MotorParams m_;
  double gamma_[2] = {0.0, 0.0};  // [rad]
  double rate_[2] = {0.0, 0.0};   // [rad/s]
  double current_[2] = {0.0, 0.0};  // [A]
  double bus_;  // [V]
};

}  // namespace host
}  // namespace trident
