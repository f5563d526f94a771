// Motor enable / heartbeat watchdog / latched ESTOP / trip state machine.
#pragma once

#include <cstdint>

#include "robot_params.h"

namespace trident {

// Why the motors were stopped, or an enable refused.
enum class Trip : uint8_t {
  kNone = 0,
  kWatchdog = 1,     // no host packet within the watchdog period
  kJointLimit = 2,   // a joint left its limit
  kDriverFault = 3,  // a motor driver pulled its fault line
  kRunaway = 4,      // a joint ran away from its setpoint against the PD's torque
  kUndervoltage = 5, // the bus stayed below the battery's cutoff
};

// What the firmware sees this tick that stops the motors (and refuses ENABLE while it lasts,
// except a runaway, which only happens with the motors driving).
struct Hazards {
  bool joint_outside = false;
  bool driver_fault = false;
  bool runaway = false;
  bool undervoltage = false;
};

class Safety {
 public:
  explicit Safety(uint32_t watchdog_ms = robot::kWatchdogMs) : watchdog_ms_(watchdog_ms) {}

  // Enable the motors, clearing the ESTOP latch and the watchdog and runaway flags. Refused
  // (returns the reason, state unchanged) while a joint is outside its limit, a driver reports
  // a fault or the bus is under the cutoff.
  Trip enable(uint32_t now_ms, const Hazards &h);
  void disable() { enabled_ = false; }
  // Motors off and latched until the next successful enable().
  void estop();
  // A valid host packet arrived.
  void feed(uint32_t now_ms) { last_feed_ms_ = now_ms; }
  // Run every control period; returns the reason when it stopped the motors just now.
  Trip check(uint32_t now_ms, const Hazards &h);

  void set_watchdog_ms(uint32_t ms) { watchdog_ms_ = ms; }
  uint32_t watchdog_ms() const { return watchdog_ms_; }
  bool enabled() const { return enabled_; }
  bool estopped() const { return estop_; }
  bool watchdog_tripped() const { return watchdog_tripped_; }  // since the last enable
  bool runaway_tripped() const { return runaway_tripped_; }    // since the last enable

 private:
  uint32_t watchdog_ms_;
  uint32_t last_feed_ms_ = 0;
  bool enabled_ = false;  // motors are disabled at boot
  bool estop_ = false;
  bool watchdog_tripped_ = false;
  bool runaway_tripped_ = false;
};

}  // namespace trident
