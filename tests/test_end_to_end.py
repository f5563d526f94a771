"""End to end: bringup (sim and emulator backends), steering, recording, replay, shutdown."""
from __future__ import annotations

import csv
import math
import pathlib
import re
import signal
import subprocess
import sys
import time

from mcap_ros2.reader import read_ros2_messages
import psutil
import pytest
import yaml

from trident_bringup.motors import set_motors
from trident_common import names
from trident_common.names import absolute as topic  # bags and the graph: absolute names
from trident_common.pulse import Pulse
from trident_common.robot import default_robot
from trident_sim.model import simulate_jump
from trident_sim.params import load_params

ROOT = pathlib.Path(__file__).resolve().parents[1]
BACKEND_TOPICS = {topic(n) for n in (names.JOINT_STATES, names.MOTOR_STATE, names.PULSE_STATUS,
                                     names.DIAGNOSTICS)}
GAIT_TOPICS = {topic(n) for n in (names.GAIT_PULSE, names.GAIT_STATE)}
MOCAP_TOPICS = {topic(n) for n in (names.MOCAP_MARKERS, names.HEAD_POSE, names.JUMP_METRICS)}
DESCRIPTION_TOPICS = {topic(n) for n in (names.TF, names.TF_STATIC, names.ROBOT_DESCRIPTION)}
METRIC_FIELDS = ('apex_rise', 'net_rise', 'lateral_displacement', 'slip')
TELEMETRY = 0.005  # [s], one joint-state period at the sim's 200 Hz

pytestmark = [pytest.mark.slow,
              pytest.mark.filterwarnings('ignore::DeprecationWarning:mcap_ros2.*')]


def tool(package: str, executable: str, *args: str, timeout: float = 60.0
         ) -> subprocess.CompletedProcess:
    exe = ROOT / 'install' / package / 'lib' / package / executable
    return subprocess.run([sys.executable, str(exe), *args], capture_output=True, text=True,
                          timeout=timeout)


def bag_messages(bag: pathlib.Path) -> dict[str, list]:
    """Every message of the bag by topic, read with the independent mcap reader."""
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    out: dict[str, list] = {t['topic_metadata']['name']: []
                            for t in meta['topics_with_message_count']}
    for rel in meta['relative_file_paths']:
        for m in read_ros2_messages(str(bag / rel)):
            out[m.channel.topic].append(m.ros_msg)
    return out


def child_pids(output: str) -> list[int]:
    return [int(p) for p in re.findall(r'started \S+ \(pid (\d+)\)', output)]


def stop_bringup(processes, proc, sig=signal.SIGINT) -> str:
    """Stop the bringup with ``sig``; check it and every child it started are gone."""
    proc.send_signal(sig)
    assert proc.wait(60) == 0, processes.output(proc)
    output = processes.output(proc)
    pids = child_pids(output)
    assert len(pids) >= 3
    alive = [p for p in pids if psutil.pid_exists(p)
             and psutil.Process(p).status() != psutil.STATUS_ZOMBIE]
    assert alive == [], f'left running: {alive}'
    # the motors were switched off through /trident/enable before any node was stopped
    assert 'bringup: recording every topic' in output, output
    assert 'motors: motors disabled' in output, output
    assert output.index('motors: motors disabled') < output.index('bringup: stopped')
    return output


def assert_disabled_while_backend_ran(motor_states: list) -> None:
    enabled = [m.enabled for m in motor_states]
    assert any(enabled), 'the motors were never enabled'
    last_on = max(i for i, e in enumerate(enabled) if e)
    # several telemetry samples show the motors off before the backend went away
    assert len(enabled) - 1 - last_on >= 5 and not any(enabled[last_on + 1:])


def start_bringup(processes, tmp_path, *args):
    proc = processes.start('trident_bringup', 'bringup', '--record', '--bag',
                           str(tmp_path / 'bag'), '--log-dir', str(tmp_path / 'logs'), *args)
    deadline = time.monotonic() + 60.0  # the driver takes commands once bringup activated it
    while 'bringup: running' not in processes.output(proc) and time.monotonic() < deadline:
        assert proc.poll() is None, processes.output(proc)
        time.sleep(0.1)
    print(set_motors(True, timeout=40.0))
    log = tmp_path / 'logs' / 'record.log'
    deadline = time.monotonic() + 30.0
    # the markers too: the bag must hold the first jump's stance (see test_sim_bringup_...)
    joined = BACKEND_TOPICS | GAIT_TOPICS | {topic(names.MOCAP_MARKERS)}
    while not all(f'recording {t} ' in log.read_text() for t in joined):
        assert time.monotonic() < deadline, log.read_text()
        time.sleep(0.1)  # polling a log file: nothing to block on
    return proc


def steer_and_check_the_bag(processes, tmp_path, proc, sim: bool, goal=(0.0, 0.14)
                            ) -> dict[str, list]:
    """Steer to ``goal`` [m], stop the bringup; check the bag holds every topic and the goal."""
    steer = tool('trident_gait', 'steer', '--goal', *map(str, goal), '--timeout', '40')
    assert steer.returncode == 0, steer.stdout + steer.stderr
    assert 'steer: reached' in steer.stdout
    second = tool('trident_bringup', 'bringup', '--backend', 'sim')
    assert second.returncode == 1 and (
        f'a Trident bringup (pid {proc.pid}) on this host already runs the backend of '
        '/trident/enable') in second.stderr, second.stderr
    stop_bringup(processes, proc, signal.SIGTERM)

    got = bag_messages(tmp_path / 'bag')
    expected = BACKEND_TOPICS | GAIT_TOPICS | MOCAP_TOPICS | DESCRIPTION_TOPICS
    assert expected <= set(got)
    assert all(got[t] for t in expected), {t: len(got[t]) for t in expected}
    assert_disabled_while_backend_ran(got[topic(names.MOTOR_STATE)])
    head = got[topic(names.HEAD_POSE)][-1].pose.position
    assert math.hypot(head.x - goal[0], head.y - goal[1]) < 0.06
    assert_bag_shows_the_robot(got, truth=sim)
    return got


def assert_bag_shows_the_robot(got: dict[str, list], truth: bool) -> None:
    """The bag has what Foxglove needs to draw the robot climbing: URDF, the whole TF tree."""
    (description,) = got[topic(names.ROBOT_DESCRIPTION)]
    assert '<robot name="trident">' in description.data
    static = {(t.header.frame_id, t.child_frame_id) for m in got[topic(names.TF_STATIC)]
              for t in m.transforms}
    assert {('world', 'wall'), ('head', 'link1'), ('head', 'head1'), ('link3', 'tail')} <= static
    moving = {}
    for m in got[topic(names.TF)]:
        for t in m.transforms:
            moving.setdefault((t.header.frame_id, t.child_frame_id), []).append(t)
    assert {('wall', 'head'), ('link1', 'link2'), ('link2', 'link3')} <= set(moving)
    assert (('wall', 'head_truth') in moving) == truth  # the simulator's ground truth
    heads = moving[('wall', 'head')]
    stamps = {(t.header.stamp.sec, t.header.stamp.nanosec) for t in heads}
    # a transform for every measured pose, with its stamp (the recorder joins topics one by one)
    # (and the recording stops one topic at a time: the last pose may outlive its transform)
    last = max(stamps)
    late = [p for p in got[topic(names.HEAD_POSE)][20:]
            if (p.header.stamp.sec, p.header.stamp.nanosec) not in stamps
            and (p.header.stamp.sec, p.header.stamp.nanosec) < last]
    assert late == []
    rise = heads[-1].transform.translation.y - heads[0].transform.translation.y
    assert rise > 0.05  # the recorded head frame climbs


def test_sim_bringup_steers_to_the_goal_records_every_topic_and_replays_to_same_metrics(
        processes, tmp_path):
    """The offline analysis of the bag equals the model for the first jump, and the live metrics.

    The first jump starts from the model's rest state (hanging straight, joints at zero), so
    ``simulate_jump`` of the first recorded pulse is its independent expectation. It is checked
    against the analysis of the bag, which is a complete record (the recorder is reliable); the
    live mocap node takes its inputs best effort (qos.MEASUREMENT), so on a loaded machine it
    can lose frames, and it flags such a jump (gap_frames, valid): a CI run's live first jump
    had 50 frames missing around the apex and a rise 5 mm low. Only an unflagged live jump is
    held to the model and to the bag. Bounds, from the physics and the sampling (not from this
    run):

    - start: the pulse's first 1 kHz tick is the COMPRESSING stamp; the onset is the last
      telemetry sample before the torque step, so it lies in [stamp - 5 ms, stamp] (200 Hz).
    - apex rise and lateral displacement: the node's plant matches the model within 1 mm
      (docs/model.md#numerics), the markers carry no noise, and the apex is refined between
      100 Hz frames to well under 0.5 mm: 1.5 mm.
    - duration (start to apex): 5 ms for the onset sample, 1 ms for the plant's tick, and the
      refined apex lies within one 10 ms frame of the true one: 16 ms.

    Before the fix in trident_mocap.metrics the offline start of the first jump was the first
    marker frame of the bag when the markers joined mid-stance, not the pulse onset.
    """
    proc = start_bringup(processes, tmp_path, '--backend', 'sim', '--real-time-factor', '1')
    got = steer_and_check_the_bag(processes, tmp_path, proc, sim=True)
    bag = tmp_path / 'bag'
    live = got[topic(names.JUMP_METRICS)]
    assert len(live) >= 1

    pulse = got[topic(names.GAIT_PULSE)][0]
    ref = simulate_jump(load_params(), Pulse(pulse.gamma_max, pulse.omega_c, pulse.omega_e,
                                             pulse.rest_time, id=pulse.id))
    compressing = next(m.header for m in got[topic(names.PULSE_STATUS)]
                       if m.id == pulse.id and m.state == 1)  # PulseStatus.COMPRESSING
    t0 = compressing.stamp.sec + 1e-9 * compressing.stamp.nanosec

    def assert_first_jump_is_the_model(start, apex_rise, lateral, duration):
        assert t0 - TELEMETRY - 1e-6 <= start <= t0 + 1e-6
        assert apex_rise == pytest.approx(ref.apex_dy, abs=1.5e-3)
        assert lateral == pytest.approx(ref.apex_dx, abs=1.5e-3)
        assert duration == pytest.approx(ref.apex_time, abs=0.016)

    original = analyse(bag, tmp_path / 'analysis-bag')
    first = original[0]
    assert first['valid'] == 'True' and int(first['gap_frames']) == 0
    assert_first_jump_is_the_model(*(float(first[c]) for c in (
        'start_time_s', 'apex_rise_m', 'lateral_displacement_m', 'duration_s')))
    if live[0].gap_frames == 0:
        assert_first_jump_is_the_model(live[0].start_time, live[0].apex_rise,
                                       live[0].lateral_displacement, live[0].duration)

    # record -> replay -> record again -> analyse == the metrics the live mocap node published
    again = tmp_path / 'replayed'
    rec = processes.start('trident_bringup', 'record', '-o', str(again), names.MOCAP_MARKERS,
                          names.JOINT_STATES, names.MOTOR_STATE)
    play = tool('trident_bringup', 'replay', str(bag), '--rate', '2', '--topics',
                names.MOCAP_MARKERS, names.JOINT_STATES, names.MOTOR_STATE, '--wait-for',
                names.MOCAP_MARKERS, names.JOINT_STATES, names.MOTOR_STATE)
    assert play.returncode == 0, play.stderr
    assert processes.stop(rec, timeout=30) == 0
    replayed = bag_messages(again)
    assert len(replayed[topic(names.MOCAP_MARKERS)]) == len(got[topic(names.MOCAP_MARKERS)])
    replay = analyse(again, tmp_path / 'analysis-replayed')
    assert replay == original  # the replayed stream carries every frame, stamp and sample
    assert len(replay) == len(live)
    # A jump in which the live mocap node itself missed frames (gap_frames > 0, CPU load) is
    # analysed from fewer frames live than from the bag; every other jump must agree exactly.
    compared = 0
    for row, msg in zip(replay, live, strict=True):
        if msg.gap_frames == 0:
            compared += 1
            for field in METRIC_FIELDS:
                column = next(c for c in row if c.startswith(field + '_'))
                assert float(row[column]) == pytest.approx(getattr(msg, field), abs=1e-6), field
            # Start (pulse onset) to apex; the settle window, which a loaded live node may
            # close a frame or two late, is not part of it. The onset is one telemetry sample:
            # the live node may have lost the one the recorder kept, so one period (200 Hz).
            assert float(row['duration_s']) == pytest.approx(msg.duration, abs=TELEMETRY + 1e-6)
    assert compared >= 1


def analyse(bag: pathlib.Path, out: pathlib.Path) -> list[dict[str, str]]:
    """Run ``analyze`` on ``bag``; return its jumps.csv rows."""
    result = tool('trident_mocap', 'analyze', str(bag), '--no-plots', '--out', str(out))
    assert result.returncode == 0, result.stderr
    with (out / 'jumps.csv').open() as f:
        return list(csv.DictReader(f))


def test_emulator_bringup_steers_to_the_goal_over_a_pty_through_the_driver(
        processes, tmp_path):
    link = tmp_path / 'teensy'
    link.symlink_to(tmp_path / 'gone')  # left behind by a killed emulator
    proc = start_bringup(processes, tmp_path, '--backend', 'emulator', '--port', str(link))
    assert link.is_symlink() and pathlib.Path(link.resolve()).name.isdigit()  # /dev/pts/N
    got = steer_and_check_the_bag(processes, tmp_path, proc, sim=False)

    # the pulses went over the pty: the driver reported each one done, from firmware telemetry
    done = {m.id for m in got[topic(names.PULSE_STATUS)] if m.state == 4}  # PulseStatus.DONE
    sent = {m.id for m in got[topic(names.GAIT_PULSE)]}
    assert len(sent) >= 2 and done == sent, (tmp_path / 'logs' / 'gait_node.log').read_text()
    gamma1 = [m.position[0] for m in got[topic(names.JOINT_STATES)]]
    assert max(abs(g) for g in gamma1) > 0.5  # the joints really moved
    # ... and never near the firmware's joint trip (limit + margin): the stops hold them
    robot = default_robot()
    worst = max(abs(g) for m in got[topic(names.JOINT_STATES)] for g in m.position)
    assert worst < robot.joint_limit + 0.5 * robot.joint_trip_margin, math.degrees(worst)
    assert [m.name for m in got[topic(names.JOINT_STATES)][:1]] == [list(names.JOINT_NAMES)]
    assert len(got[topic(names.JUMP_METRICS)]) >= 2  # the mocap node saw the emulated jumps
    assert not link.is_symlink()  # the emulator removed its pty link on the way out
