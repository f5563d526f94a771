from __future__ import annotations

import os
import pathlib
import select
import subprocess
import sys
import time
import tty

import pytest

from trident_driver.framing import Deframer
from trident_driver.messages import Hello, Log, Telemetry, Version, decode, encode

EXE = pathlib.Path(__file__).resolve().parents[3] / 'install' / 'trident_emulator' / 'lib' / \
    'trident_emulator' / 'teensy_emulator'


def read_messages(fd, enough, timeout=20.0):
    """Read and decode from ``fd`` until ``enough(messages)`` holds (or ``timeout`` [s])."""
    deframer, out = Deframer(), []
    end = time.monotonic() + timeout
    while not enough(out) and time.monotonic() < end:
        if select.select([fd], [], [], 0.05)[0]:
            out += [decode(p) for p in deframer.feed(os.read(fd, 4096))]
    return out, deframer


def test_emulator_attaches_to_a_given_tty_and_speaks_the_protocol():
    master, slave = os.openpty()
    tty.setraw(master)
    proc = subprocess.Popen([sys.executable, str(EXE), '--attach', os.ttyname(slave), '--ble'],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        assert proc.stdout.readline().strip() == f'PTY {os.ttyname(slave)}'
        assert select.select([master], [], [], 10.0)[0]
        assert os.read(master, 1) == b'\x00'  # the leading delimiter after boot (section 1)
        os.write(master, b'\x00' + encode(Hello(), 0))
        messages, deframer = read_messages(
            master, lambda got: sum(isinstance(m, Telemetry) for m in got) > 100)
        assert isinstance(messages[0], Log) and b'trident fw ready' in messages[0].text
        assert isinstance(messages[1], Version) and messages[1].firmware_build == 1
        telemetry = [m for m in messages if isinstance(m, Telemetry)]
        assert len(telemetry) > 100  # 200 Hz default, through 20-byte BLE chunks
        assert deframer.stats.errors == 0
    finally:
        proc.terminate()
        proc.wait(5)
        os.close(master)
        os.close(slave)


def test_emulator_refuses_a_missing_tty_with_a_clear_message(tmp_path):
    missing = tmp_path / 'ttyACM7'
    proc = subprocess.run([sys.executable, str(EXE), '--attach', str(missing)],
                          capture_output=True, text=True, timeout=30)
    assert proc.returncode == 2
    assert f'cannot attach to {missing}' in proc.stderr


def test_emulator_mocap_publishes_the_plants_head_markers_at_100_hz_in_wall_time(
        processes, make_node, executor, spin, tmp_path):
    import numpy as np

    from trident_common import names
    from trident_common.frames import wall_to_world
    from trident_common_ros import qos
    from trident_msgs.msg import MarkerSet
    from trident_sim.markers import marker_positions_wall

    node = make_node('emulator_mocap_test')
    executor.add_node(node)
    frames = []
    node.create_subscription(MarkerSet, names.MOCAP_MARKERS, frames.append, qos.TELEMETRY)
    link = tmp_path / 'tty'
    proc = processes.start('trident_emulator', 'teensy_emulator', '--link', str(link), '--mocap')
    assert spin(executor, lambda: len(frames) >= 150, 20.0), processes.output(proc)
    received = time.time()
    assert link.is_symlink()  # the pty appears once the markers flow

    numbers = [m.frame_number for m in frames]
    assert numbers == list(range(numbers[0], numbers[0] + len(numbers)))  # none lost
    stamps = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in frames])
    assert np.median(np.diff(stamps)) == pytest.approx(0.01, abs=1e-4)  # 100 Hz
    assert abs(stamps[-1] - received) < 0.5  # the system clock, as the driver stamps
    # the plant hangs straight at the wall origin: the markers of head (0, 0), theta1 -90 deg
    expected = wall_to_world(marker_positions_wall(np.zeros(2), -np.pi / 2))
    last = frames[-1]
    assert last.header.frame_id == names.FRAME_WORLD and list(last.names) == list(
        names.HEAD_MARKERS)
    got = np.array([[p.x, p.y, p.z] for p in last.positions])
    np.testing.assert_allclose(got, expected, atol=1e-9)
    proc.terminate()
    assert proc.wait(10) == 0, processes.output(proc)
    assert not link.is_symlink()  # the port vanished with the emulator


def test_emulator_mocap_in_a_namespace_feeds_that_robots_mocap_node_only(
        processes, make_node, executor, spin, tmp_path):
    from geometry_msgs.msg import PoseStamped

    from trident_common import names
    from trident_common_ros import qos
    from trident_msgs.msg import MarkerSet

    node = make_node('emulator_ns_test')
    executor.add_node(node)
    root_markers, poses = [], []
    node.create_subscription(MarkerSet, names.absolute(names.MOCAP_MARKERS), root_markers.append,
                             qos.TELEMETRY)
    node.create_subscription(PoseStamped, names.absolute(names.HEAD_POSE, '/r1'), poses.append,
                             qos.TELEMETRY)
    emu = processes.start('trident_emulator', 'teensy_emulator', '--link', str(tmp_path / 'tty'),
                          '--mocap', '--namespace', 'r1')
    mocap = processes.start('trident_mocap', 'mocap_node', '--ros-args', '-r', '__ns:=/r1',
                            '-p', 'frame_prefix:=r1/')
    assert spin(executor, lambda: len(poses) >= 20, 30.0), processes.output(mocap)
    assert f'MOCAP {names.absolute(names.MOCAP_MARKERS, "/r1")}' in processes.output(emu)
    assert poses[-1].header.frame_id == names.FRAME_WALL  # shared frame; head is r1/head on TF
    # the plant hangs at the wall origin: so does the head mocap_node derives from the markers
    assert abs(poses[-1].pose.position.x) < 1e-6 and abs(poses[-1].pose.position.y) < 1e-6
    assert not root_markers
    assert spin(executor, lambda: ('teensy_emulator_vicon', '/r1') in
                node.get_node_names_and_namespaces(), 20.0)


def test_emulator_refuses_a_bad_namespace_naming_the_rule(tmp_path):
    proc = subprocess.run([sys.executable, str(EXE), '--link', str(tmp_path / 'tty'), '--mocap',
                           '--namespace', 'r1/'], capture_output=True, text=True, timeout=30)
    assert proc.returncode == 2
    assert "namespace 'r1/': must not end with /" in proc.stderr
    assert not (tmp_path / 'tty').exists()
