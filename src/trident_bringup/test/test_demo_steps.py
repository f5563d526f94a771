"""The demo's per-pulse planned and measured steps, from Steer feedback to head_path.png."""
from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from trident_bringup.demo import pulse_steps
from trident_bringup.demo_report import BagDigest, plot_path


def feedback(measured, x, y, dx, dy, pdx, pdy):
    pose = SimpleNamespace(pose=SimpleNamespace(position=SimpleNamespace(x=x, y=y)))
    return SimpleNamespace(pulses_measured=measured, head_pose=pose, last_dx=dx, last_dy=dy,
                           planned_dx=pdx, planned_dy=pdy)


def test_each_measured_pulse_gives_one_step_with_its_plan(tmp_path):
    fbs = [feedback(0, 0.0, 0.0, math.nan, math.nan, math.nan, math.nan),
           feedback(1, -0.05, 0.06, -0.05, 0.06, -0.055, 0.065),
           feedback(1, -0.05, 0.06, -0.05, 0.06, -0.055, 0.065),  # a repeat: no new step
           feedback(2, -0.01, 0.14, 0.04, 0.08, 0.05, 0.08)]
    steps = pulse_steps(fbs)
    assert len(steps) == 2
    start, measured, planned = steps[1]
    assert math.dist(start, (-0.05, 0.06)) < 1e-12
    assert measured == (-0.01, 0.14)
    assert math.dist(planned, (0.0, 0.14)) < 1e-12
    digest = BagDigest(head_t=np.array([0.0, 1.0]), head_xy=np.array([[0.0, 0.0],
                                                                      [-0.01, 0.14]]))
    out = tmp_path / 'head_path.png'
    plot_path(digest, (0.0, 0.15), [(-0.02, 0.02, 0.02, 0.04)], 0.01, out, steps)
    assert out.stat().st_size > 10_000  # a real PNG with the plot drawn
    assert out.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
