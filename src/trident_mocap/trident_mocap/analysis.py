"""One analysis path for Nexus CSV files, bags and the live node (pure Python core)."""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from trident_common.nexus import AMPS, RADIANS
from trident_mocap.markers import (
    HeadTrack,
    MarkerConfig,
    build_track,
    head_from_markers,
    head_from_poses,
)
from trident_mocap.metrics import (
    JumpRecord,
    MetricsError,
    MetricsParams,
    Telemetry,
    detect_jumps,
)
from trident_mocap.nexus import NexusDevices, NexusTrajectories
from trident_mocap.summary import Binned, Stat, binned_displacement, summarize


@dataclass
class Capture:
    """A head track with optional joint telemetry, ready for jump analysis."""

    track: HeadTrack
    telemetry: Telemetry | None = None
    source: str = ''
    notes: list[str] = field(default_factory=list)


@dataclass
class Analysis:
    """Per-jump metrics and across-jump statistics of one capture."""

    capture: Capture
    jumps: list[JumpRecord]
    summary: dict[str, dict[str, Stat | int]]
    binned: dict[str, Binned]
    align: str = 'start'  # time zero of the binned displacement: 'start' or 'liftoff'


def capture_from_markers(frames: np.ndarray, times: np.ndarray, positions: np.ndarray,
                         names: Sequence[str], config: MarkerConfig,
                         visible: np.ndarray | None = None,
                         telemetry: Telemetry | None = None, source: str = '') -> Capture:
    """Build a capture from labelled markers (N, M, 3) in world, in ``config.units``.

    :param visible: optional (N, M) bool; False marks an occluded marker.
    """
    p = np.array(positions, dtype=float)
    if visible is not None:
        p[~np.asarray(visible, dtype=bool)] = np.nan
    head, heading = head_from_markers(p, names, config)
    track = build_track(frames, times, head, heading, config.max_gap)
    return Capture(track=track, telemetry=telemetry, source=source)


def capture_from_poses(frames: np.ndarray, times: np.ndarray, positions: np.ndarray,
                       quats: np.ndarray, config: MarkerConfig,
                       telemetry: Telemetry | None = None, source: str = '') -> Capture:
    """Build a capture from rigid-body poses (positions (N, 3), quaternions (N, 4) x y z w)."""
    head, heading = head_from_poses(positions, quats, config)
    track = build_track(frames, times, head, heading, config.max_gap)
    return Capture(track=track, telemetry=telemetry, source=source)


def capture_from_nexus(traj: NexusTrajectories, config: MarkerConfig,
                       source: str = '') -> Capture:
    """Build a capture from a Nexus Trajectories section; the file's units row wins."""
    cfg = replace(config, units=traj.units)
    return capture_from_markers(traj.frames, traj.times, traj.positions, traj.markers, cfg,
                                source=source)


# Analog channel units -> factor to volts (then times the channel's scale) or to SI directly.
def _analog(devices: NexusDevices, names: Sequence[str], scale: float, direct: dict[str, float],
            quantity: str) -> np.ndarray:
    """Return the (K, len(names)) channels in SI: volts times ``scale``, or a direct unit."""
    if len(names) != 2:
        raise MetricsError(f'{quantity} channels {list(names)}: expected two (joint 1, 2)')
    if not (np.isfinite(scale) and scale != 0.0):
        raise MetricsError(f'{quantity} scale {scale}: must be a finite non-zero number')
    try:
        values = devices.pair_in_si(names, scale, direct, quantity)
    except KeyError as exc:
        raise MetricsError(exc.args[0]) from None
    except ValueError as exc:
        raise MetricsError(str(exc)) from None
    for col, name in enumerate(names):
        if not np.isfinite(values[:, col]).all():
            row = int(np.argmax(~np.isfinite(values[:, col])))
            raise MetricsError(f'Devices channel {name!r} has an empty or non-finite sample '
                               f'at frame {devices.frames[row]} sub frame '
                               f'{devices.sub_frames[row]}')
    return values


def telemetry_from_devices(devices: NexusDevices, frame_rate: float,
                           current_channels: Sequence[str], current_scale: float,
                           angle_channels: Sequence[str], angle_scale: float) -> Telemetry:
    """Joint telemetry from the Devices section's analog channels (the lab's Teensy outputs).

    Motor work needs the joint torque and speed: torque from the motor currents
    (``k_t * current``, in :class:`MetricsParams`), speed differentiated from the joint angles.

    :param frame_rate: the Trajectories rate [Hz]: device times share its time base.
    :param current_channels: channels of the joint 1 and joint 2 motor currents.
    :param current_scale: [A/V] current sensor gain for channels in V (or mV); channels in A
        or mA are taken as they are.
    :param angle_channels: channels of the joint 1 and joint 2 angles.
    :param angle_scale: [rad/V] for angle channels in V (or mV); rad or deg channels as they are.
    :raises MetricsError: naming a missing channel, a bad unit or an empty sample.
    """
    current = _analog(devices, current_channels, current_scale, AMPS, 'current')
    gamma = _analog(devices, angle_channels, angle_scale, RADIANS, 'angle')
    t = devices.times(frame_rate)
    order = np.argsort(t, kind='stable')
    t, gamma, current = t[order], gamma[order], current[order]
    if len(t) < 2 or not (np.diff(t) > 0).all():
        raise MetricsError('Devices samples need at least two distinct, increasing times '
                           '(frame, sub frame)')
    gamma_dot = np.gradient(gamma, t, axis=0)
    return Telemetry(t=t, gamma=gamma, gamma_dot=gamma_dot, current=current)


def analyze(capture: Capture, params: MetricsParams, *, bin_width: float = 0.01,
            align: str = 'start') -> Analysis:
    """Find and measure the jumps of a capture and compute the across-jump statistics."""
    jumps = detect_jumps(capture.track, params, capture.telemetry)
    return Analysis(capture=capture, jumps=jumps, summary=summarize(jumps),
                    binned=binned_displacement(capture.track, jumps, bin_width=bin_width,
                                               align=align), align=align)
