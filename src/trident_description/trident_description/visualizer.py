"""``visualizer``: wall, head trail, steer goal, obstacles and plan as a MarkerArray.

Subscribes to ``/trident/head_pose_batch`` (trail: the head poses in 20 Hz batches, so the node
wakes 20 times a second, not 100; docs/contract.md#batches), ``/trident/gait_state`` (label) and
``/trident/steer_plan`` (goal, obstacles, planned waypoints); a 5 Hz timer publishes
``/trident/visualization`` (visualization_msgs/MarkerArray, frame ``wall``), with a DELETE for
each marker no longer drawn (a finished goal's); not DELETEALL, which would also wipe another
robot's markers in the same display. The drawing: :func:`trident_description.scene.build_markers`.
"""
from __future__ import annotations

from geometry_msgs.msg import Point
from nav_msgs.msg import Path
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from visualization_msgs.msg import Marker, MarkerArray

from trident_common import names
from trident_common_ros import qos
from trident_description.node_main import run
from trident_description.scene import (
    Box,
    MarkerSpec,
    Plan,
    Scene,
    Trail,
    build_markers,
    wall_extent,
)
from trident_description.tf_convert import FramePrefixError, check_frame_prefix
from trident_msgs.msg import GaitState, SteerPlan

MARKERS_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


def plan_from_msg(msg: SteerPlan) -> Plan | None:
    """Return the core plan of a SteerPlan message (None when no goal is active)."""
    if not msg.active:
        return None
    return Plan((msg.target.x, msg.target.y), msg.tolerance,
                tuple(Box(o.x_min, o.y_min, o.x_max, o.y_max) for o in msg.obstacles),
                tuple((p.x, p.y) for p in msg.waypoints))


def marker_msg(spec: MarkerSpec, stamp: object) -> Marker:
    """Return the Marker message of ``spec``."""
    m = Marker(ns=spec.ns, id=spec.id, type=int(spec.kind), action=Marker.ADD, text=spec.text)
    m.header.stamp = stamp
    m.header.frame_id = spec.frame
    m.pose.position.x, m.pose.position.y, m.pose.position.z = spec.position
    m.pose.orientation.w = 1.0
    m.scale.x, m.scale.y, m.scale.z = spec.scale
    m.color.r, m.color.g, m.color.b, m.color.a = spec.color
    m.points = [Point(x=x, y=y, z=z) for x, y, z in spec.points]
    return m


class Visualizer(Node):
    """Draw what the robot does and what it is asked to do."""

    def __init__(self, **kwargs: object) -> None:
        super().__init__('visualizer', **kwargs)
        self.declare_parameter('rate', 5.0, ParameterDescriptor(
            description='[Hz] MarkerArray rate', read_only=True, floating_point_range=[
                FloatingPointRange(from_value=0.1, to_value=50.0)]))
        self.declare_parameter('trail_length', 2000, ParameterDescriptor(
            description='head trail points kept', read_only=True))
        self.declare_parameter('frame_prefix', '', ParameterDescriptor(
            description="this robot's frame prefix, also its marker namespace prefix",
            read_only=True))
        g = self.get_parameter
        self.prefix = check_frame_prefix(g('frame_prefix').value)
        self.trail = Trail(length=max(2, g('trail_length').value))
        self.head: tuple[float, float] | None = None
        self.plan: Plan | None = None
        self.label = ''
        self._shown: set[tuple[str, int]] = set()
        self.create_subscription(Path, names.HEAD_POSE_BATCH, self._on_poses,
                                 qos.BATCH_LISTENER)
        self.create_subscription(GaitState, names.GAIT_STATE, self._on_state, qos.EVENTS)
        self.create_subscription(SteerPlan, names.STEER_PLAN, self._on_plan, qos.EVENTS)
        self._pub = self.create_publisher(MarkerArray, names.VISUALIZATION, MARKERS_QOS)
        self.create_timer(1.0 / g('rate').value, self._publish)

    def _on_poses(self, batch: Path) -> None:
        for msg in batch.poses:
            x, y = msg.pose.position.x, msg.pose.position.y
            self.trail.add(x, y)
            self.head = (x, y)

    def _on_state(self, msg: GaitState) -> None:
        self.label = msg.mode if msg.mode == 'idle' else f'{msg.mode}: {msg.segment}'

    def _on_plan(self, msg: SteerPlan) -> None:
        self.plan = plan_from_msg(msg)

    def scene(self) -> Scene:
        """Return what is drawn now."""
        points = list(self.trail.points)
        if self.plan is not None:
            points += [self.plan.target, *self.plan.waypoints]
            points += [(b.x_min, b.y_min) for b in self.plan.obstacles]
            points += [(b.x_max, b.y_max) for b in self.plan.obstacles]
        return Scene(wall_extent(points), tuple(self.trail.points), self.head, self.plan,
                     self.label, self.prefix)

    def _publish(self) -> None:
        stamp = self.get_clock().now().to_msg()
        specs = build_markers(self.scene())
        shown = {(s.ns, s.id) for s in specs}
        gone = [Marker(ns=ns, id=i, action=Marker.DELETE) for ns, i in self._shown - shown]
        self._shown = shown
        for m in gone:
            m.header.stamp, m.header.frame_id = stamp, names.FRAME_WALL
        self._pub.publish(MarkerArray(markers=[*gone, *(marker_msg(s, stamp) for s in specs)]))


def main(args: list[str] | None = None) -> int:
    """Run the visualizer; refuse a bad frame_prefix at start-up (exit 2)."""
    return run(Visualizer, (FramePrefixError,), args)
