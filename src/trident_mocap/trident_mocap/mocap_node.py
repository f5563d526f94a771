"""Live mocap ingestion: head pose in the wall frame, per-jump metrics and diagnostics.

Also TF: ``world -> wall`` on ``/tf_static`` (the wall this node maps the mocap data with) and
``wall -> <frame_prefix>head`` on ``/tf`` with the stamp of each head pose. The wall comes from
the packaged wall.yaml, or from ``wall_file`` (what ``calibrate_wall`` writes); ``wall_tilt``,
``wall_yaw`` and ``wall_origin`` given as parameters override it.

Every frame is kept (the metrics need each one), but the node wakes for the mocap frames, one
telemetry batch per batch period and its timers only; each processing pass publishes its head
poses one by one on ``trident/head_pose`` (recorders, viewers) and together on
``trident/head_pose_batch`` (the closed loop), so the control loop gets every new pose as soon
as it is computed, whatever backlog the metrics work through (docs/contract.md#batches).
"""
from __future__ import annotations

from dataclasses import replace
import math
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped, TransformStamped
from nav_msgs.msg import Path
import numpy as np
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.clock import Clock, ClockType
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from tf2_msgs.msg import TFMessage

from trident_common import names
from trident_common.frames import WALL_ORIGIN, WALL_TILT, WALL_YAW
from trident_common.robot import RobotFileError, Wall, load_wall
from trident_common_ros import qos
from trident_common_ros.convert import stamp_from_seconds
from trident_common_ros.parameters import ParameterError, declare_parameters
from trident_common_ros.shutdown import spin_node
from trident_description.frames import head_in_wall, wall_in_world
from trident_description.tf_convert import check_frame_prefix, fill, tf_message
from trident_mocap.live import LiveAnalyzer
from trident_mocap.markers import (
    LayoutLearner,
    MarkerConfig,
    MarkerError,
    head_from_markers,
    head_from_poses,
)
from trident_mocap.metrics import JumpRecord, MetricsError, MetricsParams
from trident_mocap.monitor import IngestMonitor
from trident_mocap.samples import (
    SampleError,
    frames_from_stamps,
    marker_sample,
    pose_sample,
    stack_markers,
    telemetry_chunk,
)
from trident_msgs.msg import JumpMetrics, MarkerSet, TelemetryBatch

INPUTS = {'markers': (MarkerSet, names.MOCAP_MARKERS),
          'pose': (PoseStamped, names.MOCAP_POSE),
          'transform': (TransformStamped, names.MOCAP_TRANSFORM)}
_DEFAULTS = MetricsParams()
KEEP_TIME = 20.0  # [s] head samples kept while no jump completes (bounds the detection cost)
_MARKER_DEFAULTS = MarkerConfig()


def _range(lo: float, hi: float) -> dict[str, Any]:
    return {'floating_point_range': [FloatingPointRange(from_value=lo, to_value=hi)]}


def _irange(lo: int, hi: int) -> dict[str, Any]:
    return {'integer_range': [IntegerRange(from_value=lo, to_value=hi, step=1)]}


# name: (default, description, extra descriptor fields); read_only ones are fixed at start.
PARAMETERS: dict[str, tuple[Any, str, dict[str, Any]]] = {
    'input_type': ('markers', 'markers (trident_msgs/MarkerSet) | pose '
                   '(geometry_msgs/PoseStamped) | transform (geometry_msgs/TransformStamped)',
                   {'read_only': True}),
    'input_topic': ('', 'input topic; empty = the default for input_type', {'read_only': True}),
    'use_telemetry': (True, "use the backend's trident/telemetry_batch for the motor work",
                      {'read_only': True}),
    'process_rate': (20.0, '[Hz] rate of the head-pose processing timer (and of the '
                     'head-pose batches)',
                     {'read_only': True, **_range(1.0, 1000.0)}),
    'metrics_rate': (10.0, '[Hz] rate of the jump detection timer',
                     {'read_only': True, **_range(0.1, 100.0)}),
    'expected_rate': (100.0, '[Hz] expected mocap frame rate (diagnostics; frame numbers of '
                      'pose inputs)', _range(1.0, 10000.0)),
    'units': ('m', 'length unit of the input positions: m or mm', {}),
    'wall_file': ('', "a wall file (wall.yaml's format, e.g. from calibrate_wall) for the "
                  "wall_* defaults; '' = the packaged wall.yaml", {'read_only': True}),
    'wall_tilt': (WALL_TILT, '[rad] wall tilt from vertical', _range(0.0, 1.5)),
    'wall_yaw': (WALL_YAW, '[rad] wall +x from world +x about world z', _range(-math.pi, math.pi)),
    'wall_origin': (list(WALL_ORIGIN), '[m] wall origin in the mocap world frame (x, y, z)', {}),
    'frame_prefix': ('', "prefix of this robot's frame ids, e.g. 'r1/' (wall -> r1/head)",
                     {'read_only': True}),
    'head_markers': (list(_MARKER_DEFAULTS.head_markers), 'labels whose centroid is the head',
                     {}),
    'heading_markers': (list(_MARKER_DEFAULTS.heading_markers), 'labels (front, back) whose '
                        'direction is the heading', {}),
    'head_offset': ([0.0, 0.0, 0.0], '[m] head point from the centroid / rigid-body origin, in '
                    'the head frame (along, across, out of wall)', {}),
    'max_gap': (_MARKER_DEFAULTS.max_gap, '[frames] longest gap interpolated', _irange(0, 1000)),
    'min_markers': (_MARKER_DEFAULTS.min_markers, 'head markers needed to fit the head point '
                    'when some are occluded', _irange(2, 100)),
    'total_mass': (_DEFAULTS.total_mass, '[kg] robot mass M in M g dy / W', _range(1e-3, 100.0)),
    'k_t': (_DEFAULTS.k_t, '[N*m/A] torque constant', _range(0.0, 100.0)),
    'gear_ratio': (_DEFAULTS.gear_ratio, '[-] k_t * gear_ratio = joint-side torque constant '
                   '(1 if k_t is joint-side)', _range(1e-3, 10000.0)),
    'power_source': (_DEFAULTS.power_source, 'motor power from: auto | current | torque', {}),
    'hold_frames': (_DEFAULTS.hold_frames, '[frames] window of a stance hold', _irange(2, 100)),
    'hold_tolerance': (_DEFAULTS.hold_tolerance, '[m] span of a stance hold', _range(1e-5, 0.1)),
    'min_jump': (_DEFAULTS.min_jump, '[m] rise that makes a motion a jump', _range(1e-4, 1.0)),
    'settle_time': (_DEFAULTS.settle_time, '[s] after the apex, where the net rise is measured',
                    _range(0.01, 10.0)),
    'vertical_threshold': (_DEFAULTS.vertical_threshold, '[m] |lateral| below this: vertical',
                           _range(0.0, 1.0)),
    'max_gap_frames': (_DEFAULTS.max_gap_frames, '[frames] more gap frames in a jump: flagged '
                       'invalid', _irange(0, 100000)),
}


def _configs(values: dict[str, Any]) -> tuple[MarkerConfig, MetricsParams]:
    """Build the core configuration from parameter values (raises on bad values)."""
    if values['input_type'] not in INPUTS:
        raise MarkerError(f"input_type {values['input_type']!r}: expected one of "
                          f'{sorted(INPUTS)}')
    for key in ('wall_origin', 'head_offset'):
        if len(values[key]) != 3 or not all(map(math.isfinite, values[key])):
            raise MarkerError(f'{key} {list(values[key])}: expected 3 finite numbers [m]')
    marker = MarkerConfig(units=values['units'], alpha=values['wall_tilt'],
                          origin=tuple(values['wall_origin']), yaw=values['wall_yaw'],
                          head_markers=tuple(values['head_markers']),
                          head_offset=tuple(values['head_offset']),
                          heading_markers=tuple(values['heading_markers']),
                          max_gap=values['max_gap'], min_markers=values['min_markers'])
    metrics = replace(_DEFAULTS, **{k: values[k] for k in (
        'total_mass', 'k_t', 'gear_ratio', 'power_source', 'hold_frames', 'hold_tolerance',
        'min_jump', 'settle_time', 'vertical_threshold', 'max_gap_frames')})
    return marker, metrics


def jump_to_msg(jump: JumpRecord, stamp: Any) -> JumpMetrics:
    """Fill a JumpMetrics message from a core jump record."""
    msg = JumpMetrics()
    msg.header.stamp = stamp
    msg.header.frame_id = names.FRAME_WALL
    msg.jump_index = jump.index
    msg.direction = int(jump.direction)
    for field in ('start_time', 'apex_rise', 'net_rise', 'lateral_displacement', 'slip',
                  'stance_duration', 'flight_duration', 'duration', 'motor_work', 'efficiency',
                  'specific_resistance'):
        setattr(msg, field, float(getattr(jump, field)))
    msg.gap_frames = jump.gap_frames
    msg.valid = jump.valid
    return msg


class MocapNode(Node):
    """Convert mocap input to /trident/head_pose and /trident/jump_metrics, with diagnostics."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('mocap_node', **kwargs)
        table = {name: (default, ParameterDescriptor(description=text, **extra))
                 for name, (default, text, extra) in PARAMETERS.items()}
        wall_file = declare_parameters(self, {'wall_file': table.pop('wall_file')})['wall_file']
        if wall_file:  # the file's wall becomes the default of the wall_* parameters
            try:
                wall = load_wall(wall_file)
            except RobotFileError as err:
                raise ParameterError(f'wall_file: {err}') from None
            for name, value in (('wall_tilt', wall.tilt), ('wall_yaw', wall.yaw),
                                ('wall_origin', list(wall.origin))):
                table[name] = (value, table[name][1])
        self._values = {'wall_file': wall_file, **declare_parameters(self, table)}
        self.frame_prefix = check_frame_prefix(self._values['frame_prefix'])
        try:
            self.marker_config, self.metrics_params = _configs(self._values)
        except (MarkerError, MetricsError) as err:  # e.g. input_type: vrpn
            raise ParameterError(str(err)) from None
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.input_type = self._values['input_type']
        self.analyzer = LiveAnalyzer(self.metrics_params, self.marker_config.max_gap,
                                     keep_time=KEEP_TIME)
        self.layout = LayoutLearner()  # head-marker layout, learned from the first frames
        self.monitor = IngestMonitor(self._values['expected_rate'])
        self._pending: list[Any] = []
        self._telemetry: list[TelemetryBatch] = []
        self._t0: float | None = None
        self._last_report = self.get_clock().now()

        msg_type, default_topic = INPUTS[self.input_type]
        self.input_topic = self._values['input_topic'] or default_topic
        self.create_subscription(msg_type, self.input_topic, self._on_input, qos.MEASUREMENT)
        if self._values['use_telemetry']:
            self.create_subscription(TelemetryBatch, names.TELEMETRY_BATCH,
                                     self._telemetry.append, qos.BATCH_LISTENER)
        self.pose_pub = self.create_publisher(PoseStamped, names.HEAD_POSE, qos.TELEMETRY)
        self.batch_pub = self.create_publisher(Path, names.HEAD_POSE_BATCH, qos.BATCH)
        self.metrics_pub = self.create_publisher(JumpMetrics, names.JUMP_METRICS, qos.EVENTS)
        self.diag_pub = self.create_publisher(DiagnosticArray, names.DIAGNOSTICS,
                                              qos.DIAGNOSTICS)
        self.tf_pub = self.create_publisher(TFMessage, names.TF, qos.TF)
        self.tf_static_pub = self.create_publisher(TFMessage, names.TF_STATIC, qos.TF_STATIC)
        self._publish_wall()
        # Steady: poses go out at process_rate of wall time, however often /clock comes (a sim
        # sends it 10 times a wall second) or whether it stops (a paused replay).
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(1.0 / self._values['process_rate'], self._process, clock=steady)
        self.create_timer(1.0 / self._values['metrics_rate'], self._detect, clock=steady)
        self.create_timer(1.0, self._report)
        self.get_logger().info(f'mocap_node: {self.input_type} on {self.input_topic}, units '
                               f'{self.marker_config.units}, publishing '
                               f'{self.resolve_topic_name(names.HEAD_POSE)}')

    # Parameters -----------------------------------------------------------------------------
    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        values = dict(self._values)
        values.update({p.name: p.value for p in params})
        try:
            marker, metrics = _configs(values)
        except (MarkerError, MetricsError, TypeError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self._values = values
        self.marker_config, self.metrics_params = marker, metrics
        self.analyzer.params = metrics
        self.analyzer.max_gap = marker.max_gap
        self.monitor.expected_rate = values['expected_rate']
        if {p.name for p in params} & {'wall_tilt', 'wall_yaw', 'wall_origin'}:
            self._publish_wall()
        return SetParametersResult(successful=True)

    def _publish_wall(self) -> None:
        wall = Wall(self.marker_config.alpha, tuple(self.marker_config.origin),
                    self.marker_config.yaw)
        self.tf_static_pub.publish(tf_message([wall_in_world(wall)],
                                              self.get_clock().now().to_msg()))

    # Callbacks store ------------------------------------------------------------------------
    def _received(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_input(self, msg: Any) -> None:
        try:
            sample = marker_sample(msg) if self.input_type == 'markers' else pose_sample(msg)
        except SampleError as exc:
            self.monitor.error(str(exc))
            self.get_logger().warning(f'mocap input rejected: {exc}', throttle_duration_sec=5.0)
            return
        received = self._received()
        if self.input_type == 'markers':
            if sample.stamp == 0.0:  # an unstamped driver: the receive time is the best guess
                sample.stamp = received
            self.monitor.frame(sample.frame, sample.stamp, received,
                               len(sample.names), int(np.count_nonzero(~sample.visible)))
        else:
            stamp, pos = sample[0] or received, sample[1]
            sample = (stamp, *sample[1:])
            if self._t0 is None:
                self._t0 = stamp
            frame = int(frames_from_stamps([stamp], self._values['expected_rate'], self._t0)[0])
            seen = bool(np.isfinite(pos).all() and (pos != 0.0).any())
            self.monitor.frame(frame, stamp, received, 1, 0 if seen else 1)
        self._pending.append(sample)

    # Timers compute -------------------------------------------------------------------------
    def _process(self) -> None:
        pending, self._pending = self._pending, []
        batches, self._telemetry[:] = list(self._telemetry), []
        for msg in batches:
            try:
                c = telemetry_chunk(msg)
            except SampleError as exc:
                self.monitor.error(str(exc))
                self.get_logger().warning(f'telemetry batch rejected: {exc}',
                                          throttle_duration_sec=5.0)
                continue
            self.analyzer.add_telemetry(c.t, c.gamma, c.gamma_dot, c.effort, c.current)
        if not pending:
            return
        try:
            frames, stamps, xy, heading = self._convert(pending)
        except MarkerError as exc:
            self.monitor.error(str(exc))
            self.get_logger().error(f'mocap input rejected: {exc}', throttle_duration_sec=5.0)
            return
        restarts = self.analyzer.restarts
        self.analyzer.add_head(frames, stamps, xy, heading)
        if self.analyzer.restarts != restarts:
            self.get_logger().warning('mocap frame numbers jumped (a restarted capture?): '
                                      'jump detection starts over')
        self._publish_poses(stamps, xy, heading)

    def _detect(self) -> None:
        try:
            jumps = self.analyzer.update()
        except (MetricsError, MarkerError) as exc:
            self.monitor.error(str(exc))
            self.get_logger().error(f'jump metrics: {exc}', throttle_duration_sec=5.0)
            return
        for jump in jumps:
            self.metrics_pub.publish(jump_to_msg(jump, self.get_clock().now().to_msg()))
            self.monitor.total['jumps'] += 1
            self.get_logger().info(
                f'jump {jump.index} {jump.direction.name.lower()}: rise '
                f'{1000 * jump.apex_rise:.1f} mm, net {1000 * jump.net_rise:.1f} mm, lateral '
                f'{1000 * jump.lateral_displacement:.1f} mm, gaps {jump.gap_frames}'
                + ('' if jump.valid else ' (flagged)'))

    def _convert(self, pending: list[Any]) -> tuple[np.ndarray, ...]:
        """Turn pending samples into frames, stamps, head xy and heading."""
        if self.input_type == 'markers':
            frames, stamps, pos, labels = stack_markers(pending)
            xy, heading = head_from_markers(pos, labels, self.marker_config, self.layout)
            return frames, stamps, xy, heading
        stamps = np.array([s[0] for s in pending])
        frames = frames_from_stamps(stamps, self._values['expected_rate'], self._t0)
        xy, heading = head_from_poses(np.array([s[1] for s in pending]),
                                      np.array([s[2] for s in pending]), self.marker_config)
        return frames, stamps, xy, heading

    def _publish_poses(self, stamps: np.ndarray, xy: np.ndarray, heading: np.ndarray) -> None:
        order = np.argsort(stamps, kind='stable')
        tf = TFMessage()
        batch = Path()
        batch.header.frame_id = names.FRAME_WALL
        for i in order:
            if not (np.isfinite(xy[i]).all() and math.isfinite(heading[i])):
                continue  # occluded: no pose rather than an invented one
            msg = PoseStamped()
            msg.header.stamp = stamp_from_seconds(float(stamps[i]))
            msg.header.frame_id = names.FRAME_WALL
            msg.pose.position.x = float(xy[i, 0])
            msg.pose.position.y = float(xy[i, 1])
            msg.pose.orientation.z = math.sin(0.5 * float(heading[i]))
            msg.pose.orientation.w = math.cos(0.5 * float(heading[i]))
            self.pose_pub.publish(msg)
            batch.poses.append(msg)
            frame = head_in_wall(float(xy[i, 0]), float(xy[i, 1]), float(heading[i]),
                                 prefix=self.frame_prefix)
            tf.transforms.append(fill(TransformStamped(), frame, msg.header.stamp))
        if tf.transforms:
            self.tf_pub.publish(tf)
            batch.header.stamp = batch.poses[-1].header.stamp
            self.batch_pub.publish(batch)

    def _report(self) -> None:
        now = self.get_clock().now()
        period = (now - self._last_report).nanoseconds * 1e-9
        self._last_report = now
        health = self.monitor.report(period if period > 0 else 1.0)
        status = DiagnosticStatus(level=bytes([int(health.level)]),
                                  name='trident_mocap: mocap_node', message=health.message,
                                  hardware_id=f'mocap {self.input_type} {self.input_topic}')
        status.values = [KeyValue(key=k, value=v) for k, v in health.values.items()]
        array = DiagnosticArray(status=[status])
        array.header.stamp = now.to_msg()
        self.diag_pub.publish(array)


def main(args: list[str] | None = None) -> int:
    """Run the mocap node until Ctrl-C / SIGTERM."""
    # Only plain callbacks, 100 Hz markers and 20 Hz batches: rclpy's events executor takes
    # about half the CPU of the stock one here, which a loaded or stalled mocap node needs to
    # keep up (bench/bench_steer_robustness.py, mocap_node stalled 0.7 s a second).
    return spin_node(MocapNode, args, executor=EventsExecutor)
