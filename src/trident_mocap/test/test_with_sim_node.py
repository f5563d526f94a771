"""mocap_node and the real trident_sim sim_node as child processes, over DDS.

The sim runs at half real time (stamped with sim time, /clock published) so that the test's
Python subscriber keeps up with 200 Hz telemetry on a loaded 2-core machine.

The live /trident/jump_metrics must match (a) the model's own per-jump summary and (b) the
offline analysis of the very MarkerSet and telemetry messages the test recorded, which is what
analysing a bag of the run gives.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from rclpy.executors import SingleThreadedExecutor
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool

from trident_common import names
from trident_common.pulse import Pulse
from trident_common_ros import qos
from trident_common_ros.services import call_idempotent
from trident_mocap.analysis import analyze, capture_from_markers
from trident_mocap.markers import MarkerConfig
from trident_mocap.metrics import MetricsParams, Telemetry
from trident_mocap.samples import (
    joint_sample,
    marker_sample,
    motor_sample,
    stack_markers,
    stamp_seconds,
)
from trident_msgs.msg import GaitPulse, JumpMetrics, MarkerSet, MotorState, PulseStatus
from trident_sim import model as sim_model
from trident_sim import params as sim_params

DEG = math.radians
PULSES = [Pulse(DEG(90), DEG(1000) * (1 if k % 2 else -1), DEG(900), 0.1, id=k + 1)
          for k in range(4)]


def test_live_metrics_from_sim_node_match_the_model_and_the_offline_analysis(
        processes, make_node, rclpy_context) -> None:
    sim = processes.start('trident_sim', 'sim_node', '--ros-args', '-p', 'slip:=0.005',
                          '-p', 'marker_noise:=0.0001', '-p', 'marker_occlusion_rate:=0.01',
                          '-p', 'random_seed:=3', '-p', 'real_time_factor:=0.5')
    mocap = processes.start('trident_mocap', 'mocap_node')
    node = make_node('mocap_sim_test')
    ex = SingleThreadedExecutor(context=rclpy_context)
    ex.add_node(node)
    got = {'jumps': [], 'markers': [], 'joints': [], 'motors': [], 'status': []}
    node.create_subscription(JumpMetrics, names.JUMP_METRICS, got['jumps'].append, qos.EVENTS)
    node.create_subscription(MarkerSet, names.MOCAP_MARKERS, got['markers'].append,
                             qos.TELEMETRY)
    node.create_subscription(JointState, names.JOINT_STATES, got['joints'].append,
                             qos.TELEMETRY)
    node.create_subscription(MotorState, names.MOTOR_STATE, got['motors'].append,
                             qos.TELEMETRY)
    node.create_subscription(PulseStatus, names.PULSE_STATUS, got['status'].append,
                             qos.COMMAND)
    pub = node.create_publisher(GaitPulse, names.GAIT_PULSE, qos.COMMAND)
    enable = node.create_client(SetBool, names.ENABLE)

    def spin_until(pred, timeout):
        import time
        end = time.monotonic() + timeout
        while time.monotonic() < end and not pred():
            ex.spin_once(timeout_sec=0.02)
        return pred()

    try:
        assert enable.wait_for_service(timeout_sec=20.0), processes.output(sim)
        assert spin_until(lambda: len(got['markers']) > 20 and pub.get_subscription_count()
                          > 0, 20.0), processes.output(sim)
        reply = call_idempotent(enable, SetBool.Request(data=True), spin_until, 10.0)
        assert reply is not None and reply.success
        for p in PULSES:
            pub.publish(GaitPulse(id=p.id, gamma_max=p.gamma_max, omega_c=p.omega_c,
                                  omega_e=p.omega_e, rest_time=p.rest_time))
        def done():
            return sum(s.state == PulseStatus.DONE for s in got['status']) == len(PULSES)

        assert spin_until(done, 30.0), [(s.id, s.state, s.reason) for s in got['status']]
        # The last jump is reported once its settle window (0.3 s) and the gap margin passed.
        assert spin_until(lambda: len(got['jumps']) >= len(PULSES), 10.0), (
            processes.output(mocap))
        # Offline analysis below needs what the node had when it reported the last jump: its
        # settle window and gap margin (0.43 s after the apex), in the test's own recording.
        last = got['jumps'][len(PULSES) - 1]
        end = last.start_time + last.duration + 0.5
        assert spin_until(lambda: min(stamp_seconds(got[k][-1].header.stamp)
                                      for k in ('markers', 'joints', 'motors')) >= end, 10.0)
    finally:
        ex.remove_node(node)
        ex.shutdown()

    live = got['jumps'][:len(PULSES)]
    reference = sim_model.simulate_climb(sim_params.load_params(), PULSES, slip=0.005).jumps
    for msg, ref in zip(live, reference, strict=True):
        assert msg.valid
        # The joint stops' ~6 ms contacts are resolved at the plant's 1 kHz step, the model's
        # integrator steps through them: the apex (90 mm here) differs by up to about 1 mm.
        assert msg.apex_rise == pytest.approx(ref.apex_dy, abs=2e-3)
        assert msg.net_rise == pytest.approx(ref.net_dy, abs=1e-3)
        assert msg.lateral_displacement == pytest.approx(ref.apex_dx, abs=1e-3)
        # The node runs a 1 kHz zero-order-hold PD sampled at 200 Hz, the model integrates
        # the continuous loop exactly: their motor work differs by up to ~12 % on this pulse.
        assert msg.efficiency == pytest.approx(ref.efficiency, rel=0.2)
        expected = JumpMetrics.DIRECTION_RIGHT if ref.apex_dx > 0 else JumpMetrics.DIRECTION_LEFT
        assert msg.direction == expected

    # Work checked independently: the recorded joint power from the COMPRESSING status stamp
    # (the true pulse start) to the apex.
    js = [joint_sample(m, names.JOINT_NAMES) for m in got['joints']]
    t_js = np.array([j[0] for j in js])
    assert np.diff(t_js).max() < 0.0051  # the test's own recording is complete (200 Hz)
    power = np.array([j[3] for j in js]) * np.array([j[2] for j in js])
    starts = [stamp_seconds(s.header.stamp) for s in got['status']
              if s.state == PulseStatus.COMPRESSING]
    for msg, t0 in zip(live, starts, strict=True):
        sel = (t_js >= t0) & (t_js <= msg.start_time + msg.duration)
        assert msg.motor_work == pytest.approx(np.trapezoid(power[sel].sum(axis=1), t_js[sel]),
                                               rel=0.05)
        assert msg.start_time == pytest.approx(t0, abs=0.006)

    # Offline analysis of the recorded messages, as `analyze` would do on a bag of this run.
    frames, stamps, pos, labels = stack_markers([marker_sample(m) for m in got['markers']])
    ms = [motor_sample(m) for m in got['motors']]
    tel = Telemetry.from_streams(np.array([j[0] for j in js]), np.array([j[1] for j in js]),
                                 np.array([j[2] for j in js]), torque=np.array([j[3] for j in js]),
                                 current_t=np.array([m[0] for m in ms]),
                                 current=np.array([m[1] for m in ms]))
    offline = analyze(capture_from_markers(frames, stamps, pos, labels, MarkerConfig(),
                                           telemetry=tel), MetricsParams()).jumps
    assert len(offline) >= len(PULSES)
    # Same code, same messages; the marker layout is learned from the first frames each saw
    # (the node started before the test's recording), hence micrometres, not zero.
    for msg, jump in zip(live, offline, strict=False):
        for field in ('apex_rise', 'net_rise', 'lateral_displacement', 'slip'):
            assert getattr(msg, field) == pytest.approx(getattr(jump, field), abs=2e-5), field
        for field in ('motor_work', 'efficiency', 'duration', 'flight_duration'):
            assert getattr(msg, field) == pytest.approx(getattr(jump, field), rel=1e-3), field
        assert msg.gap_frames == jump.gap_frames
    assert processes.stop(mocap) == 0  # Ctrl-C: clean exit
