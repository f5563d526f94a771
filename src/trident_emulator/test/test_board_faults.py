"""Hardware faults of the emulated board against the firmware's real core (no pty, no DDS)."""
from __future__ import annotations

import math

import pytest
from trident_emulator.board import Board, BoardFaults
from trident_emulator.control import CommandError, FaultControl
from trident_emulator.emulator import Faults

from trident_driver.framing import Deframer
from trident_driver.messages import (
    AbortReason,
    Ack,
    Enable,
    ErrorCode,
    Hello,
    Log,
    LogLevel,
    Nack,
    Phase,
    PulseCmd,
    PulseEvent,
    StatusFlag,
    Telemetry,
    decode,
    encode,
)
from trident_sim.params import load_params


class Host:
    """The host end, ticking the board itself: what a test needs of a session."""

    def __init__(self) -> None:
        self.board = Board(load_params())
        self.deframer = Deframer()
        self.seq = 0
        self.now_us = 0
        self.got: list[object] = []
        self.control = FaultControl(self.board.faults, Faults(), lambda _s: None)

    def send(self, message: object) -> int:
        self.board.core.feed(encode(message, self.seq))
        self.seq += 1
        return self.seq - 1

    def run(self, seconds: float) -> list[object]:
        start = len(self.got)
        for _ in range(round(seconds * 1000)):
            self.now_us += 1000
            self.board.tick(self.now_us)
            self.got += [decode(p) for p in self.deframer.feed(self.board.core.take())]
        return self.got[start:]

    def session(self) -> None:
        self.send(Hello())
        self.run(0.05)

    def reply(self, seq: int) -> Ack | Nack:
        return next(m for m in self.got if isinstance(m, (Ack, Nack))
                    and getattr(m, 'acked_seq', getattr(m, 'nacked_seq', -1)) == seq)

    def last(self) -> Telemetry:
        return next(m for m in reversed(self.got) if isinstance(m, Telemetry))

    def errors(self, since: int = 0) -> list[str]:
        return [m.text.decode() for m in self.got[since:]
                if isinstance(m, Log) and m.level == LogLevel.ERROR]

    def angle(self, j: int) -> float:
        t = self.last()
        return (t.count1, t.count2)[j] * self.board.core.rad_per_count


@pytest.fixture
def host() -> Host:
    h = Host()
    h.session()
    return h


def test_a_sound_board_reports_no_faults_and_rests_straight(host):
    assert host.control.apply('status') == 'ok no faults'
    host.run(0.2)
    t = host.last()
    assert t.count1 == t.count2 == 0 and t.current1 == t.current2 == 0.0
    assert 10.9 < t.bus_voltage <= 11.0 and not t.flags & StatusFlag.JOINT_LIMIT


def test_a_reversed_encoder_counts_the_hands_motion_backwards(host):
    host.control.apply('reverse-encoder 1')
    host.control.apply('hold-joint 1 30')
    host.control.apply('hold-joint 2 30')
    host.run(1.0)
    assert host.angle(0) == pytest.approx(-math.radians(30.0), abs=math.radians(1.5))
    assert host.angle(1) == pytest.approx(math.radians(30.0), abs=math.radians(1.5))


def test_a_hand_past_the_stop_refuses_enable_then_trips_an_enabled_board(host):
    host.control.apply('hold-joint 2 100')
    host.run(1.0)
    assert host.angle(1) > math.radians(95.5)  # past the trip, against the stop's spring
    assert host.last().flags & StatusFlag.JOINT_LIMIT
    n = len(host.got)
    seq = host.send(Enable())
    host.run(0.01)
    nack = host.reply(seq)
    assert isinstance(nack, Nack) and nack.error == ErrorCode.BAD_VALUE
    assert any('ENABLE refused: joint 2 at 100.' in e and 'move it back by hand' in e
               for e in host.errors(n)), host.errors(n)
    host.control.apply('hold-joint 2 0')  # back by hand
    host.run(1.0)
    seq = host.send(Enable())
    host.run(0.05)
    assert isinstance(host.reply(seq), Ack)
    host.send(PulseCmd(7, 1.0, 0.5, 0.5, 5.0))
    host.run(0.1)
    n = len(host.got)
    host.control.apply('hold-joint 2 100')  # pushed out while enabled, a pulse running
    host.run(1.0)
    assert any('joint 2 at' in e and 'left its limit (trip at +-95.0 deg)' in e
               for e in host.errors(n)), host.errors(n)
    aborted = [m for m in host.got[n:] if isinstance(m, PulseEvent) and m.phase == 5]
    assert [(a.pulse_id, a.reason) for a in aborted] == [(7, 5)]  # JOINT_LIMIT
    assert not host.last().flags & StatusFlag.ENABLED


def test_a_driver_fault_trips_the_motors_and_refuses_enable_while_it_lasts(host):
    seq = host.send(Enable())
    host.run(0.05)
    assert isinstance(host.reply(seq), Ack)
    n = len(host.got)
    host.control.apply('driver-fault on')
    host.run(0.05)
    assert any('motor driver fault' in e for e in host.errors(n))
    t = host.last()
    assert t.flags & StatusFlag.OVERCURRENT and not t.flags & StatusFlag.ENABLED
    seq = host.send(Enable())
    host.run(0.05)
    assert isinstance(host.reply(seq), Nack)
    host.control.apply('driver-fault off')
    seq = host.send(Enable())
    host.run(0.05)
    assert isinstance(host.reply(seq), Ack)


def test_battery_and_current_offset_are_what_the_firmware_reads(host):
    host.control.apply('battery-voltage 5.5')
    host.control.apply('current-offset 2 -0.25')
    host.run(0.05)
    t = host.last()
    assert t.bus_voltage == pytest.approx(5.5) and t.flags & StatusFlag.LOW_VOLTAGE
    assert t.current1 == 0.0 and t.current2 == pytest.approx(-0.25)
    assert host.control.apply('clear') == 'ok no faults'
    host.run(0.05)
    assert not host.last().flags & StatusFlag.LOW_VOLTAGE


def test_a_reversed_motor_turns_its_joint_against_the_duty(host):
    host.control.apply('reverse-motor 1')
    seq = host.send(Enable())
    host.run(0.05)
    assert isinstance(host.reply(seq), Ack)
    host.send(PulseCmd(3, math.radians(10.0), 1.0, 1.0, 0.0))
    frames = [m for m in host.run(0.1) if isinstance(m, Telemetry)]
    assert frames[-1].count1 < 0 < max(f.duty1 for f in frames)  # joint 1: the wrong way
    assert frames[-1].count2 < 0  # joint 2 mirrored, its motor sound
    assert max(f.current1 for f in frames) > 0.0  # the sensor reads like the duty


@pytest.mark.parametrize('fault', ['reverse-encoder 2', 'reverse-motor 1'])
def test_a_reversed_joint_on_the_wall_trips_runaway_before_its_stop(host, fault):
    """The firmware (protocol 3) stops a loop running the wrong way on the plant."""
    host.control.apply(fault)
    host.send(Enable())
    host.run(0.05)
    pid = 4
    host.send(PulseCmd(pid, math.radians(30.0), 2.0, 2.0, 1.0))
    got = host.run(0.5)
    aborted = [m for m in got if isinstance(m, PulseEvent) and m.pulse_id == pid
               and m.phase == Phase.ABORTED]
    assert aborted and aborted[0].reason == AbortReason.RUNAWAY, host.errors()
    j = int(fault[-1])
    assert any(f'joint {j} ran away' in e for e in host.errors()), host.errors()
    frames = [m for m in got if isinstance(m, Telemetry)]
    peak = max(abs((f.count1, f.count2)[j - 1]) for f in frames) * host.board.core.rad_per_count
    assert peak < math.radians(80.0)  # the links collide at 90 deg
    assert host.last().flags & StatusFlag.RUNAWAY and not host.last().flags & StatusFlag.ENABLED


def test_a_flat_battery_trips_undervoltage_and_refuses_enable(host):
    host.send(Enable())
    host.run(0.05)
    host.control.apply('battery-voltage 8.5')
    host.run(0.3)
    t = host.last()
    assert t.flags & StatusFlag.UNDERVOLTAGE and not t.flags & StatusFlag.ENABLED
    assert any('below the battery cutoff 90 dV' in e for e in host.errors())
    seq = host.send(Enable())
    host.run(0.05)
    assert isinstance(host.reply(seq), Nack)


@pytest.mark.parametrize('line, error', [
    ('', 'empty command'), ('reverse-encoder 3', 'joint must be 1 or 2'),
    ('hold-joint 1 nan', 'must be finite'), ('hold-joint 1 200', 'beyond +-120 deg'),
    ('battery-voltage -1', 'must be >= 0'), ('drop-rate 2', 'within [0, 1]'),
    ('unplug 0', 'within (0, 60]'), ('explode', "unknown command 'explode'"),
    ('driver-fault maybe', 'expected on or off'), ('release', 'takes 1 arguments, got 0'),
])
def test_bad_control_commands_are_refused_naming_the_problem(line, error):
    control = FaultControl(BoardFaults(), Faults(), lambda _s: None)
    with pytest.raises(CommandError, match=None) as info:
        control.apply(line)
    assert error in str(info.value)


def test_unplug_and_link_faults_go_to_the_emulator():
    unplugged, link = [], Faults()
    control = FaultControl(BoardFaults(), link, unplugged.append)
    assert control.apply('unplug 0.5') == 'ok no faults' and unplugged == [0.5]
    assert control.apply('corrupt-rate 0.1') == 'ok corrupt-rate 0.1'
    assert link.corrupt_rate == 0.1
