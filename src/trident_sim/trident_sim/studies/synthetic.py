"""Recordings made by the model, with the lab's measurement noise (tests, benchmark).

:func:`record_jumps` simulates jumps with the batched integrator and samples them as the
stack records them: joint angles at the telemetry rate through a 910-count encoder
plus jitter, and the four head markers at the Vicon rate with noise per coordinate.
:func:`recording_from_raw` cuts it into jumps with the same code that cuts a bag.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
import math

import numpy as np

from trident_common.frames import wall_to_world
from trident_common.pulse import Pulse
from trident_sim.controller import PulseCommand
from trident_sim.integrator import BatchIntegrator, PulseArrays, rest_state
from trident_sim.markers import MARKER_RATE, marker_positions_wall
from trident_sim.params import RobotParams
from trident_sim.studies.identify import joint_angles_at
from trident_sim.studies.recordings import (
    Recording,
    head_from_frame,
    jump_from_samples,
)

ENCODER_COUNTS = 910  # per joint revolution, 12 CPR x 75:1 (robot parameter file)
JOINT_RATE = 200.0  # [Hz] telemetry rate of sim_node's default


@dataclass
class RawRecording:
    """What a bag of the climb carries, SI units, world frame for the markers."""

    pulses: list[Pulse]
    starts: np.ndarray  # (P,) [s] pulse start times
    t_joint: np.ndarray  # (K,) [s]
    gamma: np.ndarray  # (K, 2) [rad] as the encoders report them
    t_marker: np.ndarray  # (F,) [s]
    markers: np.ndarray  # (F, 4, 3) [m] head1..head4 in the world frame


def record_jumps(params: RobotParams, pulses: Sequence[Pulse], rng: np.random.Generator, *,
                 joint_noise: float = 0.001, marker_noise: float = 0.0002,
                 lead_in: float = 0.15) -> RawRecording:
    """Simulate ``pulses`` one after another, each from hanging rest, and sample with noise.

    The lab protocol this stands for: the robot is straightened to hang at rest before every
    jump (so every jump starts at rest, as the calibration assumes), and it holds still during
    each pulse's rest. All pulses are simulated in one batch (mode 'climb': through the apex,
    the landing, micro-hops and slip to the end of extension); the recording strings them
    together, ``lead_in`` at rest before each, the head carrying on from where it landed.

    :param joint_noise: encoder jitter std [rad], on top of the count quantisation.
    :param marker_noise: marker position noise std per coordinate [m].
    """
    n = len(pulses)
    arrays = PulseArrays(*(np.array([getattr(p, f) for p in pulses], float)
                           for f in ('gamma_max', 'omega_c', 'omega_e')), np.zeros(n))
    out = BatchIntegrator(params, rtol=1e-8, atol=1e-10).run(
        arrays, rest_state(n), mode='climb', record=True)
    ts, ys, starts = [], [], []
    t0, head = 0.0, np.zeros(2)
    for k, pulse in enumerate(pulses):
        tr = out.traces[k]
        t, y = np.array(tr.t), np.array(tr.y)
        y[:, 0:2] += head
        hold = y[-1].copy()
        start = rest_state(1, head=head)[0]
        duration = PulseCommand(pulse).duration
        ts += [np.array([t0]), t + t0 + lead_in, np.array([t0 + lead_in + duration])]
        ys += [start[None], y, hold[None]]
        starts.append(t0 + lead_in)
        t0 += lead_in + duration + 1e-6
        head = hold[0:2]
    t, y = np.concatenate(ts), np.concatenate(ys)
    t_joint = np.arange(0.0, t0, 1.0 / JOINT_RATE)
    t_marker = np.arange(0.0, t0, 1.0 / MARKER_RATE)
    gamma = joint_angles_at(t_joint, t, y)
    count = 2.0 * math.pi / ENCODER_COUNTS
    gamma = np.round((gamma + rng.normal(0.0, joint_noise, gamma.shape)) / count) * count
    hx, hy, th1 = (np.interp(t_marker, t, y[:, k]) for k in (0, 1, 2))
    wall = np.array([marker_positions_wall(np.array([x, yy]), a)
                     for x, yy, a in zip(hx, hy, th1, strict=True)])
    world = wall_to_world(wall, params.alpha) + rng.normal(0.0, marker_noise, wall.shape)
    return RawRecording(list(pulses), np.array(starts), t_joint, gamma, t_marker, world)


def recording_from_raw(raw: RawRecording, params: RobotParams, label: str = 'synthetic'
                       ) -> Recording:
    """Cut a raw recording into jumps (the same cutting as for a bag)."""
    heads, theta1 = zip(*(head_from_frame(f, params.alpha) for f in raw.markers), strict=True)
    head, th1 = np.array(heads), np.array(theta1)
    jumps, skipped = [], []
    for k, (pulse, t0) in enumerate(zip(raw.pulses, raw.starts, strict=True)):
        jump = jump_from_samples(pulse, raw.t_joint - t0, raw.gamma, raw.t_marker - t0, head,
                                 th1, f'{label} pulse {k}')
        (skipped if isinstance(jump, str) else jumps).append(jump)
    return Recording(jumps, skipped, [label])


def lab_pulses(n: int, rest_time: float = 0.3) -> list[Pulse]:
    """Return ``n`` pulses mixing the regimes and extension rates a lab would record."""
    deg = math.pi / 180
    kinds = [(90, 1000, 900), (90, -1000, 900), (50, 2000, 900), (50, -2000, 900),
             (90, 1000, 500), (90, -1000, 500), (70, 1500, 700), (70, -1500, 700)]
    return [Pulse(g * deg, w * deg, e * deg, rest_time, id=k)
            for k, (g, w, e) in enumerate(kinds[k % len(kinds)] for k in range(n))]
