"""The Teensy firmware's C++ core, built with g++ on this machine.

Compiles ``firmware/trident_teensy`` once per session (make, incremental, into its gitignored
``build/``), runs its unit tests against the shared protocol vectors, and runs
``trident_fw_host`` (the core on a pseudo-terminal with a motor + encoder plant) against the
Python codec and against the real ``driver_node`` over DDS.
"""
from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
import fcntl
import math
import pathlib
import re
import select
import shutil
import signal
import subprocess
import time

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[3]
FW_DIR = ROOT / 'firmware' / 'trident_teensy'
VECTORS = ROOT / 'docs' / 'protocol_vectors.txt'
DEG = math.pi / 180.0


@dataclass(frozen=True)
class FirmwareBuild:
    """Paths of the host-built firmware binaries."""

    core_tests: pathlib.Path
    host: pathlib.Path


@pytest.fixture(scope='session')
def fw_build() -> FirmwareBuild:
    """Build the core tests and trident_fw_host once per session (locked: parallel runs)."""
    missing = [tool for tool in ('make', 'g++') if shutil.which(tool) is None]
    if missing:
        pytest.fail(f'cannot build the firmware core: {", ".join(missing)} not on PATH')
    build = FW_DIR / 'build' / 'pytest'
    build.mkdir(parents=True, exist_ok=True)
    # -O0: a cold build takes half the time of -O1 on this 2-core machine; the tests do not
    # need speed (the 1 kHz host loop uses ~1 us per tick even unoptimised).
    flags = 'CXXFLAGS=-std=c++17 -O0 -Wall -Wextra -Werror -Wshadow'
    with open(build / '.lock', 'w') as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        result = subprocess.run(['make', '-j2', '-C', str(FW_DIR), 'BUILD=build/pytest', flags],
                                capture_output=True, text=True, timeout=240)
    if result.returncode != 0:
        pytest.fail(f'firmware core build failed:\n{result.stdout[-3000:]}{result.stderr[-3000:]}')
    return FirmwareBuild(build / 'core_tests', build / 'trident_fw_host')


@dataclass
class FwHost:
    """A running trident_fw_host: its process, pty path and stderr log."""

    proc: subprocess.Popen
    pty: str
    log: pathlib.Path

    def output(self) -> str:
        """Return what it printed to stderr so far (firmware LOG lines among them)."""
        return self.log.read_text(errors='replace')


@pytest.fixture
def fw_host(fw_build: FirmwareBuild, tmp_path: pathlib.Path) -> Iterator[FwHost]:
    """Start trident_fw_host on a fresh pty; stop it at teardown."""
    log = tmp_path / 'fw_host.log'
    with open(log, 'wb') as err:
        proc = subprocess.Popen([str(fw_build.host)], stdout=subprocess.PIPE, stderr=err)
    assert proc.stdout is not None
    ready, _, _ = select.select([proc.stdout], [], [], 10.0)
    line = proc.stdout.readline().decode() if ready else ''
    if not line.startswith('PTY '):
        proc.kill()
        pytest.fail(f'trident_fw_host printed {line!r}, not its pty path: {log.read_text()}')
    host = FwHost(proc, line.split()[1], log)
    yield host
    proc.send_signal(signal.SIGINT)
    try:
        proc.wait(5.0)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
    proc.stdout.close()


# C++ unit tests


def test_firmware_core_unit_tests_pass_against_the_shared_vectors(fw_build: FirmwareBuild):
    result = subprocess.run([str(fw_build.core_tests), f'--vectors={VECTORS}'],
                            capture_output=True, text=True, timeout=60)
    summary = re.search(r'(\d+) tests, (\d+) failed', result.stdout)
    assert summary is not None, result.stdout + result.stderr
    failed = [line for line in result.stdout.splitlines() if line.startswith('FAIL')]
    assert result.returncode == 0 and not failed, '\n'.join(failed) + '\n' + result.stderr
    assert int(summary.group(1)) >= 50
    # the vector cases ran (a missing file fails them, it does not skip them)
    assert 'ok   vectors_every_message_encodes_and_decodes_byte_exactly' in result.stdout


def test_firmware_core_tests_fail_on_a_vectors_file_that_disagrees(
        fw_build: FirmwareBuild, tmp_path: pathlib.Path):
    text = VECTORS.read_text()
    assert 'msg|enable|0x03|3||0303009fc0|' in text
    wrong = tmp_path / 'vectors.txt'
    wrong.write_text(text.replace('msg|enable|0x03|3||0303009fc0|',
                                  'msg|enable|0x03|3||0303009fc1|'))
    result = subprocess.run([str(fw_build.core_tests), f'--vectors={wrong}', '--filter=vectors'],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 1
    assert 'msg enable: packet 0303009fc0 != 0303009fc1' in result.stderr


def test_fw_host_names_a_port_it_cannot_open(fw_build: FirmwareBuild, tmp_path: pathlib.Path):
    missing = tmp_path / 'ttyACM9'
    result = subprocess.run([str(fw_build.host), '--port', str(missing)], capture_output=True,
                            text=True, timeout=10)
    assert result.returncode == 1
    assert f'cannot open {missing}' in result.stderr
    result = subprocess.run([str(fw_build.host), '--duration', 'soon'], capture_output=True,
                            text=True, timeout=10)
    assert result.returncode == 2
    assert '--duration needs seconds' in result.stderr


# The host program against the Python codec (no ROS)


class PtyPeer:
    """The Python side of the protocol on the host program's pty."""

    def __init__(self, path: str) -> None:
        import serial

        from trident_driver.framing import Deframer

        self.port = serial.Serial(path, timeout=0)
        self.deframer = Deframer()
        self.seq = 0
        self.received: list[object] = []
        self.port.write(b'\x00')

    def send(self, message: object) -> int:
        from trident_driver.messages import encode

        seq, self.seq = self.seq, self.seq + 1
        self.port.write(encode(message, seq))
        return seq

    def pump(self, seconds: float, heartbeat: bool = True) -> None:
        """Read for ``seconds``, heartbeating every 100 ms like the driver."""
        from trident_driver.messages import Heartbeat, decode

        end = time.monotonic() + seconds
        next_beat = 0.0
        while time.monotonic() < end:
            if heartbeat and time.monotonic() >= next_beat:
                self.send(Heartbeat())
                next_beat = time.monotonic() + 0.1
            self.received += [decode(p) for p in self.deframer.feed(self.port.read(65536))]
            time.sleep(0.005)

    def of(self, cls: type) -> list:
        """Return the received messages of type ``cls``."""
        return [m for m in self.received if isinstance(m, cls)]

    def wait_for(self, predicate: Callable[[], bool], timeout: float) -> bool:
        """Pump until ``predicate()`` holds or ``timeout`` passes."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if predicate():
                return True
            self.pump(0.02)
        return predicate()


def test_fw_host_handshakes_streams_1khz_telemetry_and_runs_a_pulse_with_the_python_codec(
        fw_host: FwHost):
    from trident_driver.messages import (
        Ack,
        Config,
        Enable,
        ErrorCode,
        Hello,
        Nack,
        Phase,
        PulseCmd,
        PulseEvent,
        StatusFlag,
        Telemetry,
        Version,
    )

    peer = PtyPeer(fw_host.pty)
    peer.send(Hello())
    assert peer.wait_for(lambda: peer.of(Version), 3.0), fw_host.output()
    version = peer.of(Version)[0]
    assert version.protocol_version == 3
    assert version.counts_per_rev == pytest.approx(909.72, abs=1e-3)
    assert version.joint_limit_hi == pytest.approx(math.pi / 2)

    config_seq = peer.send(Config(telemetry_rate_hz=1000, watchdog_ms=250))
    peer.pump(0.3)
    assert any(a.acked_seq == config_seq for a in peer.of(Ack))
    peer.received.clear()
    peer.pump(1.0)
    telemetry = peer.of(Telemetry)
    # Real time on a shared 2-core machine: late ticks catch up, so judge the mean rate on the
    # firmware's own microsecond clock; exact counts per tick are checked in the C++ tests.
    assert len(telemetry) >= 500
    times = [t.fw_time_us for t in telemetry]
    assert all(b > a for a, b in zip(times, times[1:], strict=False))
    rate = (len(times) - 1) / ((times[-1] - times[0]) * 1e-6)
    assert rate == pytest.approx(1000.0, rel=0.1)
    assert all(t.flags & StatusFlag.HANDSHAKE and not t.flags & StatusFlag.ENABLED
               for t in telemetry)
    assert peer.deframer.stats.errors == 0

    # a corrupted frame is dropped and counted, nothing else happens
    peer.port.write(bytes.fromhex('030303039fc100'))
    enable_seq = peer.send(Enable())
    pulse_seq = peer.send(PulseCmd(pulse_id=42, gamma_max=60 * DEG, omega_c=-1000 * DEG,
                                   omega_e=900 * DEG, rest_time=0.05))
    assert peer.wait_for(lambda: any(e.phase == Phase.DONE for e in peer.of(PulseEvent)), 3.0)
    acked = {a.acked_seq for a in peer.of(Ack)}
    assert {enable_seq, pulse_seq} <= acked
    phases = [e.phase for e in peer.of(PulseEvent) if e.pulse_id == 42]
    assert phases == [Phase.COMPRESSING, Phase.EXTENDING, Phase.RESTING, Phase.DONE]
    during = [t for t in peer.of(Telemetry) if t.pulse_id == 42]
    # negative omega_c: joint 1 bends negative, joint 2 mirrored positive
    assert min(t.count1 for t in during) < -50
    assert max(t.count2 for t in during) > 50
    assert during[-1].rx_errors == 1

    mismatch_seq = peer.send(Hello(protocol_version=1))
    assert peer.wait_for(lambda: peer.of(Nack), 2.0)
    nack = peer.of(Nack)[-1]
    assert (nack.nacked_seq, nack.error) == (mismatch_seq, ErrorCode.VERSION_MISMATCH)
    assert 'HELLO speaks protocol 1' in fw_host.output()


def test_fw_host_answers_every_frame_of_a_flood_it_cannot_keep_up_with(fw_host: FwHost):
    """The host build reads only what fits its rx ring; the pty holds the rest (no drops).

    The flood keeps at most ``window`` frames unanswered: their ACKs fit the firmware's 8 KB
    tx ring (firmware.h kTxRing) however long this reader is descheduled. Without the window
    a loaded machine starves this process while the firmware answers 70 frames a tick, and the
    firmware rightly drops replies nobody reads: the reply side is not what is tested here.
    """
    import os
    import threading

    from trident_driver.framing import Deframer
    from trident_driver.messages import Ack, Config, Gains, Hello, MsgType, decode, encode

    peer = PtyPeer(fw_host.pty)
    peer.send(Hello())
    peer.send(Config(telemetry_rate_hz=0, watchdog_ms=250))
    count = 6000  # 84 kB of GAINS: ~80 ticks of a full rx ring
    frames = [encode(Gains(1.0, 0.1), seq % 256) for seq in range(count)]
    window = 4096 // len(encode(Ack(MsgType.GAINS, 255), 255))  # half the tx ring of ACKs
    chunk = 100
    assert window * len(frames[0]) > 5 * 1024  # a window is 6 KB, 6x the 1 KB rx ring
    fd = os.open(fw_host.pty, os.O_RDWR | os.O_NOCTTY)
    answered = threading.Condition()
    acks: list[Ack] = []

    def flood() -> None:
        for start in range(0, count, chunk):
            with answered:
                if not answered.wait_for(lambda s=start: s + chunk - len(acks) <= window, 30.0):
                    return
            os.write(fd, b''.join(frames[start:start + chunk]))  # blocks while the pty is full

    writer = threading.Thread(target=flood, daemon=True)
    writer.start()
    deframer = Deframer()
    deadline = time.monotonic() + 60.0
    while len(acks) < count and time.monotonic() < deadline:
        if select.select([fd], [], [], 0.2)[0]:
            new = [m for m in map(decode, deframer.feed(os.read(fd, 65536)))
                   if isinstance(m, Ack) and m.acked_type == MsgType.GAINS]
            with answered:
                acks += new
                answered.notify()
    writer.join(5.0)
    os.close(fd)
    assert len(acks) == count, fw_host.output()
    assert [a.acked_seq for a in acks] == [seq % 256 for seq in range(count)]
    assert 'dropped' not in fw_host.output()


# The real driver node on the host program, over DDS


def test_driver_node_on_the_firmware_runs_a_pulse_and_reports_watchdog_estop_and_limit(
        fw_host: FwHost, processes, make_node, executor, spin):
    from sensor_msgs.msg import JointState
    from std_srvs.srv import SetBool, Trigger

    from trident_common import names
    from trident_common_ros import qos
    from trident_common_ros.services import call_idempotent
    from trident_msgs.msg import GaitPulse, MotorState, PulseStatus

    driver = processes.start('trident_driver', 'driver_node', '--ros-args',
                             '-p', f'port:={fw_host.pty}', '-p', 'telemetry_rate:=500.0')
    node = make_node('firmware_probe')
    joints: list[tuple[float, JointState]] = []
    motors: list[MotorState] = []
    statuses: list[PulseStatus] = []
    node.create_subscription(JointState, names.JOINT_STATES,
                             lambda m: joints.append((time.monotonic(), m)), qos.TELEMETRY)
    node.create_subscription(MotorState, names.MOTOR_STATE, motors.append, qos.TELEMETRY)
    node.create_subscription(PulseStatus, names.PULSE_STATUS, statuses.append, qos.COMMAND)
    pulses = node.create_publisher(GaitPulse, names.GAIT_PULSE, qos.COMMAND)
    enable = node.create_client(SetBool, names.ENABLE)
    executor.add_node(node)

    def why() -> str:
        return f'driver:\n{processes.output(driver)[-3000:]}\nfw:\n{fw_host.output()[-2000:]}'

    def call_enable(on: bool) -> SetBool.Response:
        assert spin(executor, enable.service_is_ready, 10.0), why()
        reply = call_idempotent(enable, SetBool.Request(data=on),
                                lambda done, t: spin(executor, done, t), 5.0)
        assert reply is not None, why()
        return reply

    def states(pulse_id: int) -> list[int]:
        return [s.state for s in statuses if s.id == pulse_id]

    # link up: telemetry flows as /joint_states, motors reported off
    assert spin(executor, lambda: len(joints) > 200 and motors, 20.0), why()
    assert list(joints[-1][1].name) == list(names.JOINT_NAMES)
    assert not motors[-1].enabled
    n0 = len(joints)
    assert spin(executor, lambda: len(joints) > n0 + 300, 20.0), why()

    def stamp(m: JointState) -> float:
        return m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec

    # Counted over the firmware-clock stamps, not this probe's receipt (which a loaded machine
    # delays): telemetry_rate 500 Hz, set in the firmware by the driver. Over 300 samples, not
    # one step: while the clock fit settles, single steps can be squeezed (a 75 us one was seen
    # in CI under load), the span of many is not.
    rate = (len(joints) - n0) / (stamp(joints[-1][1]) - stamp(joints[n0 - 1][1]))
    assert 300.0 < rate < 700.0, rate

    response = call_enable(True)
    assert response.success, response.message + why()
    assert spin(executor, lambda: motors[-1].enabled, 2.0), why()

    pulses.publish(GaitPulse(id=7, gamma_max=90 * DEG, omega_c=1000 * DEG, omega_e=900 * DEG,
                             rest_time=0.1))
    assert spin(executor, lambda: PulseStatus.DONE in states(7), 5.0), why()
    assert [s for s in states(7) if s != PulseStatus.QUEUED] == [
        PulseStatus.COMPRESSING, PulseStatus.EXTENDING, PulseStatus.RESTING, PulseStatus.DONE]
    # /joint_states follow the pulse: joint 1 bends positive, joint 2 mirrored. The pulse's
    # samples may reach this probe after its DONE (another topic, a loaded machine): wait for
    # the samples stamped through the rest, not for the status.
    done = time.time()
    assert spin(executor, lambda: stamp(joints[-1][1]) > done, 5.0), why()
    positions = [(m.position[0], m.position[1]) for _, m in joints[n0:]]
    peak1 = max(p[0] for p in positions)
    assert 0.4 < peak1 < math.pi / 2, why()
    assert min(p[1] for p in positions) == pytest.approx(-peak1, abs=0.05)
    assert max(abs(m.effort[0]) for _, m in joints[n0:]) > 0.01  # k_T * motor current

    # watchdog: cut the host->firmware line during a long pulse
    pulses.publish(GaitPulse(id=8, gamma_max=20 * DEG, omega_c=200 * DEG, omega_e=200 * DEG,
                             rest_time=5.0))
    assert spin(executor, lambda: PulseStatus.RESTING in states(8), 3.0), why()
    fw_host.proc.send_signal(signal.SIGUSR1)
    cut = time.monotonic()
    assert spin(executor, lambda: not motors[-1].enabled, 2.0), why()
    # 250 ms after the last heartbeat, which came at most 100 ms before the cut
    assert time.monotonic() - cut > 0.12
    assert spin(executor, lambda: PulseStatus.ABORTED in states(8), 2.0), why()
    aborted = [s for s in statuses if s.id == 8 and s.state == PulseStatus.ABORTED][0]
    assert 'watchdog' in aborted.reason
    assert '[fw WARN] watchdog: no host packet for 250 ms, motors disabled' in fw_host.output()
    assert spin(executor, lambda: 'firmware: watchdog' in processes.output(driver), 2.0), why()

    # restore the line: ENABLE recovers
    fw_host.proc.send_signal(signal.SIGUSR1)
    spin(executor, lambda: False, 0.3)
    response = call_enable(True)
    assert response.success, response.message + why()
    assert spin(executor, lambda: motors[-1].enabled, 2.0), why()

    # ESTOP latches in the firmware until the next ENABLE
    estop = node.create_client(Trigger, names.ESTOP)
    assert spin(executor, estop.service_is_ready, 5.0), why()
    reply = call_idempotent(estop, Trigger.Request(), lambda done, t: spin(executor, done, t),
                            5.0)
    assert reply is not None and reply.success, why()
    assert spin(executor, lambda: motors[-1].estop and not motors[-1].enabled, 2.0), why()
    # (the driver latches on its side at once; the firmware's word comes over the wire)
    assert spin(executor, lambda: '[fw WARN] ESTOP latched' in fw_host.output(), 2.0), why()
    response = call_enable(True)
    assert response.success, response.message + why()
    assert spin(executor, lambda: motors[-1].enabled and not motors[-1].estop, 2.0), why()

    # a joint forced out of its limit during a pulse: motors off, the pulse aborted with reason
    # JOINT_LIMIT, and the firmware says which joint and where
    pulses.publish(GaitPulse(id=9, gamma_max=20 * DEG, omega_c=200 * DEG, omega_e=200 * DEG,
                             rest_time=5.0))
    assert spin(executor, lambda: PulseStatus.RESTING in states(9), 3.0), why()
    fw_host.proc.send_signal(signal.SIGUSR2)
    assert spin(executor, lambda: not motors[-1].enabled, 2.0), why()
    assert spin(executor, lambda: PulseStatus.ABORTED in states(9), 2.0), why()
    aborted = [s for s in statuses if s.id == 9 and s.state == PulseStatus.ABORTED][0]
    assert aborted.reason == 'a joint left its limit (firmware trip)', aborted.reason
    assert spin(executor, lambda: joints[-1][1].position[1] < -95 * DEG, 1.0), why()
    said = re.compile(r'firmware: joint 2 at -100\.\d deg left its limit '
                      r'\(trip at \+-95\.0 deg\): motors disabled')
    assert spin(executor, lambda: said.search(processes.output(driver)), 2.0), why()
    response = call_enable(True)
    assert not response.success  # refused while the joint is out
    assert spin(executor, lambda: 'ENABLE refused: joint 2' in processes.output(driver), 2.0)
    fw_host.proc.send_signal(signal.SIGUSR2)
    # the joint is back inside its limit (the firmware reports it) before ENABLE may succeed
    assert spin(executor, lambda: joints[-1][1].position[1] > -95 * DEG, 5.0), why()
    assert call_enable(True).success, why()
