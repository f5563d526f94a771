"""Recorded jumps for the calibration (pure core): the data, bag reading, synthetic recordings.

A :class:`MeasuredJump` is one pulse as the lab recorded it: the commanded pulse, the joint
angles sampled over the pulse (from ``/joint_states``), the starting pose and the head's
displacements (apex rise, lateral displacement at the apex, net rise after the pulse) from
the motion-capture markers. docs/calibration.md describes how a bag is cut into jumps.
"""
from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
import math
import pathlib
from typing import Any

import numpy as np

from trident_common import names
from trident_common.frames import wall_rotation
from trident_common.pulse import Pulse
from trident_sim.controller import PulseCommand
from trident_sim.params import RobotParams

MIN_JUMPS = 3  # fewer recorded jumps cannot identify even one parameter with a useful interval
MAX_JOINT_GAP = 0.02  # [s] a longer hole in the joint samples makes a jump unusable
MAX_MARKER_GAP = 0.05  # [s] ... and in the complete marker frames
REQUIRED_TOPICS = (names.GAIT_PULSE, names.JOINT_STATES, names.MOCAP_MARKERS)
REST_WINDOW = 0.1  # [s] samples averaged for the pose at rest before and after a pulse
APEX_MIN_RISE = 0.002  # [m] a smaller rise is no jump: its joint traces run to the pulse end


class RecordingError(ValueError):
    """A recording cannot be used: a missing topic or file, too few usable jumps."""


@dataclass(frozen=True)
class MeasuredJump:
    """One recorded pulse, SI units; times from the pulse start."""

    pulse: Pulse
    t: np.ndarray  # (K,) [s] joint sample times, compression and extension
    gamma: np.ndarray  # (K, 2) [rad] measured joint angles
    theta0: np.ndarray  # (3,) [rad] link angles at the pulse start
    t_head: np.ndarray  # (F,) [s] marker frame times during the pulse
    apex_dy: float  # [m] head rise at the highest frame during the pulse
    net_dx: float  # [m] head lateral displacement at the end (the slip is down the wall)
    net_dy: float  # [m] head rise at the end of the pulse
    source: str = ''  # e.g. 'run1.bag #7'


@dataclass
class Recording:
    """The usable jumps of one or more inputs, and what was skipped and why."""

    jumps: list[MeasuredJump]
    skipped: list[str]
    inputs: list[str]

    def require(self, minimum: int = MIN_JUMPS) -> None:
        """Check there are at least ``minimum`` usable jumps.

        :raises RecordingError: naming the inputs and the first reasons for skipping.
        """
        if len(self.jumps) < minimum:
            why = '; '.join(self.skipped[:5]) or 'no pulse in the recording'
            raise RecordingError(f'{len(self.jumps)} usable jumps in {", ".join(self.inputs)} '
                                 f'(need at least {minimum}; {len(self.skipped)} skipped: {why})')


# -- head from markers ----------------------------------------------------------------------
def head_from_frame(world: np.ndarray, alpha: float) -> tuple[np.ndarray, float]:
    """Return the head point (2,) in wall axes [m] (up to the wall origin) and link-1 angle.

    ``world`` holds head1..head4 (4, 3) [m]; head1/head2 sit along link 1, head3/head4 across
    it, their centroid above the head, out of the wall (trident_sim.markers).
    """
    wall = world @ wall_rotation(alpha)  # rows: R^T p, world -> wall axes
    centroid = wall.mean(axis=0)
    along = wall[0, :2] - wall[1, :2]
    return centroid[:2], math.atan2(along[1], along[0])


def jump_from_samples(pulse: Pulse, t_joint: np.ndarray, gamma: np.ndarray, t_head: np.ndarray,
                      head: np.ndarray, theta1: np.ndarray, source: str
                      ) -> MeasuredJump | str:
    """Cut one jump from time-aligned samples (times from the pulse start); a str = skipped.

    Joint samples and head frames must cover the pulse, from at most one sample before its
    start to its end, without holes longer than MAX_JOINT_GAP / MAX_MARKER_GAP.
    """
    duration = PulseCommand(pulse).duration
    if pulse.rest_time < REST_WINDOW:
        return (f'{source}: rest {pulse.rest_time * 1e3:.0f} ms, the net rise needs '
                f'{REST_WINDOW * 1e3:.0f} ms at rest')
    for label, tt, gap in (('joint', t_joint, MAX_JOINT_GAP), ('marker', t_head, MAX_MARKER_GAP)):
        inside = tt[(tt >= -gap) & (tt <= duration + gap)]
        if inside.size < 3:
            return f'{source}: no {label} samples during the pulse'
        edges = np.concatenate([[-gap / 2], inside, [duration + gap / 2]])
        hole = float(np.max(np.diff(np.clip(edges, -gap / 2, duration + gap / 2))))
        if hole > gap:
            return f'{source}: {label} samples have a {hole * 1e3:.0f} ms gap'
    if not (np.all(np.isfinite(gamma)) and np.all(np.isfinite(head))):
        return f'{source}: non-finite samples'
    before_j = (t_joint > -REST_WINDOW) & (t_joint <= 0.0)
    before_h = (t_head > -REST_WINDOW) & (t_head <= 0.0)
    after_h = (t_head > duration - REST_WINDOW) & (t_head <= duration)
    if not (np.any(before_j) and np.any(before_h) and np.any(after_h)):
        return f'{source}: no samples at rest just before or at the end of the pulse'
    # The pose at rest is the mean of the last samples before the pulse: it is the initial
    # condition of every simulation of this jump, so its noise is averaged down.
    g0 = gamma[before_j].mean(axis=0)
    th1 = float(np.mean(theta1[before_h]))
    theta0 = np.array([th1, th1 + g0[0], th1 + g0[0] + g0[1]])
    start = head[before_h].mean(axis=0)
    during = (t_head >= 0.0) & (t_head <= duration)
    # The highest frame, not a fitted vertex: the model is sampled at the same frame times.
    top = int(np.argmax(head[during, 1]))
    apex = float(head[during, 1][top])
    # Joint traces up to the apex frame: the landing (plastic impact, micro-hops) is the
    # least faithful part of the model and makes the residuals jump with the parameters.
    t_apex = float(t_head[during][top]) if apex - start[1] > APEX_MIN_RISE else \
        PulseCommand(pulse).t_extend_end
    keep = (t_joint > 0.0) & (t_joint <= t_apex)
    end = head[after_h].mean(axis=0)
    return MeasuredJump(pulse, t_joint[keep], gamma[keep], theta0, t_head[during],
                        apex - start[1], float(end[0] - start[0]), float(end[1] - start[1]),
                        source)


# -- bags -------------------------------------------------------------------------------------
def _typestore() -> Any:
    """Return a rosbags Jazzy typestore with the installed trident_msgs types."""
    from ament_index_python.packages import get_package_share_directory
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    share = pathlib.Path(get_package_share_directory('trident_msgs'))
    types: dict[str, Any] = {}
    for path in sorted((share / 'msg').glob('*.msg')):
        types.update(get_types_from_msg(path.read_text(), f'trident_msgs/msg/{path.stem}'))
    store.register(types)
    return store


def _stamp(msg: Any) -> float:
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


def read_bag(path: str | pathlib.Path, params: RobotParams) -> Recording:
    """Read the jumps of one rosbag2 directory recorded by this stack.

    :raises RecordingError: a missing bag or a needed topic absent (named).
    """
    from rosbags.highlevel import AnyReader, AnyReaderError

    path = pathlib.Path(path)
    if not path.exists():
        raise RecordingError(f'{path}: no such bag')
    msgs: dict[str, list[Any]] = {t: [] for t in (*REQUIRED_TOPICS, names.PULSE_STATUS)}
    try:
        with AnyReader([path], default_typestore=_typestore()) as reader:
            present = {c.topic for c in reader.connections}
            missing = sorted(t for t in REQUIRED_TOPICS if t not in present)
            if missing:
                raise RecordingError(f'{path}: the bag lacks {", ".join(missing)} (has '
                                     f'{", ".join(sorted(present)) or "no topics"})')
            conns = [c for c in reader.connections if c.topic in msgs]
            for conn, _, raw in reader.messages(connections=conns):
                msgs[conn.topic].append(reader.deserialize(raw, conn.msgtype))
    except AnyReaderError as exc:
        raise RecordingError(f'{path}: cannot read the bag: {exc}') from None
    return jumps_from_messages(msgs[names.GAIT_PULSE], msgs[names.JOINT_STATES],
                               msgs[names.MOCAP_MARKERS], msgs[names.PULSE_STATUS], params,
                               str(path))


def jumps_from_messages(pulses: Sequence[Any], joints: Sequence[Any], markers: Sequence[Any],
                        statuses: Sequence[Any], params: RobotParams, label: str) -> Recording:
    """Cut the jumps out of deserialised messages (GaitPulse, JointState, MarkerSet, status).

    A pulse starts at its COMPRESSING status stamp when the bag has /trident/pulse_status
    (pulses never started, rejected or aborted are skipped), else at its GaitPulse stamp.
    """
    tj = np.array([_stamp(m) for m in joints])
    gam = np.array([list(m.position[:2]) for m in joints], float).reshape(-1, 2)
    order = np.argsort(tj, kind='stable')
    tj, gam = tj[order], gam[order]
    frames = [(m, _stamp(m)) for m in markers if len(m.positions) >= 4 and not any(m.occluded)]
    frames.sort(key=lambda f: f[1])
    th = np.array([f[1] for f in frames])
    heads, theta1 = [], []
    for m, _ in frames:
        world = np.array([[p.x, p.y, p.z] for p in m.positions[:4]])
        xy, t1 = head_from_frame(world, params.alpha)
        heads.append(xy)
        theta1.append(t1)
    head = np.array(heads).reshape(-1, 2)
    started = {s.id: _stamp(s) for s in statuses if s.state == 1}
    ended = {s.id for s in statuses if s.state == 4}
    jumps, skipped = [], []
    for msg in pulses:
        source = f'{label} pulse {msg.id}'
        pulse = Pulse(msg.gamma_max, msg.omega_c, msg.omega_e, msg.rest_time, id=msg.id)
        if statuses:
            if msg.id not in started or msg.id not in ended:
                skipped.append(f'{source}: never ran to DONE')
                continue
            t0 = started[msg.id]
        else:
            t0 = _stamp(msg)
        jump = jump_from_samples(pulse, tj - t0, gam, th - t0, head, np.array(theta1), source)
        if isinstance(jump, str):
            skipped.append(jump)
        else:
            jumps.append(jump)
    return Recording(jumps, skipped, [label])


def read_inputs(paths: Iterable[str], params: RobotParams) -> Recording:
    """Read and merge every input bag.

    :raises RecordingError: as :func:`read_bag`.
    """
    merged = Recording([], [], [])
    for path in paths:
        rec = read_bag(path, params)
        merged.jumps += rec.jumps
        merged.skipped += rec.skipped
        merged.inputs += rec.inputs
    return merged
