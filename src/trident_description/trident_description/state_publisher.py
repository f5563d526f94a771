"""``state_publisher``: robot_state_publisher's job where it is not installed.

Publishes the URDF on ``robot_description`` (std_msgs/String, reliable, transient local), the
fixed joints once on ``/tf_static`` and the movable joints on ``/tf`` from ``/joint_states``, with
its stamp, at most ``publish_frequency`` per second of stamps (as robot_state_publisher), all
frame ids prefixed by ``frame_prefix``. Parameters: ``robot_description`` (a URDF; empty =
generated from the robot file and ``robot_overlays``), ``robot_overlays`` (robot-file
overlays), ``frame_prefix`` (e.g. ``r1/``), ``publish_frequency`` [Hz].
"""
from __future__ import annotations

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

WARN_PERIOD = 5.0  # [s] at most one warning per kind of bad joint_states message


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
        g = self.get_parameter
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
        self.create_subscription(JointState, names.JOINT_STATES, self._on_joints,
                                 qos.TELEMETRY)
        self.get_logger().info(
            f'robot {model.name!r} from {self.description.source}: {len(model.links)} links, '
            f'movable joints {", ".join(sorted(self._movable))}; frame_prefix '
            f'{self.prefix!r}')

    def _warn(self, kind: str, text: str) -> None:
        now = self.get_clock().now().nanoseconds * 1e-9
        if now - self._warned.get(kind, -math.inf) >= WARN_PERIOD:
            self._warned[kind] = now
            self.get_logger().warning(text)

    def _on_joints(self, msg: JointState) -> None:
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        if self._last_stamp is not None and 0 <= stamp - self._last_stamp < self._min_period:
            return  # a stamp going back (a replay, a reset sim) starts over
        if len(msg.name) != len(msg.position):
            self._warn('size', f'{names.JOINT_STATES}: {len(msg.name)} names but '
                       f'{len(msg.position)} positions; message ignored')
            return
        positions = {}
        for name, value in zip(msg.name, msg.position, strict=True):
            if name not in self._movable:
                continue
            if not math.isfinite(value):
                self._warn('nan', f'{names.JOINT_STATES}: {name} = {value}; joint skipped')
                continue
            positions[name] = value
        frames = moving_transforms(self.description.model, positions, self.prefix)
        if not frames:
            return
        transforms = self._tf.transforms
        while len(transforms) < len(frames):
            transforms.append(TransformStamped())
        del transforms[len(frames):]
        for out, frame in zip(transforms, frames, strict=True):
            fill(out, frame, msg.header.stamp)
        self._tf_pub.publish(self._tf)
        self._last_stamp = stamp


def main(args: list[str] | None = None) -> int:
    """Run the state publisher; refuse a bad description at start-up (exit 2)."""
    return run(StatePublisher, (DescriptionError,), args)
