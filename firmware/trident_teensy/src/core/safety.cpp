#include "safety.h"

namespace trident {

Trip Safety::enable(uint32_t now_ms, const Hazards &h) {
  if (h.joint_outside) {
    return Trip::kJointLimit;
  }
  if (h.driver_fault) {
    return Trip::kDriverFault;
  }
  if (h.undervoltage) {
    return Trip::kUndervoltage;
  }
  estop_ = false;
  watchdog_tripped_ = false;
  runaway_tripped_ = false;
  enabled_ = true;
  last_feed_ms_ = now_ms;
  return Trip::kNone;
}

void Safety::estop() {
  enabled_ = false;
  estop_ = true;
}

Trip Safety::check(uint32_t now_ms, const Hazards &h) {
  if (!enabled_) {
    return Trip::kNone;
  }
  Trip trip = Trip::kNone;
  // Unsigned difference: correct across the 49-day wrap of the ms clock.
  if (now_ms - last_feed_ms_ > watchdog_ms_) {
    trip = Trip::kWatchdog;
    watchdog_tripped_ = true;
  } else if (h.joint_outside) {
    trip = Trip::kJointLimit;
  } else if (h.driver_fault) {
    trip = Trip::kDriverFault;
  } else if (h.runaway) {
    trip = Trip::kRunaway;
    runaway_tripped_ = true;
  } else if (h.undervoltage) {
    trip = Trip::kUndervoltage;
  }
  if (trip != Trip::kNone) {
    enabled_ = false;
  }
  return trip;
}

}  // namespace trident
