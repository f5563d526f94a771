"""Split a head trajectory into jumps and measure each one (pure numpy).

A jump is one stance plus one flight (docs/model.md#transitions). In stance the head is pinned,
so the head track is a staircase: holds separated by motion. A *hold* is a frame inside a window of
``hold_frames`` frames whose x and y span less than ``hold_tolerance``. A motion run between two
holds is a jump when the head rises (or moves sideways) more than ``min_jump`` from the
preceding hold.

Per jump (all in the wall frame, head point):
- lift-off: the last frame within ``hold_tolerance / 2`` of the stance position;
- apex: the highest sample after lift-off, refined between frames by a quadratic through the
  rising samples; re-attachment happens there (plastic impact);
- apex rise / lateral displacement: apex minus stance position (x at the apex from the
  re-attached head when it holds laterally, see ``_refine_apex``);
- net rise: the position ``settle_time`` after the apex (or just before the next lift-off, if
  that comes first) minus the stance position; slip = apex y minus that settled y;
- start: the pulse onset when telemetry is given (where the joint torque switches on, or from
  the joint angles without torques, see ``_onset``), searched from the previous re-attachment
  (for the first jump from the start of the first hold or of the telemetry, whichever is
  earlier: the head is pinned in stance, so a hold that opens the data may begin mid-stance);
  otherwise the previous re-attachment (or the start of the first hold);
- motor work: ``W = integral k_T * gear_ratio * (gdot1 i1 + gdot2 i2) dt`` from start to apex
  (docs/model.md#efficiency: motor work from pulse start to apex), from joint torques if no
  currents;
- efficiency ``M g apex_rise / W`` and specific resistance ``1 / efficiency``
  (docs/model.md#efficiency).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass
import enum
import math

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from trident_common.robot import default_robot
from trident_mocap.markers import HeadTrack

_ROBOT = default_robot()
G = _ROBOT.gravity  # [m/s^2]
TOTAL_MASS = _ROBOT.total_mass  # [kg], three links
K_T_JOINT = _ROBOT.torque_constant  # [N*m/A], joint side, installed motor
MAX_TELEMETRY_GAP = 3.0  # [steps] longer telemetry gaps inside a jump leave its work unknown
ONSET_TORQUE_FRACTION = 0.25  # [-] of the peak torque before lift-off, see _onset


class MetricsError(ValueError):
    """Metrics parameters or telemetry are unusable."""


class Direction(enum.IntEnum):
    """Jump direction, numbered as trident_msgs/JumpMetrics.DIRECTION_*."""

    VERTICAL = 0
    LEFT = 1
    RIGHT = 2


@dataclass(frozen=True)
class MetricsParams:
    """Robot constants and jump-detection thresholds, SI units."""

    total_mass: float = TOTAL_MASS  # [kg] M in M g dy / W
    k_t: float = K_T_JOINT  # [N*m/A] torque constant
    gear_ratio: float = 1.0  # [-] joint torque = k_t * gear_ratio * i (1: k_t is joint-side)
    g: float = G  # [m/s^2]
    hold_frames: int = 3  # [frames] window of a hold
    hold_tolerance: float = 1e-3  # [m] span of a hold window
    min_jump: float = 3e-3  # [m] rise or sideways move that makes a motion run a jump
    settle_time: float = 0.3  # [s] after the apex, where the net rise is measured
    vertical_threshold: float = 1e-3  # [m] |lateral| below this: direction VERTICAL
    max_gap_frames: int = 10  # [frames] more gap frames in a jump: flagged invalid
    onset_tolerance: float = 0.02  # [rad] pulse onset search, see module docstring
    power_source: str = 'auto'  # 'current', 'torque' or 'auto' (current when present)

    def __post_init__(self) -> None:
        positive = ('total_mass', 'g', 'hold_tolerance', 'min_jump', 'settle_time')
        for name in positive:
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise MetricsError(f'{name} = {value}: must be a finite number > 0')
        if not (math.isfinite(self.k_t) and self.k_t >= 0.0 and self.gear_ratio > 0.0):
            raise MetricsError(f'k_t {self.k_t} must be >= 0 and gear_ratio '
                               f'{self.gear_ratio} > 0')
        if self.hold_frames < 2 or self.max_gap_frames < 0:
            raise MetricsError(f'hold_frames {self.hold_frames} must be >= 2 and '
                               f'max_gap_frames {self.max_gap_frames} >= 0')
        if self.power_source not in ('auto', 'current', 'torque'):
            raise MetricsError(f'power_source {self.power_source!r}: expected auto, current '
                               'or torque')


@dataclass
class Telemetry:
    """Joint telemetry on one time base: angles, speeds, and currents and/or torques."""

    t: np.ndarray  # (K,) [s]
    gamma: np.ndarray  # (K, 2) [rad]
    gamma_dot: np.ndarray  # (K, 2) [rad/s]
    current: np.ndarray | None = None  # (K, 2) [A]
    torque: np.ndarray | None = None  # (K, 2) [N*m] joint torque

    @classmethod
    def from_streams(cls, t: np.ndarray, gamma: np.ndarray, gamma_dot: np.ndarray,
                     torque: np.ndarray | None = None, current_t: np.ndarray | None = None,
                     current: np.ndarray | None = None) -> Telemetry:
        """Build telemetry, resampling currents stamped ``current_t`` onto the joint times."""
        t = np.asarray(t, dtype=float)
        order = np.argsort(t, kind='stable')
        t = t[order]
        cur = None
        if current is not None and current_t is not None and len(current_t):
            ct = np.asarray(current_t, dtype=float)
            co = np.argsort(ct, kind='stable')
            c = np.asarray(current, dtype=float)[co]
            cur = np.stack([np.interp(t, ct[co], c[:, j]) for j in range(2)], axis=1)
            # np.interp holds the end values; outside the current stream's span (a motor topic
            # that started late or stopped early) the current is unknown, not constant.
            cur[(t < ct[co[0]]) | (t > ct[co[-1]])] = np.nan
        tq = None if torque is None else np.asarray(torque, dtype=float)[order]
        return cls(t=t, gamma=np.asarray(gamma, dtype=float)[order],
                   gamma_dot=np.asarray(gamma_dot, dtype=float)[order], current=cur, torque=tq)

    def has_torque(self, params: MetricsParams) -> bool:
        """Return whether currents or torques (as ``params.power_source`` picks) are present."""
        if params.power_source == 'current':
            return self.current is not None
        if params.power_source == 'torque':
            return self.torque is not None
        return self.current is not None or self.torque is not None

    def joint_torque(self, params: MetricsParams) -> np.ndarray:
        """Return the (K, 2) joint torques [N*m], ``k_t * gear_ratio * i`` or as recorded.

        :raises MetricsError: if the chosen source is absent.
        """
        use_current = params.power_source == 'current' or (
            params.power_source == 'auto' and self.current is not None)
        if use_current:
            if self.current is None:
                raise MetricsError('power_source=current but no motor currents were recorded')
            tau = params.k_t * params.gear_ratio * self.current
        else:
            if self.torque is None:
                raise MetricsError('no motor currents or joint torques: cannot compute work')
            tau = self.torque
        return tau

    def joint_power(self, params: MetricsParams) -> np.ndarray:
        """Return the (K, 2) mechanical power per joint [W].

        :raises MetricsError: if the chosen power source is absent.
        """
        return self.joint_torque(params) * self.gamma_dot

    def __len__(self) -> int:
        return len(self.t)


@dataclass
class JumpRecord:
    """Metrics of one jump, SI units (fields as trident_msgs/JumpMetrics plus extras)."""

    index: int
    direction: Direction
    start_time: float  # [s]
    liftoff_time: float  # [s]
    apex_time: float  # [s] = re-attachment
    settle_time: float  # [s] where the net rise is measured
    apex_rise: float  # [m]
    net_rise: float  # [m]
    lateral_displacement: float  # [m] at the apex, + = right
    slip: float  # [m] >= 0
    stance_duration: float  # [s]
    flight_duration: float  # [s]
    duration: float  # [s] start to re-attachment
    motor_work: float  # [J] signed, start to apex; NaN without telemetry
    motor_work_positive: float  # [J] positive-only
    efficiency: float  # M g apex_rise / W
    specific_resistance: float  # 1 / efficiency
    gap_frames: int
    valid: bool
    start_x: float  # [m] stance position
    start_y: float  # [m]
    apex_frame: int
    settle_frame: int

    def as_row(self) -> dict[str, object]:
        """Return the record as a flat dict (direction by name) for tables."""
        row = asdict(self)
        row['direction'] = self.direction.name.lower()
        return row


def _runs(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return (starts, ends) of the True runs of ``mask`` (end exclusive)."""
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return np.flatnonzero(d == 1), np.flatnonzero(d == -1)


def held_mask(xy: np.ndarray, frames: int, tolerance: float) -> np.ndarray:
    """Return the frames inside a window of ``frames`` frames spanning < ``tolerance`` in x, y.

    Windows with a NaN are never still.
    """
    n = len(xy)
    if n < frames:
        return np.zeros(n, dtype=bool)
    win = sliding_window_view(xy, frames, axis=0)  # (n - frames + 1, 2, frames)
    span = win.max(axis=2) - win.min(axis=2)
    still = (span < tolerance).all(axis=1)
    return np.convolve(still.astype(np.int32), np.ones(frames, np.int32))[:n] > 0


def _cumulative(t: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Return the cumulative trapezoid integral of ``p`` over ``t``, starting at 0."""
    out = np.zeros(len(t))
    if len(t) > 1:
        out[1:] = np.cumsum(0.5 * (p[1:] + p[:-1]) * np.diff(t))
    return out


@dataclass
class _Work:
    """Cumulative work integrals on the telemetry time base."""

    t: np.ndarray
    signed: np.ndarray
    positive: np.ndarray
    step: float  # [s] typical telemetry step
    unknown: np.ndarray  # cumulative count of samples whose power is unknown (NaN)

    @classmethod
    def from_power(cls, t: np.ndarray, power: np.ndarray) -> _Work:
        """Integrate the (K, 2) joint power [W]; NaN samples count as unknown, not as zero."""
        bad = ~np.isfinite(power).all(axis=1)
        p = np.where(bad[:, None], 0.0, power)
        return cls(t, _cumulative(t, p.sum(axis=1)),
                   _cumulative(t, np.clip(p, 0.0, None).sum(axis=1)),
                   float(np.median(np.diff(t))), np.cumsum(bad))

    def between(self, t0: float, t1: float) -> tuple[float, float]:
        """Return (signed, positive-only) work over [t0, t1]; NaN if not covered.

        Also NaN when telemetry is missing inside the window (a step over
        ``MAX_TELEMETRY_GAP`` typical steps, or a sample without power): lost samples would
        make the integral wrong.
        """
        if len(self.t) < 2 or t0 < self.t[0] or t1 > self.t[-1] or t1 <= t0:
            return math.nan, math.nan
        lo, hi = np.searchsorted(self.t, [t0, t1])
        steps = np.diff(self.t[max(lo - 1, 0):hi + 1])
        if len(steps) and steps.max() > MAX_TELEMETRY_GAP * self.step:
            return math.nan, math.nan
        a, b = max(lo - 1, 0), min(hi, len(self.t) - 1)
        if self.unknown[b] - (self.unknown[a - 1] if a else 0) > 0:
            return math.nan, math.nan
        s = np.interp([t0, t1], self.t, self.signed)
        p = np.interp([t0, t1], self.t, self.positive)
        return float(s[1] - s[0]), float(p[1] - p[0])


def _median_xy(xy: np.ndarray, lo: int, hi: int) -> np.ndarray:
    """Return the median point of ``xy[lo:hi]`` (finite rows only; NaN if none)."""
    seg = xy[max(lo, 0):max(hi, lo + 1)]
    seg = np.sort(seg[np.isfinite(seg).all(axis=1)], axis=0)  # np.median is slow on tiny arrays
    k = len(seg)
    return 0.5 * (seg[(k - 1) // 2] + seg[k // 2]) if k else np.full(2, np.nan)


@dataclass
class _Run:
    """A motion run between two holds."""

    hold_start: int
    start: int  # first moving frame
    end: int  # first frame of the next hold (or len)
    complete: bool  # the next hold and the apex search window are in the data
    p0: np.ndarray
    is_jump: bool


def _motion_runs(track: HeadTrack, params: MetricsParams, margin: int) -> list[_Run]:
    w, n = params.hold_frames, len(track)
    starts, ends = _runs(held_mask(track.xy, w, params.hold_tolerance))
    runs = []
    for k, (hs, he) in enumerate(zip(starts, ends, strict=True)):
        if he >= n:
            break
        nxt = int(starts[k + 1]) if k + 1 < len(starts) else n
        complete = nxt < n and nxt + w + margin <= n
        p0 = _median_xy(track.xy, max(hs, he - w + 1 - 10), he - w + 1)
        # A jump rises or moves sideways; a slip alone (down) is not a jump.
        d = track.xy[he:min(nxt + w, n)] - p0
        reach = np.maximum(d[:, 1], np.abs(d[:, 0]))
        is_jump = bool(np.isfinite(reach).any() and np.nanmax(reach) > params.min_jump)
        runs.append(_Run(int(hs), int(he), nxt, complete, p0, is_jump))
    return runs


def _onset(tel: Telemetry | None, params: MetricsParams, t0: float, t1: float) -> float:
    """Return the pulse onset in [t0, t1], or NaN if no telemetry covers it.

    With torques (or currents): the last sample where the summed |torque| is below
    ``ONSET_TORQUE_FRACTION`` of its peak in the window; the PD command's rate term switches the
    torque on in a step at the pulse start. Angles only: the last sample where
    ``|gamma1| + |gamma2|`` is within ``onset_tolerance`` of its minimum.
    """
    if tel is None or not len(tel):
        return math.nan
    sel = np.flatnonzero((tel.t >= t0) & (tel.t <= t1))
    if not len(sel):
        return math.nan
    s = np.abs(tel.joint_torque(params)[sel]).sum(axis=1) if tel.has_torque(params) else None
    known = None if s is None else np.isfinite(s)
    if known is not None and known.any():
        # Only where the torque is known: a window partly before the current stream began
        # would otherwise have no low sample and put the onset at the window start.
        sel, s = sel[known], s[known]
        near = np.flatnonzero(s < ONSET_TORQUE_FRACTION * s.max())
    else:
        s = np.abs(tel.gamma[sel]).sum(axis=1)
        near = np.flatnonzero(s <= np.nanmin(s) + params.onset_tolerance)
    return float(tel.t[sel[near[-1]]]) if len(near) else float(tel.t[sel[0]])


# Quadratic least-squares fit on four equally spaced samples ending at the highest one.
_QUAD_U = np.array([-3.0, -2.0, -1.0, 0.0])
_QUAD_PINV = np.linalg.pinv(np.vander(_QUAD_U, 3))


def _refine_apex(t: np.ndarray, xy: np.ndarray, measured: np.ndarray, i: int,
                 params: MetricsParams) -> tuple[float, float, float]:
    """Return the apex (time, x, y) refined between frames.

    The head re-attaches at the apex (and may slip down at once), so y comes from the last four
    measured rising samples (``i - 3 .. i`` without gaps): the vertex of a quadratic, if
    concave and within one frame of sample ``i``. x: once re-attached the head holds
    laterally (slip is down the wall), so if
    the first ``hold_frames`` measured samples after ``i`` hold in x, x is their median;
    otherwise the quadratic in x at the vertex time. Interpolated samples are left out of the
    hold: a gap spanning the re-attachment is filled by a line from the last flight sample to
    the held position, which would break the hold (or pull it) by up to a frame's sideways
    travel, 2 mm and more in a lateral jump.
    """
    t_apex, x_apex, y_apex = float(t[i]), float(xy[i, 0]), float(xy[i, 1])
    w = params.hold_frames
    seen = i + 1 + np.flatnonzero(measured[i + 1:i + 1 + 3 * w])[:w]
    after = xy[seen, 0]
    held_x = len(after) == w and bool(np.isfinite(after).all()) and bool(
        np.ptp(after) < params.hold_tolerance)
    if held_x:
        ordered = np.sort(after)
        x_apex = 0.5 * float(ordered[(w - 1) // 2] + ordered[w // 2])
    lo = max(i - 5, 0)
    rise = lo + np.flatnonzero(measured[lo:i + 1])[-4:]  # interpolated samples bend the fit
    if i < 1 or len(rise) < 4 or not np.isfinite(xy[rise]).all():
        return t_apex, x_apex, y_apex
    dt = float(t[i] - t[i - 1])
    seg = xy[rise]
    # Least-squares quadratics in u = time / dt; the frame grid makes u = -3, -2, -1, 0.
    u = (t[rise] - t[i]) / dt
    uniform = rise[0] == i - 3 and abs(u[0] + 3.0) < 0.05 and abs(u[1] + 2.0) < 0.05
    fit = _QUAD_PINV if uniform else np.linalg.pinv(np.vander(u, 3))
    cy = fit @ seg[:, 1]
    if cy[0] >= 0.0:
        return t_apex, x_apex, y_apex
    # Sample i is the highest, so the apex lies within one frame of it.
    uv = min(max(-cy[1] / (2.0 * cy[0]), -1.0), 1.0)
    if not held_x:
        x_apex = float(np.polyval(fit @ seg[:, 0], uv))
    return float(t[i] + uv * dt), x_apex, float(np.polyval(cy, uv))


def _direction(dx: float, threshold: float) -> Direction:
    if not math.isfinite(dx) or abs(dx) < threshold:
        return Direction.VERTICAL
    return Direction.RIGHT if dx > 0 else Direction.LEFT


def detect_jumps(track: HeadTrack, params: MetricsParams, telemetry: Telemetry | None = None,
                 *, prev_attach_time: float | None = None, first_index: int = 0,
                 after_frame: int | None = None, margin: int | None = None
                 ) -> list[JumpRecord]:
    """Split ``track`` into jumps and measure each one.

    A jump is reported only when its settle window (and ``margin`` frames after it, default
    the track's gap-interpolation bound) is in the data, so a live caller re-running this on
    a growing buffer reports the same jumps as one run over the whole recording.

    :param track: head track on a contiguous frame grid.
    :param params: constants and thresholds.
    :param telemetry: optional joint telemetry for the onset and the motor work.
    :param prev_attach_time: re-attachment time of the jump before the track's first one.
    :param first_index: index given to the first jump reported.
    :param after_frame: report only jumps whose apex frame is after this one (already seen).
    :param margin: frames required after the settle window.
    :return: the jumps in time order.
    """
    n = len(track)
    if n < params.hold_frames + 2:
        return []
    margin = track.max_gap if margin is None else margin
    dt = float(np.median(np.diff(track.t))) if n > 1 else 0.01
    settle_frames = max(1, int(round(params.settle_time / dt))) if dt > 0 else 1
    xy, t = track.xy, track.t
    work = None
    if telemetry is not None and len(telemetry) > 1 and telemetry.has_torque(params):
        work = _Work.from_power(telemetry.t, telemetry.joint_power(params))
    runs = _motion_runs(track, params, margin)
    jumps: list[JumpRecord] = []
    attach = prev_attach_time
    for k, run in enumerate(runs):
        if not run.is_jump:
            continue
        if not run.complete:
            break
        a, p0 = run.start, run.p0
        seg = xy[a:min(run.end + params.hold_frames, n), 1]
        apex = a + int(np.nanargmax(seg))  # finite: is_jump found a rise in this window
        settle_end = apex + settle_frames
        later = runs[k + 1:]
        if later and not later[0].complete and later[0].start <= settle_end:
            break  # an unfinished motion run could still turn out to be the next jump
        nxt = next((r for r in later if r.is_jump), None)
        if nxt is not None and nxt.start <= settle_end:
            # Settled where the next stance position is measured, before its lift-off.
            settle_end, p1 = max(apex + 1, nxt.start - params.hold_frames + 1), nxt.p0
        elif settle_end + params.hold_frames + margin > n:
            break
        else:
            p1 = _median_xy(xy, settle_end - params.hold_frames, settle_end)
        t_apex, x_apex, y_apex = _refine_apex(t, xy, track.measured, apex, params)
        if after_frame is not None and track.frames[apex] <= after_frame:
            attach = t_apex
            continue
        dev = np.linalg.norm(xy[run.hold_start:a + 1] - p0, axis=1)
        inside = np.flatnonzero(dev <= params.hold_tolerance / 2)
        liftoff = run.hold_start + int(inside[-1]) if len(inside) else a - 1
        stance_start = float(t[run.hold_start]) if attach is None else attach
        search_from = stance_start
        if attach is None and telemetry is not None and len(telemetry):
            # The first hold may begin mid-stance (a marker stream that joined late, the
            # head pinned all stance long): the pulse onset can precede it, in the telemetry.
            search_from = min(stance_start, float(telemetry.t[0]))
        onset = _onset(telemetry, params, search_from, float(t[liftoff]))
        start = onset if math.isfinite(onset) else stance_start
        w_signed, w_pos = (math.nan, math.nan) if work is None else work.between(start, t_apex)
        apex_rise = y_apex - float(p0[1])
        eff = params.total_mass * params.g * apex_rise / w_signed if w_signed > 0 else math.nan
        i0 = int(np.searchsorted(t, start))
        gaps = int(np.count_nonzero(~track.measured[i0:settle_end]))
        net = float(p1[1] - p0[1])
        dx = x_apex - float(p0[0])
        ok = gaps <= params.max_gap_frames and all(map(math.isfinite, (apex_rise, net, dx)))
        jumps.append(JumpRecord(
            index=first_index + len(jumps), direction=_direction(dx, params.vertical_threshold),
            start_time=start, liftoff_time=float(t[liftoff]), apex_time=t_apex,
            settle_time=float(t[min(settle_end, n - 1)]), apex_rise=apex_rise, net_rise=net,
            lateral_displacement=dx, slip=max(0.0, y_apex - float(p1[1])),
            stance_duration=float(t[liftoff]) - start,
            flight_duration=t_apex - float(t[liftoff]), duration=t_apex - start,
            motor_work=w_signed, motor_work_positive=w_pos, efficiency=eff,
            specific_resistance=1.0 / eff if math.isfinite(eff) and eff != 0 else math.nan,
            gap_frames=gaps, valid=ok, start_x=float(p0[0]), start_y=float(p0[1]),
            apex_frame=int(track.frames[apex]),
            settle_frame=int(track.frames[min(settle_end, n - 1)])))
        attach = t_apex
    return jumps
