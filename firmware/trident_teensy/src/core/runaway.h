// Runaway detection for one joint: the PD pushes toward the setpoint and the joint speeds away.
//
// A reversed encoder or motor turns the PD's negative feedback positive: the error grows
// exponentially (e-fold ~35 ms at kp = 1 on one link) until the links collide at the stop,
// short of the joint-limit trip. A sound joint can also move away from its setpoint against
// the torque, but only while the PD brakes it (an overshoot) or for an impact's few ms; a
// runaway is the one that keeps speeding up against the torque for a whole window.
#pragma once

#include <cstdint>

#include "params.h"

namespace trident {

struct RunawayParams {
  float min_error = 5.0f * kPi / 180.0f;  // [rad] |setpoint - gamma| beyond the PD's play ...
  float min_rate = 0.5f;                  // [rad/s] ... moving away faster than the rate noise
  uint32_t window_ticks = 30;  // [control ticks = ms]: well under the ~80 ms to the stop
};

class RunawayDetector {
 public:
  explicit RunawayDetector(const RunawayParams &p = RunawayParams{}) : p_(p) {}

  // One control tick: `error` = setpoint - gamma [rad], `rate` = d(gamma)/dt [rad/s], `tau` =
  // the torque the PD commanded [N*m]. Returns true when the joint has run away: for
  // window_ticks ticks in a row it moved away from the setpoint against the torque, and at
  // the end it was faster and farther out than at the start. A window that ends slower (the
  // PD braking an overshoot) starts the next one.
  bool update(float error, float rate, float tau);
  void reset() { ticks_ = 0; }

 private:
  RunawayParams p_;
  uint32_t ticks_ = 0;  // ticks in a row moving away against the torque
  float start_error_ = 0.0f;  // [rad] |error| at the window's start
  float start_rate_ = 0.0f;   // [rad/s] |rate| at the window's start
};

}  // namespace trident
