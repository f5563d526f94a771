"""The visualizer's drawing (pure): what a scene turns into."""
from __future__ import annotations

import pytest

from trident_description.scene import Box, Kind, Plan, Scene, Trail, build_markers, wall_extent


def test_trail_keeps_spaced_points_and_a_bounded_length():
    trail = Trail(spacing=0.01, length=3)
    for i in range(10):
        trail.add(0.004 * i, 0.0)
    assert [x for x, _ in trail.points] == pytest.approx([0.012, 0.024, 0.036])
    trail.add(float('nan'), 0.0)
    assert len(trail.points) == 3


def test_scene_without_a_goal_draws_wall_trail_and_label_only():
    scene = Scene(Box(-1, -1, 1, 1), trail=((0, 0), (0, 0.1)), head=(0, 0.1), label='gait')
    kinds = {(m.ns, m.kind) for m in build_markers(scene)}
    assert kinds == {('wall', Kind.CUBE), ('trail', Kind.LINE_STRIP),
                     ('label', Kind.TEXT_VIEW_FACING)}


def test_goal_obstacles_and_plan_are_drawn_where_the_goal_says():
    plan = Plan((0.3, 0.5), 0.02, (Box(0.1, 0.2, 0.2, 0.3),), ((0.0, 0.2), (0.3, 0.5)))
    markers = build_markers(Scene(Box(-1, -1, 1, 1), head=(0.0, 0.0), plan=plan,
                                  ns_prefix='r1/'))
    by_ns = {(m.ns, m.id): m for m in markers}
    goal = by_ns[('r1/goal', 0)]
    assert goal.position[:2] == (0.3, 0.5) and goal.scale[0] == 0.04
    obstacle = by_ns[('r1/obstacles', 0)]
    assert obstacle.position == pytest.approx((0.15, 0.25, 0.01))
    assert obstacle.scale == pytest.approx((0.1, 0.1, 0.02))
    path = by_ns[('r1/plan', 0)]
    assert [p[:2] for p in path.points] == [(0.0, 0.0), (0.0, 0.2), (0.3, 0.5)]
    assert all(m.frame == 'wall' for m in markers)


def test_wall_extent_covers_every_point_with_margin():
    box = wall_extent([(2.0, 3.0), (-1.5, -0.2)], margin=0.1)
    assert (box.x_min, box.y_min, box.x_max, box.y_max) == pytest.approx((-1.6, -0.3, 2.1, 3.1))
