// Enable / watchdog / ESTOP latch / joint-limit state machine.
#include "../src/core/safety.h"
#include "check.h"

using namespace trident;

TEST(motors_are_disabled_at_boot) {
  Safety s;
  CHECK(!s.enabled());
  CHECK(!s.estopped());
  CHECK(s.check(100000, {}) == Trip::kNone);  // nothing to trip while disabled
}

TEST(watchdog_stops_the_motors_after_250_ms_without_a_host_packet) {
  Safety s;
  CHECK(s.enable(1000, {}) == Trip::kNone);
  for (uint32_t t = 1000; t <= 1250; ++t) CHECK(s.check(t, {}) == Trip::kNone);
  CHECK(s.enabled());
  CHECK(s.check(1251, {}) == Trip::kWatchdog);
  CHECK(!s.enabled());
  CHECK(s.watchdog_tripped());
  CHECK(s.check(1252, {}) == Trip::kNone);  // reported once
  CHECK(s.enable(1300, {}) == Trip::kNone);
  CHECK(!s.watchdog_tripped());
}

TEST(host_packets_keep_the_motors_enabled) {
  Safety s;
  s.enable(0, {});
  for (uint32_t t = 0; t < 5000; ++t) {
    if (t % 100 == 0) s.feed(t);
    CHECK(s.check(t, {}) == Trip::kNone);
  }
  CHECK(s.enabled());
}

TEST(watchdog_period_is_configurable) {
  Safety s;
  s.set_watchdog_ms(50);
  s.enable(0, {});
  CHECK(s.check(50, {}) == Trip::kNone);
  CHECK(s.check(51, {}) == Trip::kWatchdog);
}

TEST(watchdog_survives_the_millisecond_clock_wrap) {
  Safety s;
  s.enable(0xFFFFFF80u, {});
  CHECK(s.check(0x00000010u, {}) == Trip::kNone);      // 144 ms later
  CHECK(s.check(0x00000080u, {}) == Trip::kWatchdog);  // 256 ms later
}

TEST(estop_latches_until_the_next_enable) {
  Safety s;
  s.enable(0, {});
  s.estop();
  CHECK(!s.enabled());
  CHECK(s.estopped());
  s.disable();
  s.feed(10);
  CHECK(s.estopped());
  CHECK(s.enable(20, {}) == Trip::kNone);
  CHECK(s.enabled());
  CHECK(!s.estopped());
}

TEST(joint_leaving_its_limit_stops_the_motors_and_enable_is_refused_until_it_is_back) {
  Safety s;
  s.enable(0, {});
  CHECK(s.check(1, {true, false}) == Trip::kJointLimit);
  CHECK(!s.enabled());
  CHECK(s.enable(2, {true, false}) == Trip::kJointLimit);
  CHECK(!s.enabled());
  CHECK(s.enable(3, {}) == Trip::kNone);
  CHECK(s.enabled());
}

TEST(driver_fault_stops_the_motors_and_blocks_enable) {
  Safety s;
  s.enable(0, {});
  CHECK(s.check(1, {false, true}) == Trip::kDriverFault);
  CHECK(!s.enabled());
  CHECK(s.enable(2, {false, true}) == Trip::kDriverFault);
  CHECK(!s.enabled());
}

TEST(runaway_trips_after_the_driver_fault_and_undervoltage_last_and_only_one_blocks_enable) {
  Safety s;
  s.enable(0, {});
  Hazards both;
  both.driver_fault = true;
  both.runaway = true;
  CHECK(s.check(1, both) == Trip::kDriverFault);
  CHECK(s.enable(2, {}) == Trip::kNone);
  Hazards runaway;
  runaway.runaway = true;
  runaway.undervoltage = true;
  CHECK(s.check(3, runaway) == Trip::kRunaway);
  CHECK(s.runaway_tripped());
  Hazards low;
  low.undervoltage = true;
  low.runaway = true;  // a runaway is not a reason to refuse: only the undervoltage is
  CHECK(s.enable(4, low) == Trip::kUndervoltage);
  CHECK(s.runaway_tripped());
  CHECK(s.enable(5, {}) == Trip::kNone);
  CHECK(!s.runaway_tripped());
  CHECK(s.check(6, low) == Trip::kRunaway);
}
