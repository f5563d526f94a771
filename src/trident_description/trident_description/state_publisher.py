"""``state_publisher``: robot_state_publisher's job where it is not installed.

Publishes the URDF on ``robot_description`` (std_msgs/String, reliable, transient local), the
fixed joints once on ``/tf_static`` and the movable joints on ``/tf`` from ``/joint_states``, with
its stamp, at most ``publish_frequency`` per second of stamps (as robot_state_publisher), all
frame ids prefixed by ``frame_prefix``. Parameters: ``robot_description`` (a URDF; empty =
generated from the robot file and ``robot_overlays``), ``robot_overlays`` (robot-file
overlays), ``frame_prefix`` (e.g. ``r1/``), ``publish_frequency`` [Hz], ``joint_input``.

With ``joint_input: telemetry_batch`` (what the bringup runs) the joints come from the
backend's ``trident/telemetry_batch`` instead: the same samples 20 times a second, so the node
wakes 20 times a second rather than once per 200-1000 Hz sample, and each ``/tf`` message holds
the samples of one batch at most ``publish_frequency`` apart (docs/contract.md#batches).
``joint_states`` serves any other source (a bag replay, another driver).
"""
from __future__ import annotations

from collections.abc import Sequence
import math

from geometry_msgs.msg import TransformStamped
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage

from trident_common import names
from trident_common_ros import qos
from trident_description.description import DescriptionError, load_description
from trident_description.frames import moving_transforms, static_transforms
from trident_description.node_main import run
from trident_description.tf_convert import (
    FramePrefixError,
    check_frame_prefix,
    fill,
    tf_message,
)
from trident_msgs.msg import TelemetryBatch

WARN_PERIOD = 5.0  # [s] at most one warning per kind of bad joint_states message
JOINT_INPUTS = ('joint_states', 'telemetry_batch')


class StatePublisher(Node):
    """Serve the robot description and the TF of its joints."""

    def __init__(self, **kwargs: object) -> None:
        super().__init__('state_publisher', **kwargs)
        self.declare_parameter('robot_description', '', ParameterDescriptor(
            description='URDF text; empty = generated from the robot file', read_only=True))
        self.declare_parameter('robot_overlays', [''], ParameterDescriptor(
            description='robot-file overlays (partial robot.yaml) when generating',
            read_only=True))
        self.declare_parameter('frame_prefix', '', ParameterDescriptor(
            description="prefix of every frame id of this robot, e.g. 'r1/'", read_only=True))
        self.declare_parameter('publish_frequency', 50.0, ParameterDescriptor(
            description='[Hz] most /tf messages per second of joint_states stamps (the '
            'backends publish 200 Hz; 1000 = every message)', read_only=True,
            floating_point_range=[FloatingPointRange(from_value=1.0, to_value=1000.0)]))
        self.declare_parameter('joint_input', 'joint_states', ParameterDescriptor(
            description='where the joints come from: joint_states (sensor_msgs/JointState, '
            'as robot_state_publisher) or telemetry_batch (trident_msgs/TelemetryBatch, '
            'the same samples in 20 Hz batches)', read_only=True))
        g = self.get_parameter
        joint_input = g('joint_input').value
        if joint_input not in JOINT_INPUTS:
            raise DescriptionError(f'joint_input {joint_input!r}: expected one of '
                                   f'{", ".join(JOINT_INPUTS)}')
        self._min_period = round(1e9 / g('publish_frequency').value)  # [ns]
        self._last_stamp: int | None = None
        overlays = [p for p in g('robot_overlays').value if p]
        self.description = load_description(g('robot_description').value, overlays)
        try:
            self.prefix = check_frame_prefix(g('frame_prefix').value)
        except FramePrefixError as exc:
            raise DescriptionError(str(exc)) from None
        model = self.description.model
        self._movable = {j.name for j in model.movable_joints}
        self._warned: dict[str, float] = {}
        self._tf = TFMessage()
        self._description_pub = self.create_publisher(String, names.ROBOT_DESCRIPTION,
                                                      qos.LATCHED)
        self._static_pub = self.create_publisher(TFMessage, names.TF_STATIC, qos.TF_STATIC)
        self._tf_pub = self.create_publisher(TFMessage, names.TF, qos.TF)
        self._description_pub.publish(String(data=self.description.urdf))
        self._static_pub.publish(tf_message(static_transforms(model, self.prefix),
                                            self.get_clock().now().to_msg()))
        if joint_input == 'joint_states':
            self.create_subscription(JointState, names.JOINT_STATES, self._on_joints,
                                     qos.TELEMETRY)
        else:
            self.create_subscription(TelemetryBatch, names.TELEMETRY_BATCH, self._on_batch,
                                     qos.BATCH_LISTENER)
        self.get_logger().info(
            f'robot {model.name!r} from {self.description.source}: {len(model.links)} links, '
            f'movable joints {", ".join(sorted(self._movable))}; frame_prefix '
            f'{self.prefix!r}')

    def _warn(self, kind: str, text: str) -> None:
        now = self.get_clock().now().nanoseconds * 1e-9
        if now - self._warned.get(kind, -math.inf) >= WARN_PERIOD:
            self._warned[kind] = now
            self.get_logger().warning(text)

    def _due(self, stamp: object) -> bool:
        """Return True if a sample stamped ``stamp`` is due on /tf (and count it as sent)."""
        ns = stamp.sec * 1_000_000_000 + stamp.nanosec
        if self._last_stamp is not None and 0 <= ns - self._last_stamp < self._min_period:
            return False  # a stamp going back (a replay, a reset sim) starts over
        self._last_stamp = ns
        return True

    def _frames(self, topic: str, joints: Sequence[str], values: Sequence[float]) -> list:
        positions = {}
        for name, value in zip(joints, values, strict=True):
            if name not in self._movable:
                continue
            if not math.isfinite(value):
                self._warn('nan', f'{topic}: {name} = {value}; joint skipped')
                continue
            positions[name] = value
        return moving_transforms(self.description.model, positions, self.prefix)

    def _publish(self, samples: list[tuple[object, list]]) -> None:
        """Publish the frames of each (stamp, frames) sample in one /tf message."""
        count = sum(len(frames) for _stamp, frames in samples)
        if not count:
            return
        transforms = self._tf.transforms
        while len(transforms) < count:
            transforms.append(TransformStamped())
        del transforms[count:]
        out = iter(transforms)
        for stamp, frames in samples:
            for frame in frames:
                fill(next(out), frame, stamp)
        self._tf_pub.publish(self._tf)

    def _on_joints(self, msg: JointState) -> None:
        if len(msg.name) != len(msg.position):
            self._warn('size', f'{names.JOINT_STATES}: {len(msg.name)} names but '
                       f'{len(msg.position)} positions; message ignored')
            return
        stamp = msg.header.stamp
        if self._due(stamp):
            self._publish([(stamp, self._frames(names.JOINT_STATES, msg.name, msg.position))])

    def _on_batch(self, msg: TelemetryBatch) -> None:
        joints = names.JOINT_NAMES
        if len(msg.position) != len(joints) * len(msg.stamps):
            self._warn('size', f'{names.TELEMETRY_BATCH}: {len(msg.position)} positions for '
                       f'{len(msg.stamps)} samples of {len(joints)} joints; batch ignored')
            return
        position = msg.position
        samples = []
        for i, stamp in enumerate(msg.stamps):
            if self._due(stamp):
                values = position[len(joints) * i:len(joints) * (i + 1)]
                samples.append((stamp, self._frames(names.TELEMETRY_BATCH, joints, values)))
        self._publish(samples)


def main(args: list[str] | None = None) -> int:
    """Run the state publisher; refuse a bad description at start-up (exit 2)."""
    return run(StatePublisher, (DescriptionError,), args)
