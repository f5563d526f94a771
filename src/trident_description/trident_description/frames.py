"""The transforms the Trident nodes broadcast, as plain data (pure: no rclpy, no messages).

A :class:`FrameTransform` is one edge of the TF tree: the child frame's pose in the parent frame,
the frame ids already carrying the robot's ``frame_prefix`` (robot_state_publisher's rule:
``prefix + name``, the shared ``world`` and ``wall`` frames never prefixed).
"""
from __future__ import annotations

from dataclasses import dataclass
import math

from trident_common import names
from trident_common.robot import Wall
from trident_description.kinematics import Transform, joint_transform
from trident_description.urdf import UrdfModel


@dataclass(frozen=True)
class FrameTransform:
    """``child`` in ``parent``: translation [m], rotation (x, y, z, w)."""

    parent: str
    child: str
    transform: Transform


def prefixed(prefix: str, frame: str) -> str:
    """Return ``frame`` with the robot's ``prefix`` (e.g. ``'r1/'``), as robot_state_publisher."""
    return prefix + frame


def static_transforms(model: UrdfModel, prefix: str = '') -> list[FrameTransform]:
    """Return the transforms of the fixed joints (sent once on ``/tf_static``)."""
    return [FrameTransform(prefixed(prefix, j.parent), prefixed(prefix, j.child),
                           joint_transform(j)) for j in model.fixed_joints]


def moving_transforms(model: UrdfModel, positions: dict[str, float],
                      prefix: str = '') -> list[FrameTransform]:
    """Return the transforms of the movable joints found in ``positions`` [rad or m]."""
    return [FrameTransform(prefixed(prefix, j.parent), prefixed(prefix, j.child),
                           joint_transform(j, positions[j.name]))
            for j in model.movable_joints if j.name in positions]


def wall_in_world(wall: Wall) -> FrameTransform:
    """Return ``world -> wall``: pi/2 - tilt about world x, then yaw about world z.

    The quaternion is q_z(yaw) q_x(pi/2 - tilt) (docs/frames.md#wall-in-world).
    """
    half = 0.5 * (0.5 * math.pi - wall.tilt)
    sx, cx = math.sin(half), math.cos(half)
    sz, cz = math.sin(0.5 * wall.yaw), math.cos(0.5 * wall.yaw)
    return FrameTransform(names.FRAME_WORLD, names.FRAME_WALL,
                          Transform(tuple(wall.origin), (cz * sx, sz * sx, cx * sz, cz * cx)))


def head_in_wall(x: float, y: float, heading: float, frame: str = names.FRAME_BASE,
                 prefix: str = '') -> FrameTransform:
    """Return ``wall -> head`` for the head point (x, y) [m] and heading [rad] about wall z."""
    half = 0.5 * heading
    return FrameTransform(names.FRAME_WALL, prefixed(prefix, frame),
                          Transform((x, y, 0.0), (0.0, 0.0, math.sin(half), math.cos(half))))
