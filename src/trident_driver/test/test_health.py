"""Named faults from the telemetry stream (trident_driver.health, pure)."""
from __future__ import annotations

import math

from trident_driver.health import HealthMonitor, flag_names, trip_cause
from trident_driver.messages import StatusFlag, Telemetry

CPR = 909.72
SESSION = int(StatusFlag.HANDSHAKE)
ENABLED = SESSION | int(StatusFlag.ENABLED)


def frame(t_us: int = 0, flags: int = SESSION, counts=(0, 0), duty=(0.0, 0.0),
          current=(0.0, 0.0), bus: float = 11.0) -> Telemetry:
    return Telemetry(t_us, counts[0], counts[1], 0.0, 0.0, current[0], current[1], bus,
                     duty[0], duty[1], 0, 0, flags, 0)


def feed(monitor: HealthMonitor, n: int, **kw) -> None:
    for i in range(n):
        monitor.update(frame(t_us=i * 1000, **kw))


def test_a_sound_board_at_rest_and_enabled_has_no_faults():
    m = HealthMonitor(CPR, 10.5)
    feed(m, 200)
    feed(m, 500, flags=ENABLED, counts=(3, -2), duty=(-0.05, 0.04), current=(0.2, -0.1))
    assert m.faults(0.0) == {}


def test_flags_are_named_and_trips_have_a_cause():
    flags = int(StatusFlag.HANDSHAKE | StatusFlag.OVERCURRENT | StatusFlag.JOINT_LIMIT)
    assert flag_names(flags) == ['HANDSHAKE', 'OVERCURRENT', 'JOINT_LIMIT']
    assert trip_cause(flags) == 'DRIVER_FAULT'
    assert trip_cause(SESSION | int(StatusFlag.JOINT_LIMIT)) == 'JOINT_LIMIT'
    assert trip_cause(SESSION | int(StatusFlag.WATCHDOG)) == 'WATCHDOG'
    assert trip_cause(SESSION) == 'DISABLED' and trip_cause(0) == 'SESSION_CLOSED'
    m = HealthMonitor(CPR, 10.5)
    feed(m, 10, flags=flags)
    assert {'DRIVER_FAULT', 'JOINT_LIMIT'} <= m.faults(0.0).keys()
    assert 'move it back by hand' in m.faults(0.0)['JOINT_LIMIT']
    m.tripped('JOINT_LIMIT')
    feed(m, 10)  # the flag is gone, the trip is remembered until the next session
    assert 'last trip' in m.faults(0.0)['JOINT_LIMIT']
    m.reset(CPR)
    assert m.faults(0.0) == {}


def test_battery_low_and_current_offset_are_judged_at_rest():
    m = HealthMonitor(CPR, 10.5)
    feed(m, 300, bus=10.1, current=(0.0, 0.3))
    faults = m.faults(0.0)
    assert 'charge the battery' in faults['BATTERY_LOW']
    assert 'joint 2 reads +0.300 A' in faults['CURRENT_OFFSET']
    assert 'joint 1' not in faults['CURRENT_OFFSET']
    feed(m, 300, flags=ENABLED, bus=9.0, current=(1.0, 1.0))  # under load: not judged
    assert m.rest_bus == 10.1


def test_a_joint_that_stays_out_against_its_drive_is_drive_reversed():
    m = HealthMonitor(CPR, 10.5)
    out = round(math.radians(89.0) / (2 * math.pi) * CPR)
    feed(m, 200, flags=ENABLED, counts=(0, -out), duty=(0.0, 0.8))
    assert 'DRIVE_REVERSED' not in m.faults(0.0)  # 0.2 s: a sound joint may still be coming
    feed(m, 400, flags=ENABLED, counts=(0, -out), duty=(0.0, 0.8))
    assert 'joint 2 stays out' in m.faults(0.0)['DRIVE_REVERSED']
    m2 = HealthMonitor(CPR, 10.5)  # the same during a pulse is the pulse's doing
    feed(m2, 600, flags=ENABLED | int(StatusFlag.PULSE_ACTIVE), counts=(out, 0),
         duty=(-0.8, 0.0))
    assert 'DRIVE_REVERSED' not in m2.faults(0.0)


def test_link_events_are_listed_for_a_while_after_a_counter_moves():
    m = HealthMonitor(CPR, 10.5)
    m.event('FRAME_ERRORS', 0, 0.0)  # the first report sets the reference
    assert 'FRAME_ERRORS' not in m.faults(0.0)
    m.event('FRAME_ERRORS', 3, 10.0)
    assert m.faults(12.0)['FRAME_ERRORS'] == '2.0 s ago'
    m.event('FRAME_ERRORS', 3, 20.0)
    assert 'FRAME_ERRORS' not in m.faults(20.0)


def test_an_acknowledged_enable_clears_the_trip_and_the_drive_verdict():
    m = HealthMonitor(CPR, 10.5)
    out = round(math.radians(89.0) / (2 * math.pi) * CPR)
    feed(m, 600, flags=ENABLED, counts=(out, 0), duty=(-0.8, 0.0))
    m.tripped('DRIVER_FAULT')
    assert {'DRIVE_REVERSED', 'DRIVER_FAULT'} <= m.faults(0.0).keys()
    m.enabled()
    assert m.faults(0.0) == {}


def test_protocol_3_trips_and_the_current_offset_flag_are_named_with_what_to_do():
    runaway = SESSION | int(StatusFlag.RUNAWAY)
    under = SESSION | int(StatusFlag.UNDERVOLTAGE)
    assert trip_cause(runaway | int(StatusFlag.JOINT_LIMIT)) == 'RUNAWAY'  # a runaway's flag
    assert trip_cause(under) == 'UNDERVOLTAGE'
    assert trip_cause(under | int(StatusFlag.OVERCURRENT)) == 'DRIVER_FAULT'
    m = HealthMonitor(CPR, 10.5)
    feed(m, 10, flags=runaway | int(StatusFlag.UNDERVOLTAGE) | int(StatusFlag.CURRENT_OFFSET))
    faults = m.faults(0.0)
    assert 'encoder or a motor wired the wrong way round' in faults['RUNAWAY']
    assert 'charge the battery' in faults['UNDERVOLTAGE']
    assert faults['CURRENT_OFFSET'].startswith('firmware flag CURRENT_OFFSET: ')
    m.tripped('RUNAWAY')
    feed(m, 200, current=(0.0, -0.4))  # flags clear; the driver's own reading still names it
    faults = m.faults(0.0)
    assert 'last trip' in faults['RUNAWAY']
    assert faults['CURRENT_OFFSET'].startswith('joint 2 reads -0.')


def test_a_firmware_build_older_than_min_firmware_build_is_named_firmware_old():
    m = HealthMonitor(CPR, 10.5, min_build=20261213)
    m.reset(CPR, 20250101)
    assert 'firmware build 20250101 is older than 20261213' in m.faults(0.0)['FIRMWARE_OLD']
    m.reset(CPR, 20261213)
    assert 'FIRMWARE_OLD' not in m.faults(0.0)
    assert 'FIRMWARE_OLD' not in HealthMonitor(CPR, 10.5).faults(0.0)  # 0: any build
