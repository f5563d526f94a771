"""sim_node over DDS: the backend contract, markers, /clock, and error reporting."""
from __future__ import annotations

import math
import os
import pathlib
import time

import numpy as np
import pytest

from trident_common import names
from trident_common.frames import wall_to_world
from trident_common_ros import qos
from trident_common_ros.services import call_idempotent
from trident_sim.markers import marker_positions_wall

DEG = math.pi / 180
# Pulse ids unlikely to be used by another test run that might share a DDS domain by chance.
ID0 = 7_000_000 + (os.getpid() % 100_000) * 10


@pytest.fixture
def client(make_node, executor):
    from diagnostic_msgs.msg import DiagnosticArray
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from std_srvs.srv import SetBool, Trigger

    from trident_msgs.msg import GaitPulse, MarkerSet, MotorState, PulseStatus

    node = make_node('sim_test_client')
    executor.add_node(node)
    node.status, node.joints, node.motors, node.markers = [], [], [], []
    node.diags, node.clock = [], []
    node.create_subscription(PulseStatus, names.PULSE_STATUS, node.status.append, qos.COMMAND)
    node.create_subscription(JointState, names.JOINT_STATES, node.joints.append, qos.TELEMETRY)
    node.create_subscription(MotorState, names.MOTOR_STATE, node.motors.append, qos.TELEMETRY)
    node.create_subscription(MarkerSet, names.MOCAP_MARKERS, node.markers.append, qos.TELEMETRY)
    node.create_subscription(DiagnosticArray, names.DIAGNOSTICS, node.diags.append,
                             qos.DIAGNOSTICS)
    node.create_subscription(Clock, names.CLOCK, node.clock.append, qos.CLOCK)
    node.pulse_pub = node.create_publisher(GaitPulse, names.GAIT_PULSE, qos.COMMAND)
    node.enable = node.create_client(SetBool, names.ENABLE)
    node.estop = node.create_client(Trigger, names.ESTOP)
    return node


def send(client, gamma_max, omega_c, omega_e=900 * DEG, rest=0.05, pid=0):
    from trident_msgs.msg import GaitPulse

    client.pulse_pub.publish(GaitPulse(id=ID0 + pid, gamma_max=gamma_max, omega_c=omega_c,
                                       omega_e=omega_e, rest_time=rest))


def call(executor, spin, cli, request):
    """Call an idempotent service (enable, estop, parameters), again if its reply is lost."""
    reply = call_idempotent(cli, request, lambda done, t: spin(executor, done, t), 5.0)
    assert reply is not None
    return reply


def connect(processes, client, executor, spin, *params):
    args = ['--ros-args'] + [x for p in params for x in ('-p', p)]
    proc = processes.start('trident_sim', 'sim_node', *args)
    ok = spin(executor, lambda: client.enable.service_is_ready() and client.joints
              and client.motors and client.pulse_pub.get_subscription_count() > 0, 20.0)
    assert ok, processes.output(proc)
    return proc


def states(client, pid):
    return [(s.state, s.reason) for s in client.status if s.id == ID0 + pid]


def test_disabled_rejects_then_enabled_pulses_run_in_order_and_robot_climbs(
        processes, client, executor, spin):
    from std_srvs.srv import SetBool

    from trident_msgs.msg import PulseStatus as S

    connect(processes, client, executor, spin, 'real_time_factor:=4.0')
    assert client.motors and not client.motors[-1].enabled  # motors start disabled
    send(client, 90 * DEG, 1000 * DEG, pid=1)
    assert spin(executor, lambda: states(client, 1), 5.0)
    assert states(client, 1) == [(S.REJECTED, 'motors disabled: call /trident/enable')]
    assert call(executor, spin, client.enable, SetBool.Request(data=True)).success
    for pid, sign in ((2, 1), (3, -1)):
        send(client, 90 * DEG, sign * 1000 * DEG, pid=pid)
    assert spin(executor, lambda: (S.DONE, '') in states(client, 3), 20.0), client.status
    for pid in (2, 3):
        assert [s for s, _ in states(client, pid)] == [S.QUEUED, S.COMPRESSING, S.EXTENDING,
                                                       S.RESTING, S.DONE], client.status
    done2 = [s for s in client.status if s.id == ID0 + 2 and s.state == S.DONE][0]
    start3 = [s for s in client.status if s.id == ID0 + 3 and s.state == S.COMPRESSING][0]
    assert (start3.header.stamp.sec, start3.header.stamp.nanosec) >= (
        done2.header.stamp.sec, done2.header.stamp.nanosec)  # one after another
    js = client.joints[-1]
    assert list(js.name) == ['joint1', 'joint2'] and js.header.frame_id == ''
    assert len(js.position) == len(js.velocity) == len(js.effort) == 2
    assert client.motors[-1].enabled and client.motors[-1].bus_voltage == pytest.approx(11.0)
    # The head climbed: the markers' centroid moved up the wall. Markers arrive with latency,
    # so wait for one captured after the last pulse was done.
    done3 = [s for s in client.status if s.id == ID0 + 3 and s.state == S.DONE][0]

    def stamp(m):
        return (m.header.stamp.sec, m.header.stamp.nanosec)

    assert spin(executor, lambda: stamp(client.markers[-1]) >= stamp(done3), 10.0)
    first = np.array([[p.x, p.y, p.z] for p in client.markers[0].positions]).mean(axis=0)
    last = np.array([[p.x, p.y, p.z] for p in client.markers[-1].positions]).mean(axis=0)
    rise = (last - first) @ np.array([0.0, math.sin(20 * DEG), math.cos(20 * DEG)])
    assert rise > 0.08, (first, last)  # two vertical pulses, ~7 cm each before 5 mm slip

    def stop_contacts(d):
        values = {kv.key: kv.value for kv in d.status[0].values}
        return int(values.get('joint_stop_contacts', 0)), values

    # The vertical pulses drive joint 2 into its stop in flight; /diagnostics reports it.
    assert spin(executor, lambda: client.diags and stop_contacts(client.diags[-1])[0] >= 2,
                5.0), [stop_contacts(d)[1] for d in client.diags[-1:]]
    values = stop_contacts(client.diags[-1])[1]
    assert values['joint_stop'] == 'spring_damper'
    assert 0.0 < float(values['joint_stop_max_penetration_rad']) < 2 * DEG


def test_estop_aborts_queue_latches_and_enable_clears_it(processes, client, executor, spin):
    from std_srvs.srv import SetBool, Trigger

    from trident_msgs.msg import PulseStatus as S

    connect(processes, client, executor, spin)
    call(executor, spin, client.enable, SetBool.Request(data=True))
    for pid in (1, 2, 3):  # slow pulses: the first is still running at the estop
        send(client, 90 * DEG, 100 * DEG, rest=0.5, pid=pid)
    assert spin(executor, lambda: (S.COMPRESSING, '') in states(client, 1), 5.0)
    # all three received first: a topic and a service are not ordered with each other (a
    # CI run's pulse 3 reached the sim after the estop and was rejected, not aborted)
    assert spin(executor, lambda: all(S.QUEUED in (st for st, _ in states(client, p))
                                      for p in (2, 3)), 5.0), client.status
    assert call(executor, spin, client.estop, Trigger.Request()).success
    assert spin(executor, lambda: all((S.ABORTED, 'estop') in states(client, p)
                                      for p in (1, 2, 3)), 5.0), client.status
    assert spin(executor, lambda: client.motors[-1].estop and not client.motors[-1].enabled,
                5.0)
    send(client, 50 * DEG, 2000 * DEG, pid=4)
    assert spin(executor, lambda: states(client, 4), 5.0)
    assert states(client, 4) == [(S.REJECTED, 'estop latched: call /trident/enable')]
    call(executor, spin, client.enable, SetBool.Request(data=True))
    send(client, 50 * DEG, 2000 * DEG, pid=5)
    assert spin(executor, lambda: (S.COMPRESSING, '') in states(client, 5), 5.0)


def test_out_of_range_and_nan_pulses_are_rejected_naming_the_field(
        processes, client, executor, spin):
    from std_srvs.srv import SetBool

    from trident_msgs.msg import PulseStatus as S

    connect(processes, client, executor, spin)
    call(executor, spin, client.enable, SetBool.Request(data=True))
    send(client, 100 * DEG, 1000 * DEG, pid=1)
    send(client, math.nan, 1000 * DEG, pid=2)
    send(client, 50 * DEG, 1000 * DEG, omega_e=0.0, pid=3)
    assert spin(executor, lambda: all(states(client, p) for p in (1, 2, 3)), 5.0)
    (s1, r1), = states(client, 1)
    (s2, r2), = states(client, 2)
    (s3, r3), = states(client, 3)
    assert s1 == s2 == s3 == S.REJECTED
    assert 'gamma_max' in r1 and 'joint limit' in r1
    assert 'gamma_max is nan' in r2 and 'omega_e' in r3


def test_fast_mode_publishes_clock_and_sim_stamps_markers_in_world_frame(
        processes, client, executor, spin, make_node):
    connect(processes, client, executor, spin, 'real_time_factor:=0.0',
            'start_head:=[0.1, 0.2]', 'wall_origin:=[1.0, 2.0, 0.5]')
    def sim_time():
        c = client.clock[-1].clock
        return c.sec + 1e-9 * c.nanosec

    assert spin(executor, lambda: len(client.markers) >= 30 and client.clock, 10.0)
    t0, sim0 = time.monotonic(), sim_time()
    assert spin(executor, lambda: sim_time() > sim0 + 3.0, 20.0)
    wall = time.monotonic() - t0
    clock = [c.clock.sec + 1e-9 * c.clock.nanosec for c in client.clock]
    assert np.all(np.diff(clock) > 0)
    assert sim_time() - sim0 > 1.2 * wall  # unthrottled (~25x here when the machine is idle)
    # A use_sim_time node follows the simulated clock.
    from rclpy.parameter import Parameter

    follower = make_node('sim_time_follower',
                         parameter_overrides=[Parameter('use_sim_time', value=True)])
    executor.add_node(follower)
    assert spin(executor, lambda: follower.get_clock().now().nanoseconds > sim0 * 1e9, 10.0)
    assert follower.get_clock().now().nanoseconds < time.time() * 1e9 - 1e15  # not wall time
    m = client.markers[0]
    assert list(m.names) == list(names.HEAD_MARKERS) and m.header.frame_id == names.FRAME_WORLD
    ref = wall_to_world(marker_positions_wall(np.array([0.1, 0.2]), -math.pi / 2),
                        origin=np.array([1.0, 2.0, 0.5]))
    got = np.array([[p.x, p.y, p.z] for p in m.positions])
    assert got == pytest.approx(ref, abs=1e-9)
    # Frames count Vicon frames at 100 Hz of simulated time. (A subscriber that cannot keep up
    # with the unthrottled sim loses some to its KEEP_LAST history; numbers tell which.)
    frames = np.array([x.frame_number for x in client.markers])
    stamps = np.array([x.header.stamp.sec + 1e-9 * x.header.stamp.nanosec
                       for x in client.markers])
    assert np.all(np.diff(frames) > 0)
    assert np.diff(stamps) == pytest.approx(0.01 * np.diff(frames), abs=1e-6)


def test_parameter_validation_rejects_bad_values_and_applies_good_ones(
        processes, client, executor, spin):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters

    connect(processes, client, executor, spin, 'publish_clock:=true')  # sim-time stamps
    cli = client.create_client(SetParameters, '/sim_node/set_parameters')
    assert spin(executor, cli.service_is_ready, 5.0)

    def set_double(name, value):
        req = SetParameters.Request(parameters=[Parameter(name=name, value=ParameterValue(
            type=ParameterType.PARAMETER_DOUBLE, double_value=value))])
        return call(executor, spin, cli, req).results[0]

    bad = set_double('kp', math.nan)
    assert not bad.successful and 'kp' in bad.reason
    assert not set_double('marker_drop_rate', 2.0).successful
    assert set_double('telemetry_rate', 50.0).successful

    def steps() -> np.ndarray:
        # the last 20 stamps: samples at 200 Hz from before the change may still be arriving
        return np.diff([j.header.stamp.sec + 1e-9 * j.header.stamp.nanosec
                        for j in client.joints[-20:]])

    # 20 samples in a row 0.02 s of sim time apart: the rate changed to 50 Hz, by the stamps
    assert spin(executor, lambda: len(client.joints) >= 20 and np.allclose(steps(), 0.02,
                                                                           rtol=0, atol=1e-6),
                10.0), steps()


def test_simulation_error_is_reported_and_the_node_keeps_running(
        rclpy_context, client, executor, spin):
    from rclpy.parameter import Parameter
    from std_srvs.srv import SetBool

    from trident_msgs.msg import PulseStatus as S
    from trident_sim.plant import PlantState
    from trident_sim.sim_node import SimNode

    node = SimNode(context=rclpy_context,
                   parameter_overrides=[Parameter('real_time_factor', value=2.0)])
    executor.add_node(node)
    try:
        assert spin(executor, lambda: client.enable.service_is_ready() and client.joints, 10.0)
        call(executor, spin, client.enable, SetBool.Request(data=True))
        # long enough (2.3 s of sim time) to be still running when the test has seen it start
        send(client, 90 * DEG, 500 * DEG, rest=2.0, pid=1)
        assert spin(executor, lambda: (S.COMPRESSING, '') in states(client, 1), 5.0)
        s = node._backend.plant.state  # inject a non-physical state, as a blow-up would leave
        node._backend.plant.set_state(PlantState(theta=s.theta, head=s.head,
                                                 theta_dot=np.array([math.inf, 0.0, 0.0])))
        assert spin(executor, lambda: any(st == S.ABORTED and r.startswith('simulation error')
                                          for st, r in states(client, 1)), 5.0), client.status
        assert spin(executor, lambda: any(d.status[0].level == b'\x02' and 'simulation error'
                                          in d.status[0].message for d in client.diags), 5.0)
        assert not client.motors[-1].enabled
        n = len(client.joints)
        assert spin(executor, lambda: len(client.joints) > n + 10, 5.0)  # still publishing
        assert all(math.isfinite(v) for v in client.joints[-1].position)
        call(executor, spin, client.enable, SetBool.Request(data=True))
        send(client, 50 * DEG, 2000 * DEG, pid=2)
        assert spin(executor, lambda: (S.DONE, '') in states(client, 2), 10.0)
    finally:
        executor.remove_node(node)
        node.destroy_node()


def test_config_yaml_defaults_equal_the_declared_parameter_defaults(rclpy_context):
    import yaml

    from trident_common.robot import default_robot
    from trident_sim.sim_node import SimNode

    config = pathlib.Path(__file__).resolve().parents[1] / 'config' / 'sim_node.yaml'
    values = yaml.safe_load(config.read_text())['sim_node']['ros__parameters']
    robot = default_robot()
    from_robot_file = {'motor': robot.motor, 'kp': robot.kp, 'kd': robot.kd,
                       'wall_tilt': robot.wall.tilt, 'wall_yaw': robot.wall.yaw,
                       'wall_origin': list(robot.wall.origin)}
    node = SimNode(context=rclpy_context)
    try:
        declared = set(node._parameters) - {'use_sim_time', 'start_type_description_service'}
        assert declared == set(values) | set(from_robot_file)
        assert not set(values) & set(from_robot_file), 'robot constants repeated in the YAML'
        for name, value in from_robot_file.items():
            got = node.get_parameter(name).value
            assert (list(got) if isinstance(value, list) else got) == pytest.approx(value), name
        for name, value in values.items():
            got = node.get_parameter(name).value
            assert (list(got) if isinstance(value, list) else got) == pytest.approx(value), name
    finally:
        node.destroy_node()


@pytest.mark.parametrize('signal', [2, 15])
def test_ctrl_c_and_sigterm_stop_the_node_cleanly(processes, client, executor, spin, signal):
    from std_srvs.srv import SetBool

    proc = connect(processes, client, executor, spin)
    call(executor, spin, client.enable, SetBool.Request(data=True))
    assert spin(executor, lambda: client.motors[-1].enabled, 5.0)
    proc.send_signal(signal)
    assert proc.wait(10.0) == 0
    out = processes.output(proc)
    assert 'Traceback' not in out and 'shutdown: motors disabled' in out, out
    assert spin(executor, lambda: not client.motors[-1].enabled, 5.0)  # last word: disabled


def params_file(tmp_path, body):
    path = tmp_path / 'params.yaml'
    path.write_text('sim_node:\n  ros__parameters:\n' + body)
    return str(path)


def test_an_integer_for_a_double_in_the_yaml_is_accepted(processes, client, executor, spin,
                                                         tmp_path):
    from rcl_interfaces.srv import GetParameters

    path = params_file(tmp_path, '    marker_drop_rate: 0\n    kp: 2\n')
    proc = processes.start('trident_sim', 'sim_node', '--ros-args', '--params-file', path)
    get = client.create_client(GetParameters, '/sim_node/get_parameters')
    assert spin(executor, get.service_is_ready, 20.0), processes.output(proc)
    reply = call(executor, spin, get, GetParameters.Request(names=['marker_drop_rate', 'kp']))
    assert [(v.type, v.double_value) for v in reply.values] == [(3, 0.0), (3, 2.0)]  # DOUBLE


def test_a_robot_profile_replaces_the_start_up_slip_with_its_fitted_one(processes, client,
                                                                       executor, spin):
    # as the bringup starts it with robot:=paper_fit: its trident.yaml gives slip 5 mm
    from rcl_interfaces.srv import GetParameters

    from trident_sim.params import load_params

    proc = processes.start('trident_sim', 'sim_node', '--ros-args', '-p',
                           'params_file:=paper_fit', '-p', 'slip:=0.005')
    get = client.create_client(GetParameters, '/sim_node/get_parameters')
    assert spin(executor, get.service_is_ready, 20.0), processes.output(proc)
    reply = call(executor, spin, get, GetParameters.Request(names=['params_file', 'slip']))
    assert reply.values[0].string_value == 'paper_fit'
    assert reply.values[1].double_value == pytest.approx(load_params('paper_fit').slip)
    assert load_params('paper_fit').slip != pytest.approx(0.005)


def test_the_node_claims_its_namespace_latched_with_the_given_token(
        processes, client, executor, spin, make_node):
    from std_msgs.msg import String

    from trident_common.claim import BackendClaim

    proc = connect(processes, client, executor, spin, 'backend_token:=tok-1')
    late = make_node('late_claim_reader')  # subscribes after the claim went out: latched
    executor.add_node(late)
    claims: list[BackendClaim] = []
    late.create_subscription(String, names.BACKEND_CLAIM,
                             lambda m: claims.append(BackendClaim.from_json(m.data)),
                             qos.CLAIM_LISTENER)
    assert spin(executor, lambda: claims, 10.0)
    assert [(c.token, c.node, c.pid) for c in claims] == [('tok-1', '/sim_node', proc.pid)]


@pytest.mark.parametrize('body,match', [
    ("    backend_token: 'a b'\n", "parameter 'backend_token' of sim_node in {path}: backend "
     "token 'a b': use 1 to 64 letters, digits, _ or -"),
    ("    marker_drop_rate: 'often'\n", "parameter 'marker_drop_rate' of sim_node in {path}: "
     "expected double, got string 'often'"),
    ('    telemetry_rate: 5000.0\n', "parameter 'telemetry_rate' of sim_node in {path}: "
     '5000.0 outside [1.0, 1000.0]'),
    ("    params_file: '/nonexistent/overlay.yaml'\n", 'cannot read robot file '
     '/nonexistent/overlay.yaml: No such file or directory'),
])
def test_a_bad_start_up_value_exits_with_one_line(processes, tmp_path, body, match):
    path = params_file(tmp_path, body)
    proc = processes.start('trident_sim', 'sim_node', '--ros-args', '--params-file', path)
    assert proc.wait(20.0) == 2
    lines = processes.output(proc).strip().splitlines()
    assert lines == [f'sim_node: {match.format(path=path)}'], lines


def test_batches_carry_every_sample_and_the_backend_state_follows_enable_and_estop(
        processes, client, executor, spin):
    """docs/contract.md#batches: the same samples as /joint_states, and the latched state."""
    from std_srvs.srv import SetBool, Trigger

    from trident_msgs.msg import BackendState, TelemetryBatch

    batches, state = [], []
    client.create_subscription(TelemetryBatch, names.TELEMETRY_BATCH, batches.append, qos.BATCH)
    client.create_subscription(BackendState, names.BACKEND_STATE, state.append, qos.LATCHED)
    connect(processes, client, executor, spin, 'publish_clock:=true')
    assert spin(executor, lambda: len(batches) >= 6 and state, 10.0)
    assert not state[-1].enabled and not state[-1].estop and state[-1].ready

    def ns(stamp):
        return stamp.sec * 1_000_000_000 + stamp.nanosec

    joints = {ns(j.header.stamp): tuple(j.position) for j in client.joints}
    inside = [b for b in batches[1:-1] if min(joints) <= ns(b.stamps[0]) and
              ns(b.stamps[-1]) <= max(joints)]
    assert inside, (len(batches), len(joints))
    for b in inside:
        assert len(b.position) == len(b.velocity) == len(b.current) == 2 * len(b.stamps)
        for i, stamp in enumerate(b.stamps):
            assert joints[ns(stamp)] == tuple(b.position[2 * i:2 * i + 2])
    covered = sorted(ns(s) for b in batches for s in b.stamps)
    assert covered == sorted(set(covered))  # no sample twice
    span = [k for k in sorted(joints) if ns(batches[1].stamps[0]) <= k <= ns(
        batches[-2].stamps[-1])]
    assert set(span) <= set(covered)  # and none left out
    # one batch per wake-up, many samples each: a reader wakes 20 times a second, not 200
    assert sum(len(b.stamps) for b in batches) / len(batches) >= 4
    assert call(executor, spin, client.enable, SetBool.Request(data=True)).success
    assert spin(executor, lambda: state[-1].enabled, 5.0)
    assert call(executor, spin, client.estop, Trigger.Request()).success
    assert spin(executor, lambda: state[-1].estop and not state[-1].enabled, 5.0)
    assert state[-1].state == 'estop latched'
