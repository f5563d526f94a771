"""Recorded jumps for the calibration (pure core): the data, reading bags and Nexus captures.

A :class:`MeasuredJump` is one pulse as the lab recorded it: the commanded pulse, the joint
angles sampled over the pulse (from ``/joint_states``, or Nexus Devices channels), the motor
currents (``/trident/motor_state``, or Devices channels) when recorded, the starting pose
and the head's displacements (apex rise, lateral displacement, net rise after the pulse)
from the motion-capture markers. docs/calibration.md#inputs describes how a bag or a Nexus
capture with its pulse log is cut into jumps.
"""
from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
import math
import pathlib
from typing import Any

import numpy as np

from trident_common import names
from trident_common.frames import wall_rotation
from trident_common.nexus import AMPS, RADIANS, NexusDevices, NexusFormatError, read_nexus_file
from trident_common.pulse import Pulse
from trident_sim.controller import PulseCommand
from trident_sim.params import ParamError, RobotParams

MIN_JUMPS = 3  # fewer recorded jumps cannot identify even one parameter with a useful interval
MAX_JOINT_GAP = 0.02  # [s] a longer hole in the joint samples makes a jump unusable
MAX_MARKER_GAP = 0.05  # [s] ... and in the complete marker frames
REQUIRED_TOPICS = (names.GAIT_PULSE, names.JOINT_STATES, names.MOCAP_MARKERS)
REST_WINDOW = 0.1  # [s] samples averaged for the pose at rest before and after a pulse
APEX_MIN_RISE = 0.002  # [m] a smaller rise is no jump: its joint traces run to the pulse end
CURRENT_GUARD = 0.01  # [s] current samples this close to a step of the current are left out
TIE = 1e-6  # [s] stamps this close to a window's edge count as on it (bags round to ns)
# The robot must be still over the REST_WINDOW before a pulse: its pose there is the
# simulation's initial state at rest. Travel = the samples' linear trend over the window.
STILL_HEAD = 0.001  # [m] head travel above which the head is moving (markers: ~0.1 mm noise)
STILL_JOINT = 0.01  # [rad] joint travel (0.57 deg, 1.5 encoder counts) above which ... moving
NOT_STILL = 'not still before the pulse'  # the reason of a skipped or flagged jump
STILL_ACTIONS = ('skip', 'flag')


@dataclass(frozen=True)
class Stillness:
    """The check that the robot is still before each pulse (docs/calibration.md#inputs)."""

    head: float = STILL_HEAD  # [m]
    joint: float = STILL_JOINT  # [rad]
    action: str = 'skip'  # 'skip' the jump, or 'flag' it (kept, named in the report)

    def __post_init__(self) -> None:
        if self.action not in STILL_ACTIONS:
            raise ParamError(f'stillness action {self.action!r}: must be one of '
                             f'{", ".join(STILL_ACTIONS)}')
        for name in ('head', 'joint'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ParamError(f'stillness {name} threshold = {value!r}: must be finite '
                                 'and > 0')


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
    # Motor currents (index 0 = joint-1 motor) over the same window as the joint traces, and
    # over the rest window before the pulse (their scatter there is the sensor noise); empty
    # when the recording has none.
    t_current: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (L,) [s]
    current: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # (L, 2) [A]
    current_rest: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # (R, 2) [A]
    # Marker frame times of the end window (the last REST_WINDOW of the rest) over which
    # net_dx, net_dy were averaged; empty: the displacement at the end of the pulse.
    t_end: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (E,) [s]
    flags: tuple[str, ...] = ()  # why the jump is doubtful (kept: the stillness check's 'flag')


@dataclass
class Recording:
    """The usable jumps of one or more inputs, and what was skipped and why."""

    jumps: list[MeasuredJump]
    skipped: list[str]
    inputs: list[str]

    @property
    def flagged(self) -> list[str]:
        """Return the flags of the jumps kept with one, each with the jump's source."""
        return [f for j in self.jumps for f in j.flags]

    @property
    def not_still(self) -> int:
        """Return how many jumps were not still before their pulse (skipped or flagged)."""
        return sum(NOT_STILL in s for s in self.skipped + self.flagged)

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


def _hole(label: str, tt: np.ndarray, duration: float, gap: float) -> str | None:
    """Return why samples ``tt`` do not cover the pulse without a hole > ``gap``, or None."""
    inside = tt[(tt >= -gap) & (tt <= duration + gap)]
    if inside.size < 3:
        return f'no {label} samples during the pulse'
    edges = np.concatenate([[-gap / 2], inside, [duration + gap / 2]])
    hole = float(np.max(np.diff(np.clip(edges, -gap / 2, duration + gap / 2))))
    return f'{label} samples have a {hole * 1e3:.0f} ms gap' if hole > gap else None


def _window(t: np.ndarray, a: float, b: float) -> np.ndarray:
    """Return the samples in (a, b], both edges moved TIE later (out at a, in at b)."""
    return (t > a + TIE) & (t <= b + TIE)


def travel(t: np.ndarray, values: np.ndarray) -> float:
    """Return how far (K, C) samples at times (K,) move over REST_WINDOW by their trend.

    The largest |slope| of a straight-line fit, over the columns, times the window: the
    noise of single samples averages out of the slope, a drift or a landing does not.
    """
    if t.size < 3 or np.ptp(t) <= 0.0:
        return 0.0
    tc = t - t.mean()
    slope = tc @ (values - values.mean(axis=0)) / float(tc @ tc)
    return float(np.max(np.abs(slope))) * REST_WINDOW


def jump_from_samples(pulse: Pulse, t_joint: np.ndarray | None, gamma: np.ndarray | None,
                      t_head: np.ndarray, head: np.ndarray, theta1: np.ndarray, source: str,
                      t_current: np.ndarray | None = None, current: np.ndarray | None = None,
                      still: Stillness = Stillness()) -> MeasuredJump | str:
    """Cut one jump from time-aligned samples (times from the pulse start); a str = skipped.

    Joint samples, motor currents and head frames must cover the pulse, from at most one
    sample before its start to its end, without holes longer than MAX_JOINT_GAP (joints,
    currents) / MAX_MARKER_GAP (markers). Without joint samples (``t_joint`` None: a Nexus
    capture without angle channels) the joints are taken straight at the start, where the
    PD law holds them at rest, and the jump has no joint traces.

    The robot must be still over the REST_WINDOW before the pulse (head and joint travel
    below ``still``'s thresholds): a jump that starts while the robot still moves after a late
    landing has a wrong starting pose. It is skipped, or kept with a flag (``still.action``).
    """
    duration = PulseCommand(pulse).duration
    if pulse.rest_time < REST_WINDOW:
        return (f'{source}: rest {pulse.rest_time * 1e3:.0f} ms, the net rise needs '
                f'{REST_WINDOW * 1e3:.0f} ms at rest')
    streams = [('marker', t_head, head, MAX_MARKER_GAP)]
    if t_joint is not None:
        streams.append(('joint', t_joint, gamma, MAX_JOINT_GAP))
    if t_current is not None:
        streams.append(('current', t_current, current, MAX_JOINT_GAP))
    for label, tt, _, gap in streams:
        hole = _hole(label, tt, duration, gap)
        if hole is not None:
            return f'{source}: {hole}'
    if not all(np.all(np.isfinite(v)) for _, _, v, _ in streams):
        return f'{source}: non-finite samples'
    # Every window is closed on the right, open on the left, with its edges moved by TIE: a
    # sample on an edge is in or out the same whether its stamp was rounded up or down.
    before_h = _window(t_head, -REST_WINDOW, 0.0)
    after_h = _window(t_head, duration - REST_WINDOW, duration)
    before_j = None if t_joint is None else _window(t_joint, -REST_WINDOW, 0.0)
    # The currents at rest stop CURRENT_GUARD before the start: the PD law's damping term
    # steps the current up at the start, and the recorded start may be a sample late.
    before_c = None if t_current is None else \
        _window(t_current, -REST_WINDOW, -CURRENT_GUARD)
    if not (np.any(before_h) and np.any(after_h)
            and all(b is None or np.any(b) for b in (before_j, before_c))):
        return f'{source}: no samples at rest just before or at the end of the pulse'
    moved = [(f'head {travel(t_head[before_h], head[before_h]) * 1e3:.1f} mm',
              travel(t_head[before_h], head[before_h]) > still.head)]
    if t_joint is not None:
        d = travel(t_joint[before_j], gamma[before_j])
        moved.append((f'joints {math.degrees(d):.2f} deg', d > still.joint))
    flags: tuple[str, ...] = ()
    if any(m for _, m in moved):
        why = (f'{source}: {NOT_STILL} (in the {REST_WINDOW * 1e3:.0f} ms before it moved '
               f'{", ".join(w for w, _ in moved)}; limits {still.head * 1e3:.1f} mm, '
               f'{math.degrees(still.joint):.2f} deg)')
        if still.action == 'skip':
            return why
        flags = (why,)
    # The pose at rest is the mean of the last samples before the pulse: it is the initial
    # condition of every simulation of this jump, so its noise is averaged down.
    g0 = np.zeros(2) if t_joint is None else gamma[before_j].mean(axis=0)
    th1 = float(np.mean(theta1[before_h]))
    theta0 = np.array([th1, th1 + g0[0], th1 + g0[0] + g0[1]])
    start = head[before_h].mean(axis=0)
    during = _window(t_head, -2 * TIE, duration)  # the start's frame included
    # The highest frame, not a fitted vertex: the model is sampled at the same frame times.
    top = int(np.argmax(head[during, 1]))
    apex = float(head[during, 1][top])
    # Joint traces up to the apex frame: the landing (plastic impact, micro-hops) is the
    # least faithful part of the model and makes the residuals jump with the parameters.
    # They end with the extension at the latest: the simulation stops there (the head is
    # pinned, the command over), and after an apex re-attachment without slip the highest
    # frame is anywhere on the plateau.
    t_end = PulseCommand(pulse).t_extend_end
    t_apex = min(float(t_head[during][top]), t_end) if apex - start[1] > APEX_MIN_RISE \
        else t_end
    end = head[after_h].mean(axis=0)
    extra = {}
    if t_current is not None:
        # Not within CURRENT_GUARD of a step of the current: the damping term steps it at
        # the turn from compression to extension and at the end of the command, and the
        # landing's impact steps the joint rates; a few ms of error in the recorded start
        # or in the event's time would charge such a step to the parameters.
        t_turn = PulseCommand(pulse).t_compress
        keep_c = (_window(t_current, 0.0, t_apex - CURRENT_GUARD)
                  & (np.abs(t_current - t_turn) > CURRENT_GUARD / 2 + TIE))
        extra = {'t_current': t_current[keep_c], 'current': current[keep_c],
                 'current_rest': current[before_c]}
    if t_joint is None:
        tj, gj = np.zeros(0), np.zeros((0, 2))
    else:
        keep = _window(t_joint, 0.0, t_apex)
        tj, gj = t_joint[keep], gamma[keep]
    return MeasuredJump(pulse, tj, gj, theta0, t_head[during], apex - start[1],
                        float(end[0] - start[0]), float(end[1] - start[1]), source, **extra,
                        t_end=t_head[after_h], flags=flags)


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


def read_bag(path: str | pathlib.Path, params: RobotParams, *, currents: bool = True,
             still: Stillness = Stillness()) -> Recording:
    """Read the jumps of one rosbag2 directory recorded by this stack.

    Topics are found under their absolute names in the root namespace (``/joint_states``).

    :param currents: use ``/trident/motor_state`` when the bag has it.
    :raises RecordingError: a missing bag or a needed topic absent (named).
    """
    from rosbags.highlevel import AnyReader, AnyReaderError

    path = pathlib.Path(path)
    if not path.exists():
        raise RecordingError(f'{path}: no such bag')
    optional = (names.PULSE_STATUS, names.MOTOR_STATE) if currents else (names.PULSE_STATUS,)
    wanted = {names.absolute(t): t for t in (*REQUIRED_TOPICS, *optional)}
    msgs: dict[str, list[Any]] = {t: [] for t in wanted.values()}
    try:
        with AnyReader([path], default_typestore=_typestore()) as reader:
            present = {c.topic for c in reader.connections}
            missing = sorted(a for a, t in wanted.items() if t in REQUIRED_TOPICS
                             and a not in present)
            if missing:
                raise RecordingError(f'{path}: the bag lacks {", ".join(missing)} (has '
                                     f'{", ".join(sorted(present)) or "no topics"})')
            conns = [c for c in reader.connections if c.topic in wanted]
            for conn, _, raw in reader.messages(connections=conns):
                msgs[wanted[conn.topic]].append(reader.deserialize(raw, conn.msgtype))
    except AnyReaderError as exc:
        raise RecordingError(f'{path}: cannot read the bag: {exc}') from None
    return jumps_from_messages(msgs[names.GAIT_PULSE], msgs[names.JOINT_STATES],
                               msgs[names.MOCAP_MARKERS], msgs[names.PULSE_STATUS], params,
                               str(path), motors=msgs.get(names.MOTOR_STATE, []), still=still)


def jumps_from_messages(pulses: Sequence[Any], joints: Sequence[Any], markers: Sequence[Any],
                        statuses: Sequence[Any], params: RobotParams, label: str, *,
                        motors: Sequence[Any] = (), still: Stillness = Stillness()
                        ) -> Recording:
    """Cut the jumps out of deserialised messages (GaitPulse, JointState, MarkerSet, status).

    A pulse starts at its COMPRESSING status stamp when the bag has /trident/pulse_status
    (pulses never started, rejected or aborted are skipped), else at its GaitPulse stamp.
    MotorState messages (``motors``), when given, add the motor currents to every jump.
    """
    tj = np.array([_stamp(m) for m in joints])
    gam = np.array([list(m.position[:2]) for m in joints], float).reshape(-1, 2)
    order = np.argsort(tj, kind='stable')
    tj, gam = tj[order], gam[order]
    tc = cur = None
    if motors:
        tc = np.array([_stamp(m) for m in motors])
        cur = np.array([list(m.current[:2]) for m in motors], float).reshape(-1, 2)
        order = np.argsort(tc, kind='stable')
        tc, cur = tc[order], cur[order]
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
        jump = jump_from_samples(pulse, tj - t0, gam, th - t0, head, np.array(theta1), source,
                                 None if tc is None else tc - t0, cur, still)
        if isinstance(jump, str):
            skipped.append(jump)
        else:
            jumps.append(jump)
    return Recording(jumps, skipped, [label])


# -- Nexus captures with a pulse log -----------------------------------------------------
PULSE_LOG_COLUMNS = ('start', 'gamma_max', 'omega_c', 'omega_e', 'rest_time')  # required
PULSE_LOG_OPTIONAL = ('id', 'regime')


@dataclass(frozen=True)
class LoggedPulse:
    """One row of a pulse log: the pulse and its start in the capture's clock."""

    pulse: Pulse
    start: float  # [s] capture time (frame / capture rate) of the pulse start
    regime: str = ''


def read_pulse_log(path: str | pathlib.Path) -> list[LoggedPulse]:
    """Read a pulse log (CSV, docs/calibration.md#pulse-log), SI units.

    Columns by header name, in any order: ``start`` [s], ``gamma_max`` [rad], ``omega_c``
    [rad/s, signed], ``omega_e`` [rad/s], ``rest_time`` [s]; optional ``id`` (default: the
    row number) and ``regime`` (a label). Lines starting with ``#`` and blank lines are
    skipped.

    :raises RecordingError: a missing file or column, a cell that is not a number, a pulse
        that is not physical, pulses that overlap or repeat an id (line named).
    """
    import csv

    path = pathlib.Path(path)
    try:
        text = path.read_text(encoding='utf-8-sig')
    except FileNotFoundError:
        raise RecordingError(f'{path}: no such pulse log') from None
    except (OSError, UnicodeDecodeError) as exc:
        raise RecordingError(f'{path}: cannot read the pulse log: {exc}') from None
    rows = [(n, line) for n, line in enumerate(text.splitlines(), 1)
            if line.strip() and not line.lstrip().startswith('#')]
    if not rows:
        raise RecordingError(f'{path}: the pulse log is empty (expected a header '
                             f'{",".join(PULSE_LOG_COLUMNS)} and one row per pulse)')
    header_line, header = rows[0][0], [c.strip() for c in next(csv.reader([rows[0][1]]))]
    missing = [c for c in PULSE_LOG_COLUMNS if c not in header]
    if missing:
        raise RecordingError(f'{path}:{header_line}: the pulse log header lacks '
                             f'{", ".join(missing)} (has {", ".join(header)}; SI units: s, '
                             'rad, rad/s)')
    unknown = [c for c in header if c not in PULSE_LOG_COLUMNS + PULSE_LOG_OPTIONAL]
    if unknown:
        raise RecordingError(f'{path}:{header_line}: unknown pulse log column '
                             f'{", ".join(unknown)} (known: '
                             f'{", ".join(PULSE_LOG_COLUMNS + PULSE_LOG_OPTIONAL)})')
    out: list[LoggedPulse] = []
    for k, (n, line) in enumerate(rows[1:]):
        cells = [c.strip() for c in next(csv.reader([line]))]
        if len(cells) != len(header):
            raise RecordingError(f'{path}:{n}: {len(cells)} cells, the header has '
                                 f'{len(header)}')
        row = dict(zip(header, cells, strict=True))
        values = {}
        for col in PULSE_LOG_COLUMNS + (('id',) if 'id' in row else ()):
            try:
                values[col] = float(row[col])
            except ValueError:
                raise RecordingError(f'{path}:{n}: {col} {row[col]!r} is not a number') \
                    from None
            if not math.isfinite(values[col]):
                raise RecordingError(f'{path}:{n}: {col} is {row[col]}: must be finite')
        pid = values.get('id', float(k))
        if pid != int(pid) or pid < 0:
            raise RecordingError(f'{path}:{n}: id {row.get("id")!r}: must be an integer >= 0')
        pulse = Pulse(values['gamma_max'], values['omega_c'], values['omega_e'],
                      values['rest_time'], id=int(pid))
        try:
            PulseCommand(pulse)
        except ParamError as exc:
            raise RecordingError(f'{path}:{n}: {exc}') from None
        out.append(LoggedPulse(pulse, values['start'], row.get('regime', '')))
    ids = [lp.pulse.id for lp in out]
    if len(set(ids)) != len(ids):
        raise RecordingError(f'{path}: pulse ids repeat ({sorted(ids)})')
    ordered = sorted(out, key=lambda lp: lp.start)
    for a, b in zip(ordered[:-1], ordered[1:], strict=True):
        if a.start + PulseCommand(a.pulse).duration > b.start + 1e-9:
            raise RecordingError(f'{path}: pulse {a.pulse.id} (start {a.start:.3f} s) runs '
                                 f'into pulse {b.pulse.id} (start {b.start:.3f} s): starts '
                                 'must be in seconds, each after the previous pulse ended')
    return out


def write_pulse_log(path: str | pathlib.Path, pulses: Sequence[Pulse],
                    starts: Sequence[float], regimes: Sequence[str] | None = None) -> None:
    """Write a pulse log that :func:`read_pulse_log` reads (full float precision)."""
    lines = ['# Trident pulse log: starts in the capture clock (frame / rate); SI units',
             'id,start,gamma_max,omega_c,omega_e,rest_time,regime']
    for k, (p, t) in enumerate(zip(pulses, starts, strict=True)):
        regime = regimes[k] if regimes else ''
        lines.append(f'{p.id},{float(t)!r},{float(p.gamma_max)!r},{float(p.omega_c)!r},'
                     f'{float(p.omega_e)!r},'
                     f'{p.rest_time!r},{regime}')
    pathlib.Path(path).write_text('\n'.join(lines) + '\n')


# Devices channel units -> factor to SI; channels in V (or mV) are scaled by the CLI's scale
def _channels(devices: NexusDevices, chans: Sequence[str], scale: float,
              direct: dict[str, float], what: str, source: str) -> np.ndarray:
    """Return Devices channels ``chans`` (two) in SI, (K, 2)."""
    try:
        return devices.pair_in_si(chans, scale, direct, what)
    except KeyError as exc:
        raise RecordingError(f'{source}: {exc.args[0]}') from None
    except ValueError as exc:
        message = str(exc)
        raise RecordingError(message if message.startswith(what) else f'{source}: {message}') \
            from None


@dataclass(frozen=True)
class NexusChannels:
    """Which Nexus Devices channels carry joint angles and motor currents (None: absent)."""

    angles: tuple[str, str] | None = None
    angle_scale: float = 1.0  # [rad/V] for channels in V (rad or deg: as they are)
    currents: tuple[str, str] | None = None
    current_scale: float = 1.0  # [A/V] for channels in V (A or mA: as they are)


def read_nexus_capture(path: str | pathlib.Path, pulse_log: str | pathlib.Path,
                       params: RobotParams, channels: NexusChannels = NexusChannels(), *,
                       time_offset: float = 0.0, still: Stillness = Stillness()) -> Recording:
    """Read the jumps of a Vicon Nexus CSV capture and its pulse log.

    The head comes from the Trajectories markers head1..head4 (frames with one occluded are
    dropped), time = frame / capture rate; joint angles and motor currents come from the
    Devices channels named in ``channels``, on the same time base. docs/calibration.md.

    :param time_offset: [s] added to the pulse log's starts to put them in capture time.
    :raises RecordingError: a missing or malformed file, no head markers, a missing channel,
        or pulse log times outside the capture (each named).
    """
    path = pathlib.Path(path)
    if not path.is_file():
        raise RecordingError(f'{path}: no such Nexus capture')
    logged = read_pulse_log(pulse_log)
    try:
        traj, devices = read_nexus_file(path)
    except NexusFormatError as exc:
        raise RecordingError(f'not a readable Nexus CSV export: {exc}') from None
    except (OSError, UnicodeDecodeError) as exc:
        raise RecordingError(f'{path}: cannot read: {exc}') from None
    missing = [m for m in names.HEAD_MARKERS if m not in traj.markers]
    if missing:
        raise RecordingError(f'{path}: the Trajectories lack the head markers '
                             f'{", ".join(missing)} (markers: {", ".join(traj.markers) or "none"}'
                             f'); calibrate needs {", ".join(names.HEAD_MARKERS)} on link 1 '
                             '(docs/contract.md#markers)')
    scale = 1e-3 if traj.units == 'mm' else 1.0
    cols = [traj.markers.index(m) for m in names.HEAD_MARKERS]
    world = traj.positions[:, cols] * scale
    complete = np.all(np.isfinite(world), axis=(1, 2))
    th = traj.times[complete]
    if th.size < 2:
        raise RecordingError(f'{path}: fewer than two frames with all four head markers')
    heads, theta1 = zip(*(head_from_frame(w, params.alpha) for w in world[complete]),
                        strict=True)
    head, th1 = np.array(heads), np.array(theta1)
    tj = gam = tc = cur = None
    if channels.angles or channels.currents:
        if devices is None:
            raise RecordingError(f'{path}: Devices channels named (joint angles or currents) '
                                 'but the file has no Devices section')
        t_dev = devices.times(traj.rate)
        if channels.angles:
            tj, gam = t_dev, _channels(devices, channels.angles, channels.angle_scale,
                                       RADIANS, 'angle', str(path))
        if channels.currents:
            tc, cur = t_dev, _channels(devices, channels.currents, channels.current_scale,
                                       AMPS, 'current', str(path))
    span = (float(th[0]), float(th[-1]))
    frame = 1.0 / traj.rate  # the last frame stands for the frame period after it
    outside = [lp for lp in logged if lp.start + time_offset < span[0]
               or lp.start + time_offset + PulseCommand(lp.pulse).duration > span[1] + frame]
    if outside:
        shown = ', '.join(f'{lp.pulse.id} ({lp.start + time_offset:.3f} .. '
                          f'{lp.start + time_offset + PulseCommand(lp.pulse).duration:.3f} s)'
                          for lp in outside[:5])
        raise RecordingError(f'{pulse_log}: {len(outside)} of {len(logged)} pulses lie outside '
                             f'the capture {path} ({span[0]:.3f} .. {span[1]:.3f} s): pulse '
                             f'{shown}; the starts must be in the capture clock (frame / '
                             'rate), see --pulse-time-offset')
    label = str(path)
    jumps, skipped = [], []
    for lp in logged:
        t0 = lp.start + time_offset
        source = f'{label} pulse {lp.pulse.id}' + (f' ({lp.regime})' if lp.regime else '')
        jump = jump_from_samples(lp.pulse, None if tj is None else tj - t0, gam, th - t0, head,
                                 th1, source, None if tc is None else tc - t0, cur, still)
        (skipped if isinstance(jump, str) else jumps).append(jump)
    return Recording(jumps, skipped, [label])


def read_inputs(paths: Iterable[str], params: RobotParams, *,
                pulse_logs: Sequence[str] = (), channels: NexusChannels = NexusChannels(),
                pulse_time_offset: float = 0.0, currents: bool = True,
                still: Stillness = Stillness()) -> Recording:
    """Read and merge every input: bag directories, and Nexus CSV files with their logs.

    The Nexus captures (``*.csv`` files) take the ``pulse_logs`` in order, one each.

    :raises RecordingError: as :func:`read_bag` and :func:`read_nexus_capture`; a Nexus
        capture without a pulse log, or logs without a capture.
    """
    paths = list(paths)
    nexus = [p for p in paths if pathlib.Path(p).suffix.lower() == '.csv']
    if len(pulse_logs) != len(nexus):
        if not pulse_logs:
            raise RecordingError(f'{nexus[0]}: a Nexus capture needs its pulse log: give '
                                 '--pulses FILE (docs/calibration.md#pulse-log)')
        raise RecordingError(f'{len(nexus)} Nexus captures and {len(pulse_logs)} pulse logs '
                             '(--pulses): give one pulse log per capture, in order')
    logs = dict(zip(nexus, pulse_logs, strict=True))
    if not currents:
        channels = replace(channels, currents=None)
    merged = Recording([], [], [])
    for path in paths:
        if path in logs:
            rec = read_nexus_capture(path, logs[path], params, channels,
                                     time_offset=pulse_time_offset, still=still)
        else:
            rec = read_bag(path, params, currents=currents, still=still)
        merged.jumps += rec.jumps
        merged.skipped += rec.skipped
        merged.inputs += rec.inputs
    return merged
