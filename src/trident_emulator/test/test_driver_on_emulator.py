"""driver_node and teensy_emulator as real processes on a real pty, observed over DDS."""
from __future__ import annotations

import math
import os
import tempfile
import time
import uuid

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
import pytest
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool, Trigger

from trident_common import names
from trident_common_ros import qos
from trident_common_ros.services import call_idempotent
from trident_msgs.msg import GaitPulse, MotorState, PulseStatus

pytestmark = pytest.mark.slow
LIFECYCLE = [PulseStatus.QUEUED, PulseStatus.COMPRESSING, PulseStatus.EXTENDING,
             PulseStatus.RESTING, PulseStatus.DONE]


class Rig:
    """Emulator + driver processes and a probe node that talks to the driver."""

    def __init__(self, processes, make_node, executor, tmp_path):
        self.processes = processes
        self.executor = executor
        self.link = str(tmp_path / 'teensy')
        # short: a Unix socket path has at most 107 bytes, a pytest tmp_path may be longer
        self.control = os.path.join(tempfile.gettempdir(), f'trident-control-{uuid.uuid4().hex}')
        self.emulator = None
        self.driver = None
        node = make_node('probe')
        executor.add_node(node)
        self.node = node
        self.joints: list[tuple[float, JointState]] = []
        self.status: list[PulseStatus] = []
        self.diag: list[DiagnosticStatus] = []
        self.motor: list[MotorState] = []
        node.create_subscription(JointState, names.JOINT_STATES,
                                 lambda m: self.joints.append((time.monotonic(), m)),
                                 qos.TELEMETRY)
        node.create_subscription(PulseStatus, names.PULSE_STATUS, self.status.append,
                                 qos.COMMAND)
        node.create_subscription(MotorState, names.MOTOR_STATE, self.motor.append,
                                 qos.TELEMETRY)
        node.create_subscription(DiagnosticArray, names.DIAGNOSTICS, self._on_diag,
                                 qos.DIAGNOSTICS)
        self.pulse_pub = node.create_publisher(GaitPulse, names.GAIT_PULSE, qos.COMMAND)
        self.enable_cli = node.create_client(SetBool, names.ENABLE)
        self.estop_cli = node.create_client(Trigger, names.ESTOP)

    def _on_diag(self, msg: DiagnosticArray) -> None:
        # Only this test's driver: a concurrent run that drew the same domain id may publish too.
        self.diag += [s for s in msg.status if s.hardware_id == self.link]

    def start_emulator(self, *flags: str):
        self.emulator = self.processes.start('trident_emulator', 'teensy_emulator', '--link',
                                             self.link, '--verbose', '--control', self.control,
                                             *flags)
        assert self.wait(lambda: os.path.islink(self.link), 15.0), \
            self.processes.output(self.emulator)
        return self.emulator

    def start_driver(self, *params: str):
        args = ['--ros-args', '-p', f'port:={self.link}']
        for p in params:
            args += ['-p', p]
        self.driver = self.processes.start('trident_driver', 'driver_node', *args)
        return self.driver

    def inject(self, command: str) -> str:
        """Change a fault of the running emulator (trident_emulator.control)."""
        from trident_emulator.control import send

        return send(self.control, command)

    def faults(self) -> set[str]:
        """Return the fault names of the last diagnostics."""
        return set(self.diag_values()['faults'].split(',')) - {'none'}

    def wait(self, predicate, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate():
                return True
            self.executor.spin_once(timeout_sec=0.02)
        return predicate()

    def idle(self, seconds: float) -> None:
        self.wait(lambda: False, seconds)

    def wait_joints(self, timeout: float = 20.0) -> None:
        n = len(self.joints)
        assert self.wait(lambda: len(self.joints) > n + 5, timeout), self.logs()

    def logs(self) -> str:
        return '\n'.join(self.processes.output(p) for p in (self.emulator, self.driver) if p)

    def call(self, client, request, timeout: float = 10.0, idempotent: bool = True):
        """Call ``client``; an idempotent request is sent again if its reply is lost."""
        assert client.wait_for_service(timeout_sec=timeout)
        if idempotent:
            reply = call_idempotent(client, request, self.wait, timeout)
        else:
            future = client.call_async(request)
            reply = future.result() if self.wait(future.done, timeout) else None
        assert reply is not None, 'service call timed out'
        return reply

    def enable(self, on: bool = True):
        return self.call(self.enable_cli, SetBool.Request(data=on))

    def send(self, pid: int, gamma_max: float, omega_c: float = 10.0, omega_e: float = 10.0,
             rest_time: float = 0.05) -> None:
        self.pulse_pub.publish(GaitPulse(id=pid, gamma_max=gamma_max, omega_c=omega_c,
                                         omega_e=omega_e, rest_time=rest_time))

    def states(self, pid: int) -> list[int]:
        return [s.state for s in self.status if s.id == pid]

    def wait_state(self, pid: int, state: int, timeout: float = 10.0) -> PulseStatus:
        assert self.wait(lambda: state in self.states(pid), timeout), (
            [(s.id, s.state, s.reason) for s in self.status], self.logs())
        return next(s for s in self.status if s.id == pid and s.state == state)

    def diag_values(self) -> dict[str, str]:
        return {kv.key: kv.value for kv in self.diag[-1].values}

    def wait_diag(self, predicate, timeout: float = 10.0) -> dict[str, str]:
        n = len(self.diag)
        assert self.wait(lambda: len(self.diag) > n and predicate(self.diag_values()), timeout), (
            self.diag_values() if self.diag else 'no diagnostics', self.logs())
        return self.diag_values()


@pytest.fixture
def rig(processes, make_node, executor, tmp_path):
    return Rig(processes, make_node, executor, tmp_path)


def test_enabled_driver_runs_pulses_and_joint_states_follow_the_command(rig):
    rig.start_emulator()
    rig.start_driver()
    rig.wait_joints()
    assert list(rig.joints[-1][1].name) == ['joint1', 'joint2']
    assert rig.motor[-1].enabled is False  # disabled at start
    rig.send(1, 1.0)
    rejected = rig.wait_state(1, PulseStatus.REJECTED)
    assert rejected.reason == 'motors disabled: call /trident/enable'
    response = rig.enable()
    assert response.success, response.message
    start = len(rig.joints)
    rig.send(2, 1.0, omega_c=10.0)
    rig.send(3, 1.0, omega_c=-10.0)
    rig.wait_state(3, PulseStatus.DONE)
    assert rig.states(2) == LIFECYCLE and rig.states(3) == LIFECYCLE
    g1 = [m.position[0] for _, m in rig.joints[start:]]
    g2 = [m.position[1] for _, m in rig.joints[start:]]
    assert max(g1) > 0.6 and min(g2) < -0.6  # +omega_c: joint 1 up, joint 2 mirrored
    assert min(g1) < -0.6 and max(g2) > 0.6  # -omega_c: the other way
    assert max(abs(e) for _, m in rig.joints[start:] for e in m.effort) > 0.01
    assert rig.motor[-1].enabled and 10.0 < rig.motor[-1].bus_voltage <= 11.0
    values = rig.wait_diag(lambda v: v['motors_enabled'] == 'True')
    assert values['link_state'] == 'up' and values['firmware_version'] == 'protocol 3 build 1'
    assert 100.0 < float(values['telemetry_rate']) < 220.0  # 200 Hz set; the shared CI box lags
    assert values['crc_errors'] == '0' and values['sequence_gaps'] == '0'
    assert values['firmware_rx_errors'] == '0'  # every host frame reached the firmware intact
    assert float(values['last_frame_age']) < 0.1
    # Ctrl-C: the driver disables the motors on its way out.
    assert rig.processes.stop(rig.driver) == 0
    assert rig.wait(lambda: 'rx DISABLE' in rig.processes.output(rig.emulator)
                    .split('rx PULSE')[-1], 5.0)


def test_bad_pulses_are_rejected_with_a_reason_and_never_sent(rig):
    rig.start_emulator()
    rig.start_driver()
    rig.wait_joints()
    assert rig.enable().success
    bad = {11: dict(gamma_max=math.nan), 12: dict(gamma_max=math.radians(100.0)),
           13: dict(gamma_max=1.0, omega_c=500.0), 14: dict(gamma_max=1.0, omega_e=0.0)}
    for pid, fields in bad.items():
        rig.send(pid, **fields)
    rig.send(15, 0.5)
    rig.wait_state(15, PulseStatus.DONE)
    reasons = {pid: rig.wait_state(pid, PulseStatus.REJECTED).reason for pid in bad}
    assert 'gamma_max is nan' in reasons[11]
    assert 'outside the joint limit' in reasons[12]
    assert 'exceeds the motor no-load speed' in reasons[13]
    assert 'omega_e 0.0 rad/s must be > 0' in reasons[14]
    assert all(rig.states(pid) == [PulseStatus.REJECTED] for pid in bad)
    assert rig.processes.output(rig.emulator).count('rx PULSE') == 1


def test_estop_aborts_running_and_queued_pulses_and_latches_until_enable(rig):
    rig.start_emulator()
    rig.start_driver()
    rig.wait_joints()
    assert rig.enable().success
    rig.send(21, 1.0, omega_c=1.0, omega_e=1.0, rest_time=1.0)
    rig.send(22, 1.0)
    rig.send(23, 1.0)
    rig.wait_state(21, PulseStatus.COMPRESSING)
    rig.wait_state(23, PulseStatus.QUEUED)
    response = rig.call(rig.estop_cli, Trigger.Request())
    assert response.success and 'estop latched' in response.message
    for pid in (21, 22, 23):
        assert rig.wait_state(pid, PulseStatus.ABORTED).reason == 'estop'
    assert rig.wait(lambda: rig.motor[-1].estop and not rig.motor[-1].enabled, 5.0)
    assert rig.wait(lambda: 'rx ESTOP' in rig.processes.output(rig.emulator), 5.0)
    rig.send(24, 1.0)
    assert 'estop latched' in rig.wait_state(24, PulseStatus.REJECTED).reason
    assert rig.enable().success
    assert rig.wait(lambda: not rig.motor[-1].estop and rig.motor[-1].enabled, 5.0)
    rig.send(25, 0.5)
    rig.wait_state(25, PulseStatus.DONE)


def test_link_is_back_within_a_second_after_the_emulator_vanishes_and_returns(rig):
    rig.start_emulator()
    driver = rig.start_driver()
    rig.wait_joints()
    assert rig.enable().success
    rig.send(31, 1.0, omega_c=0.5, omega_e=0.5, rest_time=5.0)  # long: still running when cut
    rig.wait_state(31, PulseStatus.COMPRESSING)
    rig.processes.stop(rig.emulator)  # port and link vanish
    aborted = rig.wait_state(31, PulseStatus.ABORTED)
    assert aborted.reason.startswith('link lost')
    assert rig.wait(lambda: not rig.motor[-1].enabled, 2.0)
    rig.wait_diag(lambda v: v['link_state'] != 'up')
    rig.idle(1.0)  # stay away a while: the driver keeps retrying
    n = len(rig.joints)
    rig.start_emulator()
    back = time.monotonic()
    assert rig.wait(lambda: len(rig.joints) > n, 5.0), rig.logs()
    assert rig.joints[n][0] - back < 1.0
    assert driver.poll() is None  # no crash
    values = rig.wait_diag(lambda v: v['link_state'] == 'up')
    assert int(values['link_losses']) >= 1 and values['motors_enabled'] == 'False'


def test_in_process_disconnect_and_stall_are_survived_and_the_watchdog_reported(rig):
    rig.start_emulator('--disconnect-at', '0.5', '--disconnect-for', '0.5', '--stall-at', '4.0',
                       '--stall-for', '1.5')
    driver = rig.start_driver('link_timeout:=0.8')  # tolerate a starved 2-core CI machine
    rig.wait_joints()
    assert rig.wait(lambda: 'disconnect for' in rig.processes.output(rig.emulator), 10.0)
    rig.wait_joints(5.0)  # back after the disconnect
    # telemetry already queued can arrive after the port went: wait for the link itself
    rig.wait_diag(lambda v: v['link_state'] == 'up' and int(v['link_losses']) >= 1)
    assert rig.enable().success
    assert rig.wait(lambda: 'stall for' in rig.processes.output(rig.emulator), 10.0)
    # The firmware's watchdog trips during the stall; its LOG WARN reaches the driver's log.
    assert rig.wait(lambda: 'firmware: watchdog' in rig.processes.output(driver), 10.0), \
        rig.logs()
    assert rig.wait(lambda: not rig.motor[-1].enabled, 5.0)
    rig.wait_joints(5.0)  # telemetry again after the stall
    values = rig.wait_diag(lambda v: v['link_state'] == 'up')
    assert int(values['link_losses']) >= 2  # port closed, then frames stopped
    assert values['motors_enabled'] == 'False'
    assert rig.enable().success  # ENABLE recovers from the watchdog
    assert driver.poll() is None


def test_garbage_truncated_frames_and_crc_errors_are_counted_and_cost_one_frame_each(rig):
    rig.start_emulator('--garbage-every', '0.05', '--garbage-bytes', '40', '--corrupt-rate',
                       '0.03', '--truncate-rate', '0.03', '--seed', '3')
    rig.start_driver()
    rig.wait_joints()
    values = rig.wait_diag(lambda v: int(v['crc_errors']) > 5 and int(v['length_errors'])
                           + int(v['cobs_errors']) > 5, 15.0)
    errors = sum(int(values[k]) for k in ('crc_errors', 'cobs_errors', 'length_errors'))
    # Every rejected chunk hides at most the one frame it was glued to: resync within a frame.
    assert int(values['sequence_gaps']) <= errors
    assert float(values['telemetry_rate']) > 50.0  # frames keep flowing between the faults
    assert values['link_state'] == 'up'


def test_dropped_bytes_are_counted_and_the_link_and_pulses_keep_working(rig):
    rig.start_emulator('--drop-rate', '0.001', '--seed', '5')
    rig.start_driver()
    rig.wait_joints()
    assert rig.enable().success
    rig.send(51, 0.8)
    # PULSE_EVENTs may be hit too; telemetry (pulse id + phase) still completes the life cycle
    rig.wait_state(51, PulseStatus.DONE)
    values = rig.wait_diag(lambda v: int(v['sequence_gaps']) > 0)
    errors = sum(int(values[k]) for k in ('crc_errors', 'cobs_errors', 'length_errors'))
    assert errors > 0 and values['link_state'] == 'up'


def test_lost_acks_enable_is_resent_and_a_running_pulse_counts_as_acknowledged(rig):
    rig.start_emulator('--drop-ack', 'ENABLE', '--drop-ack', 'ENABLE', '--drop-ack', 'PULSE')
    driver = rig.start_driver()
    rig.wait_joints()
    reply = rig.enable()
    assert reply.success, reply.message  # the third ENABLE was acknowledged
    assert rig.processes.output(rig.emulator).count('dropped the ACK of ENABLE') == 2
    assert 'ENABLE: no acknowledgement within 0.5 s; sending it again (3/3)' in \
        rig.processes.output(driver)
    rig.send(61, 0.8)
    done = rig.wait_state(61, PulseStatus.DONE)  # though its ACK never arrived
    assert 'dropped the ACK of PULSE' in rig.processes.output(rig.emulator)
    assert [s for s in rig.states(61) if s == PulseStatus.ABORTED] == [] and done.reason == ''


def test_ble_sized_fragments_lose_nothing_and_pulses_complete(rig):
    rig.start_emulator('--ble')
    rig.start_driver('telemetry_rate:=100.0')
    rig.wait_joints()
    assert rig.enable().success
    rig.send(41, 0.8)
    rig.wait_state(41, PulseStatus.DONE)
    values = rig.wait_diag(lambda v: 50.0 < float(v['telemetry_rate']) < 110.0)
    assert values['sequence_gaps'] == '0' and values['crc_errors'] == '0'
    assert values['cobs_errors'] == '0' and values['length_errors'] == '0'


def test_version_mismatch_is_refused_with_a_clear_message(rig):
    rig.start_emulator('--protocol-version', '1')
    rig.start_driver()
    values = rig.wait_diag(lambda v: v['link_state'] == 'version mismatch', 20.0)
    status = rig.diag[-1]
    assert status.level == DiagnosticStatus.ERROR
    assert 'firmware speaks protocol version 1, this driver speaks 3' in status.message
    assert values['firmware_version'] == 'unknown'
    assert 'VERSION_MISMATCH' in rig.faults()
    assert 'protocol version 1' in values['fault.VERSION_MISMATCH']
    response = rig.enable()
    assert not response.success and 'protocol version 1' in response.message
    assert rig.joints == []
    assert 'refusing the firmware' in rig.processes.output(rig.driver)


def test_gains_and_rate_are_validated_parameters_applied_to_the_firmware(rig):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import DescribeParameters, SetParameters

    rig.start_emulator()
    rig.start_driver()
    rig.wait_joints()
    describe = rig.node.create_client(DescribeParameters, '/driver_node/describe_parameters')
    setter = rig.node.create_client(SetParameters, '/driver_node/set_parameters')
    (kp,) = rig.call(describe, DescribeParameters.Request(names=['kp'])).descriptors
    assert 'N*m/rad' in kp.description
    assert (kp.floating_point_range[0].from_value, kp.floating_point_range[0].to_value) == \
        (0.0, 20.0)

    def set_double(name, value):
        p = Parameter(name=name, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                                      double_value=value))
        return rig.call(setter, SetParameters.Request(parameters=[p])).results[0]

    result = set_double('kp', math.nan)
    assert not result.successful and 'kp' in result.reason and 'nan' in result.reason
    assert not set_double('kd', 5.0).successful  # beyond the descriptor range
    gains_before = rig.processes.output(rig.emulator).count('rx GAINS')
    assert set_double('kp', 2.0).successful
    assert rig.wait(lambda: rig.processes.output(rig.emulator).count('rx GAINS')
                    > gains_before, 5.0)
    assert set_double('telemetry_rate', 50.0).successful
    rig.wait_diag(lambda v: v['telemetry_rate_setpoint'] == '50.0')
    values = rig.wait_diag(lambda v: 40.0 < float(v['telemetry_rate']) < 60.0)
    assert values['link_state'] == 'up'


def in_process_driver(rig, context):
    """Return a driver_node in this process on the rig's link, spun by the rig's executor."""
    from rclpy.parameter import Parameter

    from trident_driver.driver_node import DriverNode

    driver = DriverNode(context=context, parameter_overrides=[Parameter('port', value=rig.link)])
    rig.executor.add_node(driver)
    return driver


def test_an_exception_in_packet_handling_is_reported_and_the_reader_goes_on(
        rig, rclpy_context):
    """A handler bug injected into the in-process driver costs one packet, not the reader."""
    rig.start_emulator()
    driver = in_process_driver(rig, rclpy_context)
    receive = driver._session.receive
    calls = []

    def faulty(packet, now):
        calls.append(packet)
        if len(calls) == 300:
            raise RuntimeError('injected handler bug')
        return receive(packet, now)

    driver._session.receive = faulty
    try:
        values = rig.wait_diag(lambda v: v['handler_errors'] == '1', 15.0)
        assert 'injected handler bug' in values['last_handler_error']
        bad = calls[299]
        assert f'type 0x{bad.msg_type:02x} seq {bad.seq} payload {bad.payload.hex()}' in \
            values['last_handler_error']
        n = len(rig.joints)
        assert rig.wait(lambda: len(rig.joints) > n + 50, 10.0), 'reader stopped'
        assert rig.wait_diag(lambda v: v['link_state'] == 'up')['handler_errors'] == '1'
    finally:
        rig.executor.remove_node(driver)
        driver.destroy_node()


def test_joint_states_are_stamped_by_the_firmware_clock_through_bursty_delivery(rig):
    """Frames arrive in bursts up to 8 ms apart; stamps keep the firmware's 1 ms spacing."""
    rig.start_emulator('--burst-max', '0.008')
    rig.start_driver('telemetry_rate:=1000.0')
    rig.wait_joints()
    rig.idle(1.0)  # the fit's first bins
    start = len(rig.joints)
    # a condition, not a pace: 1.5 s of telemetry, however slowly a loaded machine delivers it
    assert rig.wait(lambda: len(rig.joints) > start + 1500, 60.0), rig.logs()
    window = rig.joints[start:start + 1500]
    stamps = [m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for _, m in window]
    steps = [b - a for a, b in zip(stamps, stamps[1:], strict=False)]
    arrivals = [t for t, _ in window]
    gaps = [b - a for a, b in zip(arrivals, arrivals[1:], strict=False)]
    assert max(gaps) > 3e-3  # delivery really is bursty ...
    # ... the stamps are not: each step is the firmware's 1 ms +- 50 us, or n of them (n ms
    # +- n * 50 us) where this probe's executor fell behind and DDS (keep-last) replaced
    # samples: the frames in between were stamped too, each within its own 50 us (the clock
    # fit slews by at most 10 us a frame).
    off = [s for s in steps
           if round(s / 1e-3) < 1 or abs(s - round(s / 1e-3) * 1e-3) > round(s / 1e-3) * 50e-6]
    assert not off, (len(off), off[:10], rig.logs())
    assert sum(abs(s - 1e-3) <= 50e-6 for s in steps) > 0.5 * len(steps)
    values = rig.wait_diag(lambda v: float(v['clock_jitter']) > 0.0)
    assert values['clock_resets'] == '0'
    assert abs(float(values['clock_drift_ppm'])) < 1000.0
    assert float(values['clock_jitter']) > 1e-3  # arrivals off by milliseconds


# timing: the heartbeat thread must beat within the firmware's watchdog while the test starves
# the executor for 1 s; with another test's nodes beside it on 2 cores it once came too late
@pytest.mark.timing
def test_a_starved_executor_does_not_let_the_firmware_watchdog_trip(rig, rclpy_context):
    """Defect 8: the heartbeat must not depend on the executor (its timer is one sender)."""
    rig.start_emulator()
    driver = in_process_driver(rig, rclpy_context)
    try:
        rig.wait_joints()
        response = rig.enable()
        assert response.success, response.message
        assert rig.wait(lambda: rig.motor and rig.motor[-1].enabled, 5.0)
        time.sleep(1.0)  # the starvation under test: nothing spins the driver's executor
        end = time.time()
        n = len(rig.motor)  # what came before; the starvation's samples are still queued

        def stamp(m):
            return m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec

        assert rig.wait(lambda: stamp(rig.motor[-1]) > end + 0.3, 10.0)
        assert len(rig.motor) - n > 200  # the starvation's samples and those after it
        bad = [m for m in rig.motor[n:] if not m.enabled]
        assert not bad, (bad[0], rig.logs())  # the firmware kept the motors on
        values = rig.wait_diag(lambda v: v['link_state'] == 'up')
        assert float(values['heartbeat_max_gap']) < 0.25
    finally:
        rig.executor.remove_node(driver)
        driver.destroy_node()


def test_lifecycle_transitions_open_publish_disable_and_close(rig):
    """configure opens the port, activate publishes, deactivate disables, cleanup closes."""
    from lifecycle_msgs.msg import Transition
    from lifecycle_msgs.srv import ChangeState, GetState

    rig.start_emulator()
    rig.start_driver('autostart:=false')
    get = rig.node.create_client(GetState, '/driver_node/get_state')
    change = rig.node.create_client(ChangeState, '/driver_node/change_state')

    def state() -> str:
        return rig.call(get, GetState.Request()).current_state.label

    def transition(t: int) -> None:
        assert rig.call(change, ChangeState.Request(transition=Transition(id=t)),
                        idempotent=False).success

    assert state() == 'unconfigured'
    rig.idle(0.5)
    assert rig.joints == [] and 'rx HELLO' not in rig.processes.output(rig.emulator)
    transition(Transition.TRANSITION_CONFIGURE)  # opens the port: the handshake happens
    assert state() == 'inactive'
    rig.wait_diag(lambda v: v['link_state'] == 'up' and v['lifecycle'] != 'active')
    assert rig.joints == []  # inactive: no telemetry published
    assert not rig.enable().success  # and no commands taken
    transition(Transition.TRANSITION_ACTIVATE)
    rig.wait_joints()
    response = rig.enable()
    assert response.success, response.message
    assert rig.wait(lambda: rig.motor and rig.motor[-1].enabled, 5.0)
    transition(Transition.TRANSITION_DEACTIVATE)  # disables the motors on the wire
    assert rig.wait(lambda: 'rx DISABLE' in rig.processes.output(rig.emulator), 5.0)
    n = len(rig.joints)
    rig.idle(0.3)
    assert len(rig.joints) - n < 5  # publishing stopped (a few were in flight)
    transition(Transition.TRANSITION_CLEANUP)  # closes the port
    assert state() == 'unconfigured'
    rig.wait_diag(lambda v: v['link_state'] == 'closed')
    transition(Transition.TRANSITION_CONFIGURE)  # and it comes back
    transition(Transition.TRANSITION_ACTIVATE)
    rig.wait_joints()


def test_a_joint_pushed_beyond_its_limit_trips_end_to_end_and_enable_is_refused(rig):
    """The JOINT_LIMIT trip: pulse aborted, the firmware's LOG ERROR, ENABLE refused, named."""
    rig.start_emulator()
    driver = rig.start_driver()
    rig.wait_joints()
    assert rig.wait_diag(lambda v: v['link_state'] == 'up')['faults'] == 'none'
    assert rig.enable().success
    rig.send(71, 1.0, omega_c=0.5, omega_e=0.5, rest_time=5.0)
    rig.wait_state(71, PulseStatus.COMPRESSING)
    rig.inject('hold-joint 2 100')  # a hand pushes joint 2 past its stop
    aborted = rig.wait_state(71, PulseStatus.ABORTED)
    assert aborted.reason == 'a joint left its limit (firmware trip)'
    assert rig.wait(lambda: 'left its limit (trip at +-95.0 deg)' in rig.processes.output(
        driver), 5.0), rig.logs()
    assert '[ERROR]' in next(line for line in rig.processes.output(driver).splitlines()
                             if 'left its limit' in line)
    assert rig.wait(lambda: not rig.motor[-1].enabled, 5.0)
    values = rig.wait_diag(lambda v: 'JOINT_LIMIT' in v['faults'])
    assert values['last_trip'] == 'JOINT_LIMIT' and 'JOINT_LIMIT' in values['firmware_flags']
    assert rig.diag[-1].level == DiagnosticStatus.ERROR
    refused = rig.enable()
    assert not refused.success and 'BAD_VALUE' in refused.message
    assert rig.wait(lambda: 'firmware: ENABLE refused: joint 2 at' in rig.processes.output(
        driver), 5.0)
    rig.inject('hold-joint 2 0')  # moved back by hand
    rig.idle(0.5)
    rig.inject('release 2')
    assert rig.enable().success
    assert rig.wait_diag(lambda v: v['faults'] == 'none')['last_trip'] == 'none'


def test_a_driver_fault_trips_end_to_end_without_a_pulse_and_is_named(rig):
    """The DRIVER_FAULT trip with no pulse running: no PULSE_EVENT, the flags name it."""
    rig.start_emulator()
    driver = rig.start_driver()
    rig.wait_joints()
    assert rig.enable().success
    assert rig.wait(lambda: rig.motor[-1].enabled, 5.0)
    rig.inject('driver-fault on')
    assert rig.wait(lambda: 'firmware: motor driver fault' in rig.processes.output(driver),
                    5.0), rig.logs()
    assert rig.wait(lambda: 'motors disabled by the firmware (DRIVER_FAULT)' in
                    rig.processes.output(driver), 5.0)
    values = rig.wait_diag(lambda v: 'DRIVER_FAULT' in v['faults'])
    assert values['last_trip'] == 'DRIVER_FAULT' and 'OVERCURRENT' in values['firmware_flags']
    refused = rig.enable()
    assert not refused.success and 'BAD_VALUE' in refused.message
    assert rig.wait(lambda: 'ENABLE refused: a motor driver reports a fault' in
                    rig.processes.output(driver), 5.0)
    rig.inject('driver-fault off')
    assert rig.enable().success
    rig.wait_diag(lambda v: v['faults'] == 'none')


def test_battery_current_offset_and_low_voltage_are_named_in_the_diagnostics(rig):
    rig.start_emulator('--battery-voltage', '10.0', '--current-offset', '1=0.3')
    rig.start_driver()
    rig.wait_joints()
    values = rig.wait_diag(lambda v: {'BATTERY_LOW', 'CURRENT_OFFSET'} <= rig.faults())
    assert 'charge the battery' in values['fault.BATTERY_LOW']
    assert 'joint 1 reads +0.300 A' in values['fault.CURRENT_OFFSET']
    assert 'CURRENT_OFFSET' in values['firmware_flags']  # the firmware's own flag, protocol 3
    assert rig.diag[-1].level == DiagnosticStatus.WARN
    assert 'faults: ' in rig.diag[-1].message
    rig.inject('battery-voltage 5.5')  # below what the firmware drives
    values = rig.wait_diag(lambda v: 'LOW_VOLTAGE' in rig.faults())
    assert 'LOW_VOLTAGE' in values['firmware_flags'] and float(values['bus_voltage']) < 6.0
    assert rig.diag[-1].level == DiagnosticStatus.ERROR
    rig.inject('clear')
    rig.wait_diag(lambda v: v['faults'] == 'none')


def test_a_reversed_encoder_or_motor_trips_runaway_end_to_end_and_is_named(rig):
    """Held at 0, the PD of a reversed joint pushes it out: the firmware trips RUNAWAY."""
    rig.start_emulator('--reverse-encoder', '1', '--hold-joint', '1=10', '--hold-joint', '2=-10')
    driver = rig.start_driver()
    rig.wait_joints()
    rig.inject('release 1')  # off 0 a little, as a real joint always is: the loop runs away
    rig.inject('release 2')
    assert rig.enable().success
    assert rig.wait(lambda: 'firmware: joint 1 ran away' in rig.processes.output(driver),
                    5.0), rig.logs()
    assert rig.wait(lambda: 'motors disabled by the firmware (RUNAWAY)' in
                    rig.processes.output(driver), 5.0), rig.logs()
    values = rig.wait_diag(lambda v: 'RUNAWAY' in v['faults'])
    assert 'encoder or a motor wired the wrong way round' in values['fault.RUNAWAY']
    assert values['last_trip'] == 'RUNAWAY' and 'RUNAWAY' in values['firmware_flags']
    assert rig.diag[-1].level == DiagnosticStatus.ERROR
    rig.inject('clear')
    rig.inject('reverse-motor 2')
    rig.inject('hold-joint 2 -10')
    rig.idle(0.3)
    rig.inject('release 2')
    assert rig.enable().success  # an ENABLE clears the flag and judges the drive afresh
    assert rig.wait(lambda: 'firmware: joint 2 ran away' in rig.processes.output(driver),
                    5.0), rig.logs()
    rig.wait_diag(lambda v: 'RUNAWAY' in v['faults'])


def test_a_flat_battery_trips_undervoltage_end_to_end_and_enable_is_refused(rig):
    rig.start_emulator()
    driver = rig.start_driver()
    rig.wait_joints()
    assert rig.enable().success
    assert rig.wait(lambda: rig.motor and rig.motor[-1].enabled, 5.0)
    rig.inject('battery-voltage 8.5')
    assert rig.wait(lambda: 'motors disabled by the firmware (UNDERVOLTAGE)' in
                    rig.processes.output(driver), 5.0), rig.logs()
    assert rig.wait(lambda: 'firmware: bus 85 dV (89 dV filtered) below the battery cutoff '
                    '90 dV' in rig.processes.output(driver), 5.0), rig.logs()
    values = rig.wait_diag(lambda v: 'UNDERVOLTAGE' in v['faults'])
    assert 'charge the battery' in values['fault.UNDERVOLTAGE']
    assert values['last_trip'] == 'UNDERVOLTAGE' and rig.diag[-1].level == DiagnosticStatus.ERROR
    refused = rig.enable()
    assert not refused.success and 'BAD_VALUE' in refused.message
    assert rig.wait(lambda: 'ENABLE refused: bus 85 dV (' in
                    rig.processes.output(driver), 5.0)
    rig.inject('battery-voltage off')
    rig.wait_diag(lambda v: 'UNDERVOLTAGE' not in v['firmware_flags'])
    assert rig.enable().success
    rig.wait_diag(lambda v: v['faults'] == 'none')


def test_an_old_firmware_build_is_named_firmware_old(rig):
    rig.start_emulator('--firmware-build', '20250101')
    rig.start_driver('min_firmware_build:=20261213')
    rig.wait_joints()
    values = rig.wait_diag(lambda v: 'FIRMWARE_OLD' in v['faults'])
    assert 'firmware build 20250101 is older than 20261213' in values['fault.FIRMWARE_OLD']
    assert rig.diag[-1].level == DiagnosticStatus.ERROR


def test_the_default_port_is_the_udev_rules_and_its_absence_is_explained(rig):
    if os.path.exists(names.ROBOT_PORT):
        pytest.skip(f'{names.ROBOT_PORT} exists here (a Teensy is plugged in)')
    driver = rig.processes.start('trident_driver', 'driver_node')
    text = (f'serial port {names.ROBOT_PORT} does not exist: is the Teensy plugged in (USB '
            f'Type: Serial)? {names.ROBOT_PORT} needs the udev rule '
            'src/trident_driver/udev/49-trident.rules')
    assert rig.wait(lambda: text in rig.processes.output(driver), 20.0), \
        rig.processes.output(driver)
    assert '[ERROR]' in next(line for line in rig.processes.output(driver).splitlines()
                             if text in line)


def test_corrupted_bytes_and_an_unplug_are_named_and_the_link_recovers(rig):
    rig.start_emulator()
    rig.start_driver()
    rig.wait_joints()
    rig.wait_diag(lambda v: v['link_state'] == 'up' and v['faults'] == 'none')
    rig.inject('corrupt-rate 0.05')
    values = rig.wait_diag(lambda v: 'FRAME_ERRORS' in v['faults'])
    assert int(values['crc_errors']) > 0
    rig.inject('corrupt-rate 0')
    rig.inject('drop-rate 0.01')
    n = int(values['crc_errors']) + int(values['cobs_errors']) + int(values['length_errors'])
    rig.wait_diag(lambda v: int(v['cobs_errors']) + int(v['length_errors'])
                  + int(v['crc_errors']) > n and 'FRAME_ERRORS' in v['faults'])
    rig.inject('drop-rate 0')
    rig.inject('unplug 0.5')
    values = rig.wait_diag(lambda v: 'LINK_LOST' in v['faults'] and v['link_state'] == 'up')
    assert int(values['link_losses']) >= 1
    rig.wait_joints()
