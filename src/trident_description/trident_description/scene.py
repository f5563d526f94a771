"""What the visualizer draws, as plain data (pure: no rclpy, no messages).

:func:`build_markers` turns a :class:`Scene` (wall extent, head trail, the steer goal's target,
tolerance, obstacles and planned waypoints) into :class:`MarkerSpec` records, one per
``visualization_msgs/Marker``; the node only copies them into messages. Everything is in the
``wall`` frame, z out of the wall.
"""
from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field
import enum
import math

from trident_common import names

Vector = tuple[float, float, float]
Color = tuple[float, float, float, float]  # r, g, b, a in [0, 1]

WALL_COLOR: Color = (0.85, 0.80, 0.70, 0.5)
OBSTACLE_COLOR: Color = (0.8, 0.2, 0.2, 0.8)
GOAL_COLOR: Color = (0.2, 0.8, 0.2, 0.6)
PLAN_COLOR: Color = (0.2, 0.6, 1.0, 1.0)
TRAIL_COLOR: Color = (1.0, 0.6, 0.0, 1.0)
WALL_THICKNESS = 0.002  # [m] drawn just behind z = 0
OBSTACLE_HEIGHT = 0.02  # [m] out of the wall
LINE_WIDTH = 0.004  # [m]
TEXT_HEIGHT = 0.03  # [m]
DISC_THICKNESS = 0.001  # [m]


class Kind(enum.IntEnum):
    """visualization_msgs/Marker type constants."""

    CUBE = 1
    CYLINDER = 3
    LINE_STRIP = 4
    SPHERE_LIST = 7
    TEXT_VIEW_FACING = 9


@dataclass(frozen=True)
class MarkerSpec:
    """One marker: namespace and id (unique together), shape, pose, size, colour, points."""

    ns: str
    id: int
    kind: Kind
    position: Vector = (0.0, 0.0, 0.0)  # [m] in ``frame``
    scale: Vector = (1.0, 1.0, 1.0)  # [m]
    color: Color = (1.0, 1.0, 1.0, 1.0)
    points: tuple[Vector, ...] = ()  # [m], line strips and sphere lists
    text: str = ''
    frame: str = names.FRAME_WALL


@dataclass(frozen=True)
class Box:
    """An axis-aligned rectangle on the wall [m] (a Steer obstacle)."""

    x_min: float
    y_min: float
    x_max: float
    y_max: float


@dataclass(frozen=True)
class Plan:
    """The steer goal being followed and the planned path, wall frame [m]."""

    target: tuple[float, float]
    tolerance: float
    obstacles: tuple[Box, ...] = ()
    waypoints: tuple[tuple[float, float], ...] = ()


@dataclass(frozen=True)
class Scene:
    """Everything drawn at one instant."""

    wall: Box
    trail: tuple[tuple[float, float], ...] = ()
    head: tuple[float, float] | None = None
    plan: Plan | None = None
    label: str = ''  # e.g. the gait mode and segment, drawn above the head
    ns_prefix: str = ''  # per robot (its frame_prefix), so two robots' markers do not clash


@dataclass
class Trail:
    """The head's recent path: points at least ``spacing`` apart, at most ``length`` kept."""

    spacing: float = 0.005  # [m]
    length: int = 2000
    points: deque[tuple[float, float]] = field(default_factory=deque)

    def add(self, x: float, y: float) -> None:
        """Append the head position (x, y) [m] if it moved ``spacing`` from the last point."""
        if not (math.isfinite(x) and math.isfinite(y)):
            return
        if self.points:
            px, py = self.points[-1]
            if math.hypot(x - px, y - py) < self.spacing:
                return
        self.points.append((x, y))
        while len(self.points) > self.length:
            self.points.popleft()


def _box(ns: str, index: int, box: Box, z: float, height: float, color: Color) -> MarkerSpec:
    return MarkerSpec(ns, index, Kind.CUBE,
                      (0.5 * (box.x_min + box.x_max), 0.5 * (box.y_min + box.y_max), z),
                      (max(box.x_max - box.x_min, 1e-4), max(box.y_max - box.y_min, 1e-4),
                       height), color)


def build_markers(scene: Scene) -> list[MarkerSpec]:
    """Return the markers of ``scene``: wall, trail, head label, goal, obstacles, plan.

    The caller deletes the markers of an earlier call that are no longer returned.
    """
    ns = scene.ns_prefix
    out = [_box(f'{ns}wall', 0, scene.wall, -0.5 * WALL_THICKNESS, WALL_THICKNESS, WALL_COLOR)]
    if len(scene.trail) >= 2:
        out.append(MarkerSpec(f'{ns}trail', 0, Kind.LINE_STRIP, scale=(LINE_WIDTH, 0.0, 0.0),
                              color=TRAIL_COLOR,
                              points=tuple((x, y, 0.0) for x, y in scene.trail)))
    if scene.label and scene.head is not None:
        out.append(MarkerSpec(f'{ns}label', 0, Kind.TEXT_VIEW_FACING,
                              (scene.head[0], scene.head[1], 0.08),
                              (0.0, 0.0, TEXT_HEIGHT), text=scene.label))
    plan = scene.plan
    if plan is None:
        return out
    tx, ty = plan.target
    diameter = 2.0 * max(plan.tolerance, 0.005)
    out.append(MarkerSpec(f'{ns}goal', 0, Kind.CYLINDER, (tx, ty, 0.5 * DISC_THICKNESS),
                          (diameter, diameter, DISC_THICKNESS), GOAL_COLOR))
    for i, box in enumerate(plan.obstacles):
        out.append(_box(f'{ns}obstacles', i, box, 0.5 * OBSTACLE_HEIGHT, OBSTACLE_HEIGHT,
                        OBSTACLE_COLOR))
    path: list[tuple[float, float]] = ([scene.head] if scene.head is not None else [])
    path += list(plan.waypoints)
    if len(path) >= 2:
        points = tuple((x, y, 0.0) for x, y in path)
        out.append(MarkerSpec(f'{ns}plan', 0, Kind.LINE_STRIP, scale=(LINE_WIDTH, 0.0, 0.0),
                              color=PLAN_COLOR, points=points))
        out.append(MarkerSpec(f'{ns}plan', 1, Kind.SPHERE_LIST,
                              scale=(3 * LINE_WIDTH,) * 3, color=PLAN_COLOR,
                              points=points[1:]))
    return out


def wall_extent(points: Sequence[tuple[float, float]], margin: float = 0.3,
                minimum: Box = Box(-0.5, -0.3, 0.5, 1.0)) -> Box:
    """Return a wall rectangle covering ``minimum`` and every point with ``margin`` [m]."""
    xs = [p[0] for p in points] + [minimum.x_min + margin, minimum.x_max - margin]
    ys = [p[1] for p in points] + [minimum.y_min + margin, minimum.y_max - margin]
    return Box(min(xs) - margin, min(ys) - margin, max(xs) + margin, max(ys) + margin)
