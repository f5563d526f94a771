from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st
import pytest
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState

from trident_common import cdr
from trident_msgs.msg import MotorState

finite = st.floats(allow_nan=False, allow_infinity=False)
pair = st.tuples(finite, finite)


@settings(max_examples=50, deadline=None)
@given(st.integers(0, 2**31 - 1), st.integers(0, 999_999_999), pair, pair, pair)
def test_joint_state_bytes_deserialise_to_the_same_message(sec, nanosec, pos, vel, eff):
    raw = cdr.joint_state(sec, nanosec, ('joint1', 'joint2'), pos, vel, eff)
    msg = deserialize_message(raw, JointState)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (sec, nanosec)
    assert msg.header.frame_id == ''
    assert list(msg.name) == ['joint1', 'joint2']
    assert (tuple(msg.position), tuple(msg.velocity), tuple(msg.effort)) == (pos, vel, eff)


def test_joint_state_with_other_names_and_lengths():
    raw = cdr.joint_state(1, 2, ('a', 'joint_long_name', 'c'), (1.0, 2.0, 3.0), (), (4.0,))
    msg = deserialize_message(raw, JointState)
    assert list(msg.name) == ['a', 'joint_long_name', 'c']
    assert list(msg.position) == [1.0, 2.0, 3.0] and list(msg.velocity) == []
    assert list(msg.effort) == [4.0]


@settings(max_examples=50, deadline=None)
@given(pair, pair, pair, finite, st.booleans(), st.booleans())
def test_motor_state_bytes_deserialise_to_the_same_message(cur, duty, tau, bus, en, stop):
    msg = deserialize_message(cdr.motor_state(7, 8, cur, duty, tau, bus, en, stop), MotorState)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (7, 8)
    assert (tuple(msg.current), tuple(msg.duty), tuple(msg.torque)) == (cur, duty, tau)
    assert (msg.bus_voltage, msg.enabled, msg.estop) == (bus, en, stop)


@settings(max_examples=50, deadline=None)
@given(st.integers(0, 2**31 - 1), st.integers(0, 999_999_999), pair, pair, pair)
def test_cached_joint_state_encoder_gives_the_same_bytes(sec, nanosec, pos, vel, eff):
    encoder = cdr.JointStateEncoder(('joint1', 'joint2'))
    assert encoder.encode(sec, nanosec, pos, vel, eff) == \
        cdr.joint_state(sec, nanosec, ('joint1', 'joint2'), pos, vel, eff)


def test_cached_encoder_refuses_other_joint_counts():
    with pytest.raises(ValueError, match='for 2 joints, got 3'):
        cdr.JointStateEncoder(('a', 'b', 'c'))


@settings(max_examples=50, deadline=None)
@given(st.integers(0, 2**31 - 1), st.integers(0, 999_999_999), pair, pair, pair, finite,
       st.booleans(), st.booleans())
def test_cached_motor_state_encoder_deserialises_to_the_same_message(sec, nanosec, cur, duty,
                                                                     tau, bus, en, stop):
    raw = cdr.MotorStateEncoder().encode(sec, nanosec, cur, duty, tau, bus, en, stop)
    assert raw == cdr.motor_state(sec, nanosec, cur, duty, tau, bus, en, stop)
    msg = deserialize_message(raw, MotorState)  # rclpy's own reading, not the writer's
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (sec, nanosec)
    assert (tuple(msg.current), tuple(msg.duty), tuple(msg.torque)) == (cur, duty, tau)
    assert (msg.bus_voltage, msg.enabled, msg.estop) == (bus, en, stop)
