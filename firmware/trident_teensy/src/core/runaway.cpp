#include "runaway.h"

#include <cmath>

namespace trident {

bool RunawayDetector::update(float error, float rate, float tau) {
  const float away = std::fabs(error);
  const float speed = std::fabs(rate);
  // error * rate < 0: gamma moves away from the setpoint; tau * rate < 0: against the torque.
  if (!(away > p_.min_error && speed > p_.min_rate && error * rate < 0.0f && tau * rate < 0.0f)) {
    ticks_ = 0;
    return false;
  }
  if (ticks_ == 0) {
    start_error_ = away;
    start_rate_ = speed;
  }
  if (++ticks_ < p_.window_ticks) {
    return false;
  }
  ticks_ = 0;  // a new window either way
  return speed > start_rate_ && away > start_error_;
}

}  // namespace trident
