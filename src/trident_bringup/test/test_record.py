"""The recorder over DDS: bags read back by the independent mcap + mcap-ros2-support reader."""
from __future__ import annotations

import json
import pathlib
import re
import signal
import struct
import subprocess
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from mcap.exceptions import McapError
from mcap_ros2.reader import read_ros2_messages
import pytest
from sensor_msgs.msg import JointState
import yaml

from trident_bringup.recording import TopicFilter
from trident_common import names
from trident_common_ros import qos
from trident_msgs.msg import GaitPulse

ROOT = pathlib.Path(__file__).resolve().parents[3]
pytestmark = pytest.mark.filterwarnings('ignore::DeprecationWarning:mcap_ros2.*')


def joint_state(i: int) -> JointState:
    msg = JointState()
    msg.header.stamp.sec = i
    msg.name = list(names.JOINT_NAMES)
    msg.position = [0.001 * i, -0.002 * i]
    msg.velocity = [0.1, float(i)]
    msg.effort = [0.01, -0.01]
    return msg


def gait_pulse(i: int) -> GaitPulse:
    return GaitPulse(id=i, gamma_max=0.5, omega_c=10.0 + i, omega_e=8.0, rest_time=0.1)


def read_bag(bag: pathlib.Path) -> dict[str, list]:
    """All messages of every MCAP file of ``bag``, by topic, with the independent reader."""
    out: dict[str, list] = {}
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    for rel in meta['relative_file_paths']:
        for m in read_ros2_messages(str(bag / rel)):
            out.setdefault(m.channel.topic, []).append(m.ros_msg)
    return out


def wait_matched(spin, executor, pubs, timeout=15.0) -> None:
    assert spin(executor, lambda: all(p.get_subscription_count() > 0 for p in pubs), timeout), \
        'the recorder never subscribed'


def record_joint_states(processes, make_node, executor, spin, bag, *args):
    """Start the recorder on /joint_states and a matched publisher."""
    rec = processes.start('trident_bringup', 'record', '-o', str(bag), *args, names.JOINT_STATES)
    node = make_node('talker')
    executor.add_node(node)
    pub = node.create_publisher(JointState, names.JOINT_STATES, qos.TELEMETRY)
    wait_matched(spin, executor, [pub])
    return rec, pub


def wait_written(processes, rec, count: int, timeout: float = 60.0) -> None:
    """Wait until the recorder reports ``count`` messages written, in closed chunks.

    The recorder prints ``written N messages`` when its input pauses (see record.py).
    """
    pattern = re.compile(r'^written (\d+) messages$', re.M)
    deadline = time.monotonic() + timeout
    while True:
        seen = [int(n) for n in pattern.findall(processes.output(rec))]
        if seen and max(seen) >= count:
            return
        assert rec.poll() is None, processes.output(rec)
        assert time.monotonic() < deadline, (
            f'recorder wrote {max(seen, default=0)} of {count} messages within {timeout} s')
        time.sleep(0.02)  # polling a log file: nothing to block on


def publish_paced(pub, stamps) -> None:
    """Publish at about 5 kHz so the publisher's KEEP_LAST history never wraps.

    The pauses are load shaping, not synchronisation: completion is awaited by wait_written.
    """
    for i in stamps:
        pub.publish(joint_state(i))
        if i % 50 == 0:
            time.sleep(0.01)


def test_topic_filter_takes_trident_default_set_and_skips_hidden_topics():
    default = TopicFilter()
    assert default.matches('/trident/gait_pulse')
    assert default.matches('/joint_states') and default.matches('/diagnostics')
    assert not default.matches('/rosout')
    assert not default.matches('/trident/steer/_action/feedback')
    assert TopicFilter(all_topics=True).matches('/rosout')
    assert TopicFilter(('/trident/*',)).matches('/trident/x')
    assert not TopicFilter(('/trident/*',)).matches('/joint_states')


def test_type_hash_of_installed_msg_matches_rosidl():
    from trident_bringup.bagtypes import make_typestore, message_definition
    share = ROOT / 'install/trident_msgs/share/trident_msgs/msg/JumpMetrics.json'
    expected = json.loads(share.read_text())['type_hashes'][0]['hash_string']
    msgdef, rihs01 = message_definition(make_typestore(), 'trident_msgs/msg/JumpMetrics')
    assert rihs01 == expected
    assert 'float64 apex_rise' in msgdef and 'MSG: std_msgs/Header' in msgdef


def test_recorder_writes_every_message_as_published(make_node, executor, spin, processes,
                                                    tmp_path):
    bag = tmp_path / 'bag'
    rec = processes.start('trident_bringup', 'record', '-o', str(bag))
    node = make_node('talker')
    executor.add_node(node)
    pub_js = node.create_publisher(JointState, names.JOINT_STATES, qos.TELEMETRY)
    pub_gp = node.create_publisher(GaitPulse, names.GAIT_PULSE, qos.COMMAND)
    pub_diag = node.create_publisher(DiagnosticArray, names.DIAGNOSTICS, qos.DIAGNOSTICS)
    pub_other = node.create_publisher(JointState, '/not_recorded', qos.TELEMETRY)
    wait_matched(spin, executor, [pub_js, pub_gp, pub_diag])
    for i in range(300):
        pub_js.publish(joint_state(i))
        pub_other.publish(joint_state(i))
        if i % 10 == 0:
            pub_gp.publish(gait_pulse(i))
        if i % 100 == 0:
            diag = DiagnosticArray()
            diag.status = [DiagnosticStatus(level=DiagnosticStatus.WARN, name='sim',
                                            message=str(i))]
            pub_diag.publish(diag)
        if i % 50 == 0:
            executor.spin_once(timeout_sec=0.001)
    wait_written(processes, rec, 300 + 30 + 3)
    assert processes.stop(rec) == 0, processes.output(rec)

    got = read_bag(bag)
    assert set(got) == {names.JOINT_STATES, names.GAIT_PULSE, names.DIAGNOSTICS}
    js = got[names.JOINT_STATES]
    assert [(m.header.stamp.sec, list(m.position), list(m.velocity)) for m in js] == [
        (i, [0.001 * i, -0.002 * i], [0.1, float(i)]) for i in range(300)]
    assert [m.name for m in got[names.JOINT_STATES]] == [list(names.JOINT_NAMES)] * 300
    assert [(m.id, m.omega_c) for m in got[names.GAIT_PULSE]] == [
        (i, 10.0 + i) for i in range(0, 300, 10)]
    assert [m.status[0].message for m in got[names.DIAGNOSTICS]] == ['0', '100', '200']

    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['version'] == 9 and meta['storage_identifier'] == 'mcap'
    assert meta['message_count'] == 300 + 30 + 3
    topics = {t['topic_metadata']['name']: t for t in meta['topics_with_message_count']}
    offered = topics[names.GAIT_PULSE]['topic_metadata']['offered_qos_profiles']
    assert offered[0]['reliability'] == 'reliable' and offered[0]['durability'] == 'volatile'
    assert topics[names.JOINT_STATES]['message_count'] == 300
    assert topics[names.GAIT_PULSE]['topic_metadata']['type'] == 'trident_msgs/msg/GaitPulse'


def test_recorder_splits_by_size_into_readable_files(make_node, executor, spin, processes,
                                                     tmp_path):
    bag = tmp_path / 'split'
    rec, pub = record_joint_states(processes, make_node, executor, spin, bag, '-b', '100000')
    publish_paced(pub, range(3000))
    wait_written(processes, rec, 3000)
    assert processes.stop(rec) == 0, processes.output(rec)
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    files = meta['relative_file_paths']
    assert len(files) >= 3
    assert files == [f'split_{k}.mcap' for k in range(len(files))]
    assert all((bag / f).stat().st_size < 200_000 for f in files)
    assert [f['message_count'] for f in meta['files']] == [
        sum(1 for _ in read_ros2_messages(str(bag / f))) for f in files]
    got = read_bag(bag)[names.JOINT_STATES]
    assert [m.header.stamp.sec for m in got] == list(range(3000))


@pytest.mark.timing
def test_kill9_recorder_then_recover_keeps_every_flushed_message(make_node, executor, spin,
                                                                 processes, tmp_path):
    bag = tmp_path / 'crash'
    rec, pub = record_joint_states(processes, make_node, executor, spin, bag)
    publish_paced(pub, range(1000))
    wait_written(processes, rec, 1000)  # reported once they are all in closed chunks
    # Timing-bound on purpose: a kill -9 loses the open chunk, and what a chunk holds is set by
    # the recorder's 0.5 s chunk period, so "at most one period lost" needs a paced stream.
    for i in range(1000, 1300):  # steady 200 Hz: a chunk is closed every 0.5 s
        pub.publish(joint_state(i))
        time.sleep(0.005)
    for i in range(1300, 1500):  # a burst in the open chunk, then the crash
        pub.publish(joint_state(i))
    rec.send_signal(signal.SIGKILL)
    rec.wait()
    assert not (bag / 'metadata.yaml').exists()
    with pytest.raises((McapError, struct.error)):
        list(read_ros2_messages(str(bag / 'crash_0.mcap')))

    out = subprocess.run([sys.executable, str(ROOT / 'install/trident_bringup/lib/trident_bringup'
                                              '/record'), '--recover', str(bag)],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert 'truncated: crash_0.mcap' in out.stdout
    got = read_bag(bag)[names.JOINT_STATES]
    stamps = [m.header.stamp.sec for m in got]
    assert len(stamps) >= 1300 - 0.5 * 200 - 20  # at most one chunk period lost
    assert stamps == list(range(len(stamps)))  # an exact prefix of what was published
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['message_count'] == len(stamps) and meta['version'] == 9


def test_recorder_keeps_latched_events_published_before_it_started(make_node, executor, spin,
                                                                   processes, tmp_path):
    from trident_msgs.msg import JumpMetrics
    node = make_node('talker')
    executor.add_node(node)
    pub = node.create_publisher(JumpMetrics, names.JUMP_METRICS, qos.EVENTS)
    for i in range(3):
        pub.publish(JumpMetrics(jump_index=i, apex_rise=0.01 * i))
    bag = tmp_path / 'late'
    rec = processes.start('trident_bringup', 'record', '-o', str(bag), names.JUMP_METRICS)
    wait_matched(spin, executor, [pub])
    wait_written(processes, rec, 3)  # the late-joining reader got the three latched events
    assert processes.stop(rec) == 0, processes.output(rec)
    got = read_bag(bag)[names.JUMP_METRICS]
    assert [m.jump_index for m in got] == [0, 1, 2]
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    offered = meta['topics_with_message_count'][0]['topic_metadata']['offered_qos_profiles']
    assert offered[0]['durability'] == 'transient_local'


@pytest.mark.integration  # runs the installed executable as a process
def test_record_and_replay_name_bad_input_and_exit_nonzero(tmp_path):
    bindir = ROOT / 'install/trident_bringup/lib/trident_bringup'
    (tmp_path / 'exists').mkdir()
    out = subprocess.run([sys.executable, str(bindir / 'record'), '-o', str(tmp_path / 'exists')],
                         capture_output=True, text=True, timeout=30)
    assert out.returncode == 1 and 'exists already' in out.stderr
    out = subprocess.run([sys.executable, str(bindir / 'record'), '--recover',
                          str(tmp_path / 'exists')], capture_output=True, text=True, timeout=30)
    assert out.returncode == 1 and 'no .mcap file to recover' in out.stderr
    out = subprocess.run([sys.executable, str(bindir / 'replay'), str(tmp_path / 'nope')],
                         capture_output=True, text=True, timeout=30)
    assert out.returncode == 1 and 'cannot open bag' in out.stderr
