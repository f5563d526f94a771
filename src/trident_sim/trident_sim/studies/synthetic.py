"""Recordings made by the model, with the lab's measurement noise (tests, benchmark).

:func:`record_jumps` simulates jumps with the batched integrator and samples them as the
stack records them: joint angles at the telemetry rate through a 910-count encoder
plus jitter, the motor currents at the same rate with sensor noise, and the four head
markers at the Vicon rate with noise per coordinate. :func:`recording_from_raw` cuts it
into jumps with the same code that cuts a bag; :func:`write_nexus_capture` writes it as a
Vicon Nexus CSV export with its pulse log (docs/calibration.md#nexus-captures).
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
import math
import pathlib

import numpy as np

from trident_common.frames import wall_to_world
from trident_common.names import HEAD_MARKERS
from trident_common.nexus import NexusDevices, NexusTrajectories, write_nexus
from trident_common.pulse import Pulse
from trident_sim.controller import PulseCommand
from trident_sim.integrator import BatchIntegrator, PulseArrays, rest_state
from trident_sim.markers import MARKER_RATE, marker_positions_wall
from trident_sim.params import RobotParams
from trident_sim.studies.identify import joint_angles_at, motor_currents_at
from trident_sim.studies.recordings import (
    Recording,
    Stillness,
    head_from_frame,
    jump_from_samples,
    write_pulse_log,
)

ENCODER_COUNTS = 910  # per joint revolution, 12 CPR x 75:1 (robot parameter file)
JOINT_RATE = 200.0  # [Hz] telemetry rate of sim_node's default
CURRENT_NOISE = 0.015  # [A] std, ACS724 +-5 A carrier with ADC and PWM ripple (assumed)
# Nexus Devices channels of write_nexus_capture (the lab's Teensy analog outputs)
ANGLE_CHANNELS = ('Joint 1 Angle', 'Joint 2 Angle')  # [rad]
CURRENT_CHANNELS = ('Motor 1 Current', 'Motor 2 Current')  # [V] through CURRENT_SENSOR
CURRENT_SENSOR = 0.4  # [V/A] ACS724LLCTR-05AB sensitivity (firmware README)


@dataclass
class RawRecording:
    """What a bag of the climb carries, SI units, world frame for the markers."""

    pulses: list[Pulse]
    starts: np.ndarray  # (P,) [s] pulse start times
    t_joint: np.ndarray  # (K,) [s]
    gamma: np.ndarray  # (K, 2) [rad] as the encoders report them
    t_marker: np.ndarray  # (F,) [s]
    markers: np.ndarray  # (F, 4, 3) [m] head1..head4 in the world frame
    current: np.ndarray  # (K, 2) [A] motor currents at t_joint (MotorState.current)


def record_jumps(params: RobotParams, pulses: Sequence[Pulse], rng: np.random.Generator, *,
                 joint_noise: float = 0.001, marker_noise: float = 0.0002,
                 current_noise: float = CURRENT_NOISE, lead_in: float = 0.15,
                 joint_rate: float = JOINT_RATE) -> RawRecording:
    """Simulate ``pulses`` one after another, each from hanging rest, and sample with noise.

    The lab protocol this stands for: the robot is straightened to hang at rest before every
    jump (so every jump starts at rest, as the calibration assumes), and it holds still during
    each pulse's rest, as far as the model lets it: all pulses are simulated in one batch
    (mode 'climb': through the apex, the landing, micro-hops and slip, and through the rest,
    where the head may lift off again and float: docs/calibration.md#the-fit). The recording
    strings them together, ``lead_in`` at rest before each, the head carrying on from where
    it was at the end of the rest.

    :param joint_noise: encoder jitter std [rad], on top of the count quantisation.
    :param marker_noise: marker position noise std per coordinate [m].
    :param current_noise: current sensor noise std [A]; the current is the model's motor
        torque / k_t during each pulse, 0 in the lead-in.
    :param joint_rate: [Hz] joint-angle and current sample rate (the firmware's is 1 kHz).
    """
    n = len(pulses)
    arrays = PulseArrays(*(np.array([getattr(p, f) for p in pulses], float)
                           for f in ('gamma_max', 'omega_c', 'omega_e', 'rest_time')))
    out = BatchIntegrator(params, rtol=1e-8, atol=1e-10).run(
        arrays, rest_state(n), mode='climb', record=True)
    ts, ys, starts, windows = [], [], [], []
    t0, head = 0.0, np.zeros(2)
    for k, pulse in enumerate(pulses):
        tr = out.traces[k]
        duration = PulseCommand(pulse).duration
        t, y = np.array(tr.t), np.array(tr.y)
        # A head still in flight at the end of the rest is cut there: the next pulse's
        # lead-in re-hangs the robot.
        inside = t <= duration
        t, y = t[inside], y[inside]
        y[:, 0:2] += head
        hold = y[-1].copy()
        start = rest_state(1, head=head)[0]
        ts += [np.array([t0]), t + t0 + lead_in, np.array([t0 + lead_in + duration])]
        ys += [start[None], y, hold[None]]
        starts.append(t0 + lead_in)
        windows.append((t0 + lead_in, t0 + lead_in + duration, tr.t, tr.y))
        # a gap of 0.1 ms, so that no sample grid lies within a rounding (TIE) of a window edge
        t0 += lead_in + duration + 1e-4
        head = hold[0:2]
    t, y = np.concatenate(ts), np.concatenate(ys)
    t_joint = np.arange(0.0, t0, 1.0 / joint_rate)
    t_marker = np.arange(0.0, t0, 1.0 / MARKER_RATE)
    gamma = joint_angles_at(t_joint, t, y)
    count = 2.0 * math.pi / ENCODER_COUNTS
    gamma = np.round((gamma + rng.normal(0.0, joint_noise, gamma.shape)) / count) * count
    current = np.zeros_like(gamma)
    for pulse, (a, b, tt, yy) in zip(pulses, windows, strict=True):
        inside = (t_joint >= a) & (t_joint < b)
        current[inside] = motor_currents_at(params, pulse, t_joint[inside] - a,
                                            np.array(tt), np.array(yy))
    current += rng.normal(0.0, current_noise, current.shape)
    hx, hy, th1 = (np.interp(t_marker, t, y[:, k]) for k in (0, 1, 2))
    wall = np.array([marker_positions_wall(np.array([x, yy]), a)
                     for x, yy, a in zip(hx, hy, th1, strict=True)])
    world = wall_to_world(wall, params.alpha) + rng.normal(0.0, marker_noise, wall.shape)
    return RawRecording(list(pulses), np.array(starts), t_joint, gamma, t_marker, world, current)


def recording_from_raw(raw: RawRecording, params: RobotParams, label: str = 'synthetic', *,
                       still: Stillness = Stillness()) -> Recording:
    """Cut a raw recording into jumps (the same cutting as for a bag)."""
    heads, theta1 = zip(*(head_from_frame(f, params.alpha) for f in raw.markers), strict=True)
    head, th1 = np.array(heads), np.array(theta1)
    jumps, skipped = [], []
    for k, (pulse, t0) in enumerate(zip(raw.pulses, raw.starts, strict=True)):
        jump = jump_from_samples(pulse, raw.t_joint - t0, raw.gamma, raw.t_marker - t0, head,
                                 th1, f'{label} pulse {k}', raw.t_joint - t0, raw.current,
                                 still)
        (skipped if isinstance(jump, str) else jumps).append(jump)
    return Recording(jumps, skipped, [label])


def lab_pulses(n: int, rest_time: float = 0.3) -> list[Pulse]:
    """Return ``n`` pulses mixing the regimes and extension rates a lab would record."""
    deg = math.pi / 180
    kinds = [(90, 1000, 900), (90, -1000, 900), (50, 2000, 900), (50, -2000, 900),
             (90, 1000, 500), (90, -1000, 500), (70, 1500, 700), (70, -1500, 700)]
    return [Pulse(g * deg, w * deg, e * deg, rest_time, id=k)
            for k, (g, w, e) in enumerate(kinds[k % len(kinds)] for k in range(n))]


def write_nexus_capture(raw: RawRecording, capture: str | pathlib.Path,
                        pulse_log: str | pathlib.Path | None, *, angles: bool = True,
                        currents: bool = True, origin_mm: Sequence[float] = (400.0, -300.0,
                                                                          200.0),
                        first_frame: int = 1, markers: Sequence[str] = HEAD_MARKERS) -> None:
    """Write ``raw`` as a Vicon Nexus CSV export (mm) and its pulse log, as a lab has them.

    Frame ``first_frame`` is the recording's t = 0, so capture time (frame / rate) is the
    recording's time plus ``first_frame / rate``; the pulse log's starts are in capture
    time. Devices: the joint angles [rad] (``angles``) and the motor currents as the
    sensors' voltages [V] (``currents``) at the telemetry rate, ``Sub Frame`` the sample
    within a capture frame (docs/calibration.md#nexus-captures).
    """
    rate = MARKER_RATE
    n = raw.t_marker.size
    frames = np.arange(n) + first_frame
    world_mm = raw.markers * 1e3 + np.asarray(origin_mm, float)
    traj = NexusTrajectories(rate, frames, np.zeros(n, np.int64), list(markers), world_mm,
                             units='mm', subject='Trident')
    devices = None
    if angles or currents:
        joint_rate = float(np.round(1.0 / np.median(np.diff(raw.t_joint))))
        per_frame = int(round(joint_rate / rate))
        k = np.arange(raw.t_joint.size)
        cols, chans, units = [], [], []
        if angles:
            cols += [raw.gamma[:, 0], raw.gamma[:, 1]]
            chans += list(ANGLE_CHANNELS)
            units += ['rad', 'rad']
        if currents:
            cols += [raw.current[:, 0] * CURRENT_SENSOR, raw.current[:, 1] * CURRENT_SENSOR]
            chans += list(CURRENT_CHANNELS)
            units += ['V', 'V']
        devices = NexusDevices(joint_rate, k // per_frame + first_frame, k % per_frame, chans,
                               ['Teensy - Analog'] * len(chans), units,
                               np.column_stack(cols))
    write_nexus(capture, traj, devices=devices, decimals=6)
    if pulse_log is not None:
        write_pulse_log(pulse_log, raw.pulses, raw.starts + first_frame / rate)
