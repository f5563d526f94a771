"""Forward kinematics of a URDF tree: the transforms a state publisher sends (pure math).

A :class:`Transform` maps child-frame points into the parent frame, ``p_parent = R p_child + t``,
with the rotation as a unit quaternion (x, y, z, w) as in geometry_msgs. A joint's transform is
its fixed origin followed by the motion about (revolute, continuous) or along (prismatic) its
axis, as robot_state_publisher computes it.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
import math

from trident_description.urdf import UrdfJoint, UrdfModel

Quaternion = tuple[float, float, float, float]  # (x, y, z, w)
Vector = tuple[float, float, float]


def quat_multiply(a: Quaternion, b: Quaternion) -> Quaternion:
    """Return the Hamilton product ``a * b`` (apply ``b`` first, then ``a``)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz)


def quat_from_axis_angle(axis: Vector, angle: float) -> Quaternion:
    """Return the rotation by ``angle`` [rad] about the unit ``axis``."""
    s = math.sin(0.5 * angle)
    return (axis[0] * s, axis[1] * s, axis[2] * s, math.cos(0.5 * angle))


def quat_from_rpy(roll: float, pitch: float, yaw: float) -> Quaternion:
    """Return URDF's fixed-axis roll-pitch-yaw (R = Rz(yaw) Ry(pitch) Rx(roll))."""
    q = quat_from_axis_angle((1.0, 0.0, 0.0), roll)
    q = quat_multiply(quat_from_axis_angle((0.0, 1.0, 0.0), pitch), q)
    return quat_multiply(quat_from_axis_angle((0.0, 0.0, 1.0), yaw), q)


def rotate(q: Quaternion, v: Vector) -> Vector:
    """Return ``v`` rotated by the unit quaternion ``q``."""
    x, y, z, _ = quat_multiply(quat_multiply(q, (v[0], v[1], v[2], 0.0)),
                               (-q[0], -q[1], -q[2], q[3]))
    return (x, y, z)


@dataclass(frozen=True)
class Transform:
    """Child frame in the parent frame: translation [m] and unit quaternion (x, y, z, w)."""

    translation: Vector = (0.0, 0.0, 0.0)
    rotation: Quaternion = (0.0, 0.0, 0.0, 1.0)

    def __matmul__(self, other: Transform) -> Transform:
        """Compose: ``(a @ b)`` maps b's child frame into a's parent frame."""
        t = rotate(self.rotation, other.translation)
        return Transform((self.translation[0] + t[0], self.translation[1] + t[1],
                          self.translation[2] + t[2]),
                         quat_multiply(self.rotation, other.rotation))

    def apply(self, point: Vector) -> Vector:
        """Map a child-frame point into the parent frame [m]."""
        r = rotate(self.rotation, point)
        return (r[0] + self.translation[0], r[1] + self.translation[1],
                r[2] + self.translation[2])


def joint_transform(joint: UrdfJoint, position: float = 0.0) -> Transform:
    """Return the child link in the parent link at joint ``position`` [rad or m]."""
    origin = Transform(joint.xyz, quat_from_rpy(*joint.rpy))
    if joint.type in ('revolute', 'continuous'):
        return origin @ Transform(rotation=quat_from_axis_angle(joint.axis, position))
    if joint.type == 'prismatic':
        return origin @ Transform(tuple(a * position for a in joint.axis))
    return origin


def link_poses(model: UrdfModel, positions: Mapping[str, float]) -> dict[str, Transform]:
    """Return every link's pose in the root frame; joints missing from ``positions`` at 0."""
    poses = {model.root: Transform()}
    for joint in model.joints:
        poses[joint.child] = poses[joint.parent] @ joint_transform(
            joint, positions.get(joint.name, 0.0))
    return poses
