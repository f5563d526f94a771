"""``sim_node``: the simulated robot, a drop-in replacement for ``driver_node`` (docs/contract.md).

A timer advances :class:`~trident_sim.backend.SimBackend` by whole 1 kHz control periods, in
real time scaled by ``real_time_factor``, or as fast as possible (``real_time_factor`` 0). When
not in real time (or with ``publish_clock``) the node publishes ``/clock`` and stamps every
message with the simulated time, so the rest of the system can run with ``use_sim_time``.
Each wake-up (``STEP_PERIOD`` of wall time) publishes the samples it simulated one by one, as
the robot does, and at most ``BATCH_PERIOD`` apart their batch, the backend state and ``/clock``
(docs/contract.md#batches): every node that follows the sim wakes for those, not for each
sample.
The ground truth of the head goes on ``/tf`` as ``wall -> <frame_prefix>head_truth`` at
``TRUTH_RATE`` (every other marker frame, with its stamp), beside what mocap measures (``head``).
"""
from __future__ import annotations

import math
import time

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, SetParametersResult
from rclpy.duration import Duration
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool, Trigger
from tf2_msgs.msg import TFMessage

from trident_common import cdr, names
from trident_common.frames import WALL_ORIGIN, WALL_TILT, WALL_YAW
from trident_common.robot import default_robot
from trident_common_ros import qos
from trident_common_ros.batches import (
    BATCH_PERIOD,
    BackendStatePublisher,
    BackendStatus,
    TelemetryBatcher,
)
from trident_common_ros.claim import TOKEN_PARAMETER, publish_claim
from trident_common_ros.convert import pulse_from_msg, stamp_from_ns, stamp_from_seconds
from trident_common_ros.parameters import ParameterError, declare_parameters
from trident_common_ros.shutdown import spin_node
from trident_description.frames import head_in_wall
from trident_description.tf_convert import check_frame_prefix, tf_message
from trident_msgs.msg import GaitPulse, MarkerSet, MotorState, PulseStatus, TelemetryBatch
from trident_sim.backend import SimBackend, StatusEvent, start_state
from trident_sim.marker_msg import MarkerSetBuilder
from trident_sim.markers import MARKER_RATE, MarkerConfig, MarkerFrame, MarkerSource
from trident_sim.params import ParamError, RobotParams, load_params, overlay_values

CONTROL_RATE = 1000.0  # [Hz] the firmware's PD loop
# [s] wall period of the stepping timer in real-time mode: a wake-up of an rclpy executor costs
# about as much as simulating 20 control periods, and 20 ms keeps the markers' bursts short
STEP_PERIOD = 0.02
# [s] wall between two /clock messages: every use_sim_time node wakes for each, and none needs
# more (gait_node and mocap_node act on stamps and steady timers; docs/contract.md#batches)
CLOCK_PERIOD = 0.1
FAST_CHUNK = 0.1  # [s] simulated per timer callback when running as fast as possible
MAX_LAG = 0.2  # [s] simulated; further behind than this the real-time anchor is reset
MAX_TELEMETRY_RATE = 1000.0  # [Hz] docs/contract.md#backend-topics
SHUTDOWN_ACK_TIMEOUT = 0.5  # [s] wait for readers to acknowledge the final motor state
TRUTH_RATE = 50.0  # [Hz] simulated; enough to draw, and light on a recorder that takes /tf


def _range(text: str, lo: float, hi: float, read_only: bool = False) -> ParameterDescriptor:
    return ParameterDescriptor(description=text, read_only=read_only, floating_point_range=[
        FloatingPointRange(from_value=lo, to_value=hi, step=0.0)])


class SimNode(Node):
    """Simulated Trident Climber behind the same topics and services as the driver."""

    def __init__(self, **kwargs: object) -> None:
        super().__init__('sim_node', **kwargs)
        self._declare_parameters()
        try:
            self._adopt_profile_values()
            self._params = self._robot_params({})
            marker_config = self._marker_config({})
        except (ParamError, ValueError) as err:  # e.g. a params_file that is not a robot file
            raise ParameterError(str(err)) from None
        g = self.get_parameter
        start = start_state(tuple(g('start_head').value), g('start_theta1').value,
                            tuple(g('start_gamma').value))
        self._backend = SimBackend(self._params, start, CONTROL_RATE,
                                   drag=g('drag').value)
        self._markers = MarkerSource(marker_config)
        self._ticks_per_marker = round(CONTROL_RATE / MARKER_RATE)
        self._ticks_per_truth = round(CONTROL_RATE / TRUTH_RATE)
        self._set_telemetry_rate(g('telemetry_rate').value)
        self._rtf = g('real_time_factor').value
        self._clock_on = g('publish_clock').value or self._rtf != 1.0
        self._clock_sent = -math.inf  # [s] monotonic
        self._batch_sent = -math.inf  # [s] monotonic
        self._batcher = TelemetryBatcher()
        self._anchor = (time.monotonic(), 0)
        self._anchor_ros = self.get_clock().now().nanoseconds  # [ns] ROS time at the anchor
        self._lags = 0
        self._errors_seen = 0
        self._diag_mark = (time.monotonic(), 0)
        # Reused messages: building rclpy messages costs more than publishing them.
        self._joint_cdr = cdr.JointStateEncoder(names.JOINT_NAMES)
        self._motor_cdr = cdr.MotorStateEncoder()
        self._clock_msg = Clock()
        self._marker_msg = MarkerSetBuilder()
        self._joint_pub = self.create_publisher(JointState, names.JOINT_STATES, qos.TELEMETRY)
        self._motor_pub = self.create_publisher(MotorState, names.MOTOR_STATE, qos.TELEMETRY)
        self._status_pub = self.create_publisher(PulseStatus, names.PULSE_STATUS, qos.COMMAND)
        self._marker_pub = self.create_publisher(MarkerSet, names.MOCAP_MARKERS, qos.TELEMETRY)
        self._diag_pub = self.create_publisher(DiagnosticArray, names.DIAGNOSTICS,
                                               qos.DIAGNOSTICS)
        self._clock_pub = self.create_publisher(Clock, names.CLOCK, qos.CLOCK)
        self._batch_pub = self.create_publisher(TelemetryBatch, names.TELEMETRY_BATCH,
                                                qos.BATCH)
        self._state = BackendStatePublisher(self)
        self._tf_pub = self.create_publisher(TFMessage, names.TF, qos.TF)
        self._frame_prefix = check_frame_prefix(g('frame_prefix').value)
        self.create_subscription(GaitPulse, names.GAIT_PULSE, self._on_pulse, qos.COMMAND)
        self.create_service(SetBool, names.ENABLE, self._on_enable)
        self.create_service(Trigger, names.ESTOP, self._on_estop)
        self._claim, self._claim_pub = publish_claim(self)  # served: now claim the namespace
        self._step_timer = self.create_timer(self._timer_period(), self._on_step)
        self.create_timer(1.0, self._publish_diagnostics)
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)
        self._publish_motor()
        self.get_logger().info(
            f'simulated robot ready (real_time_factor {self._rtf}, motor '
            f'{g("motor").value}); motors disabled')

    # Parameters

    def _declare_parameters(self) -> None:
        big = 1e3
        robot = default_robot()
        declare_parameters(self, [
            ('params_file', '', ParameterDescriptor(
                description='robot-file overlay (partial trident_description robot.yaml), '
                'or a robot profile name (printed, paper_fit: docs/model.md#profiles); '
                'empty = the packaged robot', read_only=True)),
            ('motor', robot.motor, ParameterDescriptor(
                description=f'motor preset: {", ".join(robot.motor_names)}', read_only=True)),
            ('kp', robot.kp, _range('PD proportional gain, both joints [N*m/rad]', 0.0, 100.0)),
            ('kd', robot.kd, _range('PD derivative gain, both joints [N*m*s/rad]', 0.0, 10.0)),
            ('slip', 0.005, _range('head slip down the wall at each re-attachment [m] '
                                   '(the robot slips ~5 mm)', 0.0, 0.1)),
            ('drag', True, ParameterDescriptor(description='wall Coulomb drag on the links',
                                               read_only=True)),
            ('telemetry_rate', 200.0, _range(
                'JointState and MotorState rate [Hz] in simulated time', 1.0,
                MAX_TELEMETRY_RATE)),
            ('real_time_factor', 1.0, _range(
                'simulated seconds per wall second; 0 = as fast as possible (publishes /clock)',
                0.0, big)),
            ('publish_clock', False, ParameterDescriptor(
                description='publish /clock and stamp with simulated time even at real time '
                '(always on when real_time_factor != 1)', read_only=True)),
            ('start_head', [0.0, 0.0], ParameterDescriptor(
                description='starting head position [x, y] in the wall frame [m]',
                read_only=True)),
            ('start_theta1', -math.pi / 2, _range(
                'starting link-1 angle from wall +x [rad] (-pi/2 = hanging)', -math.pi,
                math.pi, read_only=True)),
            ('start_gamma', [0.0, 0.0], ParameterDescriptor(
                description='starting joint angles [gamma1, gamma2] [rad]', read_only=True)),
            ('wall_tilt', WALL_TILT, _range('wall tilt from vertical [rad] (20 deg)', 0.0,
                                            math.pi / 2 - 1e-3, read_only=True)),
            ('wall_yaw', WALL_YAW, _range('wall +x from world +x about world z [rad]', -math.pi,
                                          math.pi, read_only=True)),
            ('wall_origin', list(WALL_ORIGIN), ParameterDescriptor(
                description='wall-frame origin in the mocap world frame [x, y, z] [m]',
                read_only=True)),
            ('marker_noise', 0.0, _range('marker position noise, std per axis [m]', 0.0, 0.1)),
            ('marker_latency', 0.0, _range('capture-to-publication latency [s]', 0.0, 1.0)),
            ('marker_drop_rate', 0.0, _range('probability of a dropped frame [-]', 0.0, 1.0)),
            ('marker_dropout_period', 0.0, _range(
                'the head cluster is lost every this many simulated seconds (0 = never) [s]',
                0.0, 3600.0)),
            ('marker_dropout_duration', 0.0, _range(
                'for this long each dropout period [s]', 0.0, 3600.0)),
            ('marker_occlusion_rate', 0.0, _range(
                'probability a marker is occluded in a frame [-]', 0.0, 1.0)),
            ('random_seed', 0, ParameterDescriptor(description='seed of the marker noise',
                                                   read_only=True)),
            ('frame_prefix', '', ParameterDescriptor(
                description="prefix of this robot's frame ids, e.g. 'r1/' (r1/head_truth)",
                read_only=True)),
            TOKEN_PARAMETER,
        ])

    def _adopt_profile_values(self) -> None:
        """Take kp, kd and slip from the params_file where it changes them (a fitted profile).

        Those three are also node parameters, whose start-up values (sim_node.yaml, the
        bringup's trident.yaml: slip 5 mm) would otherwise replace the profile's fitted ones,
        e.g. paper_fit's slip of 6.0 mm. The parameters are set to the profile's values, so
        they show what is simulated; a change at run time still applies.

        :raises ParamError: for a params_file that cannot be read.
        """
        path = self.get_parameter('params_file').value
        carried = overlay_values(path, ('kp', 'kd', 'slip'))
        if carried:
            self.set_parameters([Parameter(n, value=float(v)) for n, v in carried.items()])
            self.get_logger().info(f'from {path}: ' + ', '.join(
                f'{n} {v:.6g}' for n, v in carried.items()) + ' (replacing the node defaults)')

    def _robot_params(self, changes: dict[str, object]) -> RobotParams:
        g = self.get_parameter
        values = {n: changes.get(n, g(n).value) for n in ('kp', 'kd', 'slip')}
        return load_params(g('params_file').value or None, g('motor').value,
                           alpha=g('wall_tilt').value, **values)

    def _marker_config(self, changes: dict[str, object]) -> MarkerConfig:
        g = self.get_parameter

        def v(name: str) -> object:
            return changes.get(name, g(name).value)
        return MarkerConfig(v('marker_noise'), v('marker_latency'), v('marker_drop_rate'),
                            v('marker_occlusion_rate'), g('wall_tilt').value,
                            tuple(g('wall_origin').value), g('random_seed').value,
                            dropout_period=v('marker_dropout_period'),
                            dropout_duration=v('marker_dropout_duration'),
                            yaw=g('wall_yaw').value)

    def _validate_parameters(self, params: list[Parameter]) -> SetParametersResult:
        changes = {p.name: p.value for p in params}
        for name, value in changes.items():
            if isinstance(value, float) and not math.isfinite(value):
                return SetParametersResult(successful=False,
                                           reason=f'{name} = {value}: must be finite')
        for name in ('start_head', 'start_gamma', 'wall_origin'):
            if name in changes:
                values = list(changes[name])
                size = 3 if name == 'wall_origin' else 2
                if len(values) != size or not all(math.isfinite(x) for x in values):
                    return SetParametersResult(
                        successful=False, reason=f'{name} needs {size} finite numbers [m or rad]')
        try:
            if changes.keys() & {'kp', 'kd', 'slip'}:
                self._robot_params(changes)
            if any(n.startswith('marker_') for n in changes):
                self._marker_config(changes)
        except (ParamError, ValueError) as err:
            return SetParametersResult(successful=False, reason=str(err))
        return SetParametersResult(successful=True)

    def _apply_parameters(self, params: list[Parameter]) -> None:
        changed = {p.name for p in params}
        if changed & {'kp', 'kd', 'slip'}:
            self._params = self._robot_params({})
            self._backend.set_params(self._params)
        if any(n.startswith('marker_') for n in changed):
            old = self._markers
            self._markers = MarkerSource(self._marker_config({}))
            self._markers.frame_number, self._markers.dropped = old.frame_number, old.dropped
        if 'telemetry_rate' in changed:
            self._set_telemetry_rate(self.get_parameter('telemetry_rate').value)
        if 'real_time_factor' in changed:
            self._rtf = self.get_parameter('real_time_factor').value
            self._clock_on = self._clock_on or self._rtf != 1.0
            self._reanchor()
            self._step_timer.cancel()
            self.destroy_timer(self._step_timer)
            self._step_timer = self.create_timer(self._timer_period(), self._on_step)

    def _set_telemetry_rate(self, rate: float) -> None:
        self._ticks_per_telemetry = max(1, round(CONTROL_RATE / rate))

    def _timer_period(self) -> float:
        return 0.0 if self._rtf == 0.0 else STEP_PERIOD

    # Stepping

    def _on_step(self) -> None:
        backend = self._backend
        if self._rtf == 0.0:
            target = backend.ticks + round(FAST_CHUNK * CONTROL_RATE)
        else:
            wall0, tick0 = self._anchor
            target = tick0 + int(self._rtf * (time.monotonic() - wall0) * CONTROL_RATE)
            if (target - backend.ticks) * backend.dt > MAX_LAG:
                self._lags += 1  # cannot keep up: re-anchor instead of running a backlog
                self._reanchor()
                target = backend.ticks + round(MAX_LAG * CONTROL_RATE)
        while backend.ticks < target:
            errors = backend.errors
            events = backend.tick()
            if events:
                self._publish_status(events)
            if backend.errors != errors:
                self.get_logger().error(
                    f'simulation error, motors disabled and robot reset: {backend.last_error}')
            ticks = backend.ticks
            if ticks % self._ticks_per_marker == 0:
                s = backend.plant
                head, theta1 = s.head_point(), s.theta1()
                self._markers.capture(backend.t, head, theta1)
                if ticks % self._ticks_per_truth == 0:
                    self._publish_truth(head, theta1)
            if self._markers.pending:
                for frame in self._markers.due(backend.t):
                    self._publish_markers(frame)
            if ticks % self._ticks_per_telemetry == 0:
                self._publish_telemetry()
        self._publish_periodic()

    def _publish_periodic(self, force: bool = False) -> None:
        """Publish the batch, ``/clock`` and the backend state when due (wall time)."""
        now = time.monotonic()
        if force or now - self._batch_sent >= BATCH_PERIOD:
            batch = self._batcher.take()
            if batch is not None:
                self._batch_pub.publish(batch)
                self._batch_sent = now
        stamp = self._now()
        if self._clock_on and (force or now - self._clock_sent >= CLOCK_PERIOD):
            self._clock_msg.clock = stamp
            self._clock_pub.publish(self._clock_msg)
            self._clock_sent = now
        self._publish_state(stamp, force)

    def _publish_state(self, stamp: Time, force: bool = False) -> None:
        b = self._backend
        text = 'estop latched' if b.estopped else \
            'motors enabled' if b.enabled else 'motors disabled'
        self._state.update(BackendStatus(b.enabled, b.estopped, True, text,
                                         b.telemetry().bus_voltage), stamp, force)

    def _reanchor(self) -> None:
        self._anchor = (time.monotonic(), self._backend.ticks)
        self._anchor_ros = self.get_clock().now().nanoseconds

    def _stamp_at(self, t: float) -> Time:
        """Stamp for simulated time ``t``: itself with /clock, else the matching ROS time.

        In real-time mode the steps run in bursts (one timer callback per 5 ms); mapping sim
        time onto the anchor keeps the stamps evenly spaced at the telemetry rate.
        """
        if self._clock_on:
            return stamp_from_seconds(t)
        tick0 = self._anchor[1]
        return stamp_from_ns(
            self._anchor_ros + round((t - tick0 * self._backend.dt) / self._rtf * 1e9))

    def _now(self) -> Time:
        return self._stamp_at(self._backend.t)

    # Publishing

    def _publish_telemetry(self) -> None:
        tel = self._backend.telemetry()
        stamp = self._now()
        self._batcher.add(stamp.sec * 1_000_000_000 + stamp.nanosec, tel.gamma, tel.gamma_dot,
                          tel.tau, tel.current, tel.duty, tel.bus_voltage)
        # pre-serialised, as the driver does: rclpy's message conversion costs more than the DDS
        # write (trident_common.cdr)
        sec, nanosec = stamp.sec, stamp.nanosec
        self._joint_pub.publish(self._joint_cdr.encode(sec, nanosec, tel.gamma, tel.gamma_dot,
                                                       tel.tau))
        self._motor_pub.publish(self._motor_cdr.encode(sec, nanosec, tel.current, tel.duty,
                                                       tel.tau, tel.bus_voltage, tel.enabled,
                                                       tel.estop))

    def _publish_motor(self) -> None:
        """Publish the motor state at once (it changed), on motor_state and backend_state."""
        tel = self._backend.telemetry()
        msg = MotorState(enabled=tel.enabled, estop=tel.estop, bus_voltage=tel.bus_voltage)
        msg.header.stamp = self._now()
        self._motor_pub.publish(msg)
        self._publish_state(msg.header.stamp)

    def _publish_markers(self, frame: MarkerFrame) -> None:
        self._marker_pub.publish(self._marker_msg.build(frame, self._stamp_at(frame.t)))

    def _publish_truth(self, head: tuple[float, float], theta1: float) -> None:
        frame = head_in_wall(head[0], head[1], theta1, names.FRAME_HEAD_TRUTH,
                             self._frame_prefix)
        self._tf_pub.publish(tf_message([frame], self._now()))

    def _publish_status(self, events: list[StatusEvent]) -> None:
        for event in events:
            msg = PulseStatus(id=int(event.pulse_id) & 0xFFFFFFFF, state=int(event.state),
                              reason=event.reason)
            msg.header.stamp = self._stamp_at(event.t)
            self._status_pub.publish(msg)

    def _publish_diagnostics(self) -> None:
        b = self._backend
        wall0, tick0 = self._diag_mark
        now = time.monotonic()
        achieved = (b.ticks - tick0) * b.dt / max(now - wall0, 1e-9)
        self._diag_mark = (now, b.ticks)
        recent_error = b.errors != self._errors_seen
        self._errors_seen = b.errors
        if recent_error:
            level, text = DiagnosticStatus.ERROR, f'simulation error: {b.last_error}'
        elif self._rtf > 0 and achieved < 0.9 * self._rtf:
            level, text = DiagnosticStatus.WARN, (f'running at {achieved:.2f}x, below the '
                                                  f'requested {self._rtf:.2f}x')
        else:
            level, text = DiagnosticStatus.OK, f'simulating at {achieved:.1f}x real time'
        s = b.plant.state
        values = {
            'sim_time': f'{b.t:.3f}', 'real_time_factor': f'{achieved:.2f}',
            'real_time_factor_setpoint': f'{self._rtf:.2f}', 'phase': s.phase,
            'head_x': f'{s.head[0]:.4f}', 'head_y': f'{s.head[1]:.4f}',
            'motors_enabled': b.enabled, 'estop': b.estopped, 'pulses_queued': len(b),
            'pulses_done': b.pulses_done, 'simulation_errors': b.errors,
            'last_error': b.last_error, 'marker_frames': self._markers.frame_number,
            'marker_frames_dropped': self._markers.dropped, 'lag_resets': self._lags,
            'joint_stop': b.params.joint_stop,
            'joint_stop_contacts': b.plant.stop_stats.contacts,
            'joint_stop_max_penetration_rad': f'{b.plant.stop_stats.max_penetration:.4f}',
            'joint_stop_contact_time_s': f'{b.plant.stop_stats.contact_time:.4f}',
        }
        status = DiagnosticStatus(level=level, name='trident_sim: simulated robot',
                                  message=text, hardware_id='trident_sim',
                                  values=[KeyValue(key=k, value=str(v))
                                          for k, v in values.items()])
        array = DiagnosticArray(status=[status])
        array.header.stamp = self._now()
        self._diag_pub.publish(array)

    # Inputs

    def _on_pulse(self, msg: GaitPulse) -> None:
        self._publish_status([self._backend.submit(pulse_from_msg(msg))])

    def _on_enable(self, request: SetBool.Request, response: SetBool.Response
                   ) -> SetBool.Response:
        if request.data:
            self._backend.enable()
            response.message = 'motors enabled'
            self.get_logger().info('motors enabled')
        else:
            self._publish_status(self._backend.disable())
            response.message = 'motors disabled'
        response.success = True
        self._publish_motor()
        return response

    def _on_estop(self, _request: Trigger.Request, response: Trigger.Response
                  ) -> Trigger.Response:
        self._publish_status(self._backend.estop())
        self._publish_motor()
        self.get_logger().warning('estop latched')
        response.success, response.message = True, 'estop latched'
        return response

    def destroy_node(self) -> None:
        """Disable the motors (reported on motor_state while the context is still up)."""
        events = self._backend.disable('shutdown')
        if self.context.ok():  # after SIGINT/SIGTERM the context is already shut down
            self._publish_status(events)
            self._publish_motor()
            for pub in (self._motor_pub, self._status_pub, self._state.publisher):
                # let the last word reach readers
                pub.wait_for_all_acked(Duration(seconds=SHUTDOWN_ACK_TIMEOUT))
            self.get_logger().info('shutdown: motors disabled')
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Run the simulated robot until Ctrl-C / SIGTERM (both disable the motors first)."""
    # The context stays valid until destroy_node has reported the motors disabled (the
    # stepping timer wakes the executor every few ms, so the interrupt is seen promptly).
    return spin_node(SimNode, args, executor=EventsExecutor)
