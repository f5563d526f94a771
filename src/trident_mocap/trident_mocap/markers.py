"""Marker processing: units, occlusion, world->wall, head point, heading, gaps (pure numpy).

Conventions: marker positions are (N, M, 3) arrays in the mocap ``world`` frame; a sample that is
occluded, NaN or exactly (0, 0, 0) (what several Vicon drivers publish for an occluded marker) is
never used as data. The head track is put on the full frame-number grid so dropped frames show
up as gaps; gaps up to ``max_gap`` frames are interpolated linearly, longer ones stay NaN.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
import math

import numpy as np

from trident_common.frames import WALL_ORIGIN, WALL_TILT, WALL_YAW, wall_to_world, world_to_wall
from trident_common.names import HEAD_MARKERS

UNIT_SCALE = {'m': 1.0, 'mm': 1e-3}  # input unit -> metres
# Head-marker cluster size bounds for the unit sanity check: the markers sit +-0.02 m from the
# head point (docs/contract.md#markers), so the cluster spans a few cm; mm read as m or m read
# as mm is off by 1000 and lands far outside.
MIN_CLUSTER_SPAN = 2e-3  # [m]
MAX_CLUSTER_SPAN = 0.5  # [m]
MAX_COORDINATE = 100.0  # [m], no lab is larger; beyond this the unit is wrong
MAX_GRID_FACTOR = 10  # frame grid at most this many times the samples (+ 1000 s at 100 Hz)


class MarkerError(ValueError):
    """Marker data or configuration cannot be used (missing label, wrong shape, bad unit)."""


class UnitError(MarkerError):
    """The declared length unit does not fit the data."""


@dataclass(frozen=True)
class MarkerConfig:
    """How raw mocap samples become a head point and heading in the wall frame."""

    units: str = 'm'  # unit of the input positions: 'm' or 'mm'
    alpha: float = WALL_TILT  # [rad] wall tilt from vertical
    origin: tuple[float, float, float] = WALL_ORIGIN  # [m] wall origin in world
    yaw: float = WALL_YAW  # [rad] wall +x from world +x about world z
    head_markers: tuple[str, ...] = HEAD_MARKERS  # head point = centroid of these (+ offset)
    # [m] head point relative to the centroid (or rigid-body origin), in the head's body frame:
    # along the heading axis, across it (wall plane) and out of the wall.
    head_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    heading_markers: tuple[str, str] = ('head1', 'head2')  # heading = direction back -> front
    max_gap: int = 10  # [frames] longest gap interpolated
    min_markers: int = 3  # head markers needed to fit the head point when some are occluded
    check_units: bool = True

    def __post_init__(self) -> None:
        if self.units not in UNIT_SCALE:
            raise UnitError(f'units {self.units!r}: expected one of {sorted(UNIT_SCALE)}')
        if not self.head_markers:
            raise MarkerError('head_markers is empty: name at least one marker')
        if len(self.heading_markers) != 2 or self.heading_markers[0] == self.heading_markers[1]:
            raise MarkerError(f'heading_markers {self.heading_markers}: expected two distinct '
                              'labels (front, back)')
        if self.min_markers < 2:
            raise MarkerError(f'min_markers {self.min_markers} must be >= 2 (a rigid fit)')
        if self.max_gap < 0:
            raise MarkerError(f'max_gap {self.max_gap} must be >= 0 frames')


@dataclass
class HeadTrack:
    """Head point in the wall plane on a contiguous frame grid."""

    frames: np.ndarray  # (N,) int, contiguous
    t: np.ndarray  # (N,) [s]
    xy: np.ndarray  # (N, 2) [m] wall x, y; NaN where a gap was too long to fill
    heading: np.ndarray  # (N,) [rad] about wall z; NaN where unknown
    measured: np.ndarray  # (N,) bool: head point seen in this frame
    dropped: np.ndarray  # (N,) bool: frame number absent from the input
    duplicates: int = 0  # repeated frame numbers discarded
    reordered: int = 0  # samples that arrived out of frame order
    max_gap: int = 0  # [frames] the interpolation bound used
    extra: dict[str, float] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.frames)

    @property
    def interpolated(self) -> np.ndarray:
        """Return the frames filled by interpolation."""
        return ~self.measured & np.isfinite(self.xy[:, 0])


def clean_positions(positions: np.ndarray, visible: np.ndarray | None = None) -> np.ndarray:
    """Return a float copy with occluded, non-finite and exact-zero samples set to NaN.

    :param positions: (..., 3) marker positions.
    :param visible: optional (...) bool mask, False = occluded.
    """
    p = np.array(positions, dtype=float)
    bad = ~np.isfinite(p).all(axis=-1) | (p == 0.0).all(axis=-1)
    if visible is not None:
        bad |= ~np.asarray(visible, dtype=bool)
    p[bad] = np.nan
    return p


def to_metres(positions: np.ndarray, units: str) -> np.ndarray:
    """Scale positions given in ``units`` ('m' or 'mm') to metres."""
    try:
        return np.asarray(positions, dtype=float) * UNIT_SCALE[units]
    except KeyError:
        raise UnitError(f'units {units!r}: expected one of {sorted(UNIT_SCALE)}') from None


def check_units(points_m: np.ndarray, units: str, cluster: np.ndarray | None = None) -> None:
    """Check metre-scaled data is plausible for a lab; raise :class:`UnitError` if not.

    :param points_m: (..., 3) positions already scaled to metres (NaN ignored).
    :param units: the declared input unit, for the message.
    :param cluster: optional (N, K, 3) head markers; their typical span must be a few cm.
    """
    finite = points_m[np.isfinite(points_m)]
    if finite.size and np.abs(finite).max() > MAX_COORDINATE:
        raise UnitError(f'positions reach {np.abs(finite).max():.0f} m with units={units!r}: '
                        'is the input in mm?')
    if cluster is None or cluster.shape[1] < 2:
        return
    seen = cluster[np.isfinite(cluster).all(axis=-1).sum(axis=1) >= 2]  # >= 2 markers seen
    span = np.nanmax(seen, axis=1) - np.nanmin(seen, axis=1)
    size = np.linalg.norm(span, axis=-1)
    size = size[np.isfinite(size) & (size > 0)]
    if not size.size:
        return
    typical = float(np.median(size))
    if not MIN_CLUSTER_SPAN <= typical <= MAX_CLUSTER_SPAN:
        hint = 'is the input in m?' if typical < MIN_CLUSTER_SPAN else 'is the input in mm?'
        raise UnitError(f'head markers span {typical:.4g} m with units={units!r}, expected '
                        f'{MIN_CLUSTER_SPAN}..{MAX_CLUSTER_SPAN} m: {hint}')


def marker_indices(names: Sequence[str], wanted: Sequence[str]) -> list[int]:
    """Return the column of each wanted label; raise :class:`MarkerError` naming missing ones."""
    index = {name: i for i, name in enumerate(names)}
    missing = [w for w in wanted if w not in index]
    if missing:
        raise MarkerError(f'markers {missing} not in the data (have {list(names)})')
    return [index[w] for w in wanted]


def _apply_offset(point: np.ndarray, heading: np.ndarray, offset: Sequence[float]
                  ) -> np.ndarray:
    """Add a body-frame (along, across) offset rotated by ``heading`` to (N, 2) points."""
    along, across = float(offset[0]), float(offset[1])
    if along == 0.0 and across == 0.0:
        return point
    c, s = np.cos(heading), np.sin(heading)
    return point + np.stack([along * c - across * s, along * s + across * c], axis=-1)


class LayoutLearner:
    """Learn where each head marker sits in the head frame, from fully visible frames.

    The layout (offsets from the marker centroid, along and across the heading) lets a frame
    with some head markers occluded still give the head point, by a rigid 2D fit of the visible
    ones. It is the median over the first ``max_frames`` fully visible frames, then frozen, so a
    live run and an offline run over the same recording use the same layout.
    """

    def __init__(self, max_frames: int = 200) -> None:
        self.max_frames = max_frames
        self._samples: list[np.ndarray] = []
        self._count = 0
        self.offsets: np.ndarray | None = None  # (K, 2) [m]

    def update(self, wall_xy: np.ndarray, heading: np.ndarray) -> None:
        """Add the fully visible frames of (N, K, 2) head-marker positions with headings."""
        if self._count >= self.max_frames:
            return
        full = np.isfinite(wall_xy).all(axis=(1, 2)) & np.isfinite(heading)
        idx = np.flatnonzero(full)[:self.max_frames - self._count]
        if not len(idx):
            return
        d = wall_xy[idx] - wall_xy[idx].mean(axis=1, keepdims=True)
        c, s = np.cos(heading[idx])[:, None], np.sin(heading[idx])[:, None]
        along = c * d[..., 0] + s * d[..., 1]
        across = -s * d[..., 0] + c * d[..., 1]
        self._samples.append(np.stack([along, across], axis=-1))
        self._count += len(idx)
        self.offsets = np.median(np.concatenate(self._samples), axis=0)


def fit_layout(wall_xy: np.ndarray, offsets: np.ndarray, min_markers: int
               ) -> tuple[np.ndarray, np.ndarray]:
    """Rigid 2D fit of a marker layout to the visible markers of each frame.

    :param wall_xy: (N, K, 2) marker positions in the wall plane, NaN where occluded.
    :param offsets: (K, 2) layout in the head frame, centred on the marker centroid.
    :param min_markers: frames with fewer visible markers give NaN.
    :return: head point (layout centroid) (N, 2) and heading (N,) [rad].
    """
    vis = np.isfinite(wall_xy).all(axis=-1)
    w = vis.astype(float)[..., None]
    n = w.sum(axis=1)
    m = np.nan_to_num(wall_xy)
    with np.errstate(invalid='ignore', divide='ignore'):
        cb = (w * offsets[None]).sum(axis=1) / n
        cm = (w * m).sum(axis=1) / n
    b = offsets[None] - cb[:, None]
    d = m - cm[:, None]
    sin_part = (w[..., 0] * (b[..., 0] * d[..., 1] - b[..., 1] * d[..., 0])).sum(axis=1)
    cos_part = (w[..., 0] * (b[..., 0] * d[..., 0] + b[..., 1] * d[..., 1])).sum(axis=1)
    theta = np.arctan2(sin_part, cos_part)
    c, s = np.cos(theta), np.sin(theta)
    head = cm - np.stack([c * cb[:, 0] - s * cb[:, 1], s * cb[:, 0] + c * cb[:, 1]], axis=1)
    bad = n[:, 0] < min_markers
    head[bad] = np.nan
    theta[bad] = np.nan
    return head, theta


def head_from_markers(positions: np.ndarray, names: Sequence[str], config: MarkerConfig,
                      layout: LayoutLearner | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Return the head point (N, 2) [m, wall x/y] and heading (N,) [rad] from raw markers.

    With every head marker visible the head point is their centroid (plus ``head_offset``) and
    the heading the direction back -> front of ``heading_markers``. With some occluded, but at
    least ``min_markers`` visible, both come from a rigid fit of the learned marker layout.

    :param positions: (N, M, 3) world positions in ``config.units``; NaN/zero = occluded.
    :param names: the M marker labels.
    :param layout: a learner kept across calls (live); default a fresh one for this data.
    :return: NaN where the head cannot be measured.
    :raises UnitError: if the unit sanity check fails.
    :raises MarkerError: if a configured marker label is missing.
    """
    p = np.asarray(positions, dtype=float)
    if p.ndim != 3 or p.shape[2] != 3 or p.shape[1] != len(names):
        raise MarkerError(f'positions shape {p.shape} does not match {len(names)} markers x 3')
    head_idx = marker_indices(names, config.head_markers)
    front, back = marker_indices(names, config.heading_markers)
    p = to_metres(clean_positions(p), config.units)
    if config.check_units:
        check_units(p, config.units, p[:, head_idx])
    wall = world_to_wall(p, config.alpha, np.asarray(config.origin), config.yaw)
    cluster = wall[:, head_idx, :2]
    centroid = cluster.mean(axis=1)  # NaN if any head marker is missing
    d = wall[:, front, :2] - wall[:, back, :2]
    heading = np.arctan2(d[:, 1], d[:, 0])
    layout = LayoutLearner() if layout is None else layout
    layout.update(cluster, heading)
    partial = ~np.isfinite(centroid).all(axis=1) | ~np.isfinite(heading)
    if partial.any() and layout.offsets is not None and len(head_idx) >= 2:
        fit_xy, fit_heading = fit_layout(cluster[partial], layout.offsets, config.min_markers)
        centroid[partial] = np.where(np.isfinite(centroid[partial]), centroid[partial], fit_xy)
        heading[partial] = np.where(np.isfinite(heading[partial]), heading[partial],
                                    fit_heading)
    return _apply_offset(centroid, heading, config.head_offset), heading


def contract_markers(head_xy: np.ndarray, theta1: np.ndarray, *, alpha: float = WALL_TILT,
                     origin: Sequence[float] = (0.0, 0.0, 0.0), spacing: float = 0.02,
                     height: float = 0.015, yaw: float = WALL_YAW) -> np.ndarray:
    """Return (N, 4, 3) world positions [m] of head1..head4 in the docs/contract.md#markers layout.

    head1/head2 = P1 +- ``spacing`` along link 1 (angle ``theta1``), head3/head4 = P1 +-
    ``spacing`` across it, all ``height`` out of the wall. The inverse of the default
    :func:`head_from_markers` (used by tests, benchmarks and replay of simulated data).
    """
    p = np.asarray(head_xy, dtype=float).reshape(-1, 2)
    th = np.asarray(theta1, dtype=float).reshape(-1)
    e = np.stack([np.cos(th), np.sin(th)], axis=1)
    nrm = np.stack([-np.sin(th), np.cos(th)], axis=1)
    wall = np.empty((len(p), 4, 3))
    for k, d in enumerate((spacing * e, -spacing * e, spacing * nrm, -spacing * nrm)):
        wall[:, k, :2] = p + d
    wall[:, :, 2] = height
    return wall_to_world(wall, alpha, np.asarray(origin, dtype=float), yaw)


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Return (N, 3, 3) rotation matrices of (N, 4) quaternions (x, y, z, w), normalised."""
    q = np.asarray(q, dtype=float)
    norm = np.linalg.norm(q, axis=-1, keepdims=True)
    with np.errstate(invalid='ignore', divide='ignore'):
        x, y, z, w = np.moveaxis(q / norm, -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
    ], -2)


def head_from_poses(positions: np.ndarray, quats: np.ndarray, config: MarkerConfig
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Return the head point (N, 2) and heading (N,) from rigid-body poses in world.

    The heading is the angle in the wall plane of the body's x axis; ``head_offset`` is in the
    body frame. A (0, 0, 0) position or a zero quaternion is treated as occluded.
    """
    p = to_metres(clean_positions(np.atleast_2d(positions)), config.units)
    if config.check_units:
        check_units(p, config.units)
    q = np.atleast_2d(np.asarray(quats, dtype=float))
    q = np.where((np.linalg.norm(q, axis=-1, keepdims=True) > 0.0), q, np.nan)
    rot = quat_to_matrix(q)  # body -> world
    head_world = p + rot @ np.asarray(config.head_offset, dtype=float)
    origin = np.asarray(config.origin)
    head = world_to_wall(head_world, config.alpha, origin, config.yaw)[:, :2]
    axis = world_to_wall(rot[:, :, 0], config.alpha, yaw=config.yaw)  # a direction: no origin
    return head, np.arctan2(axis[:, 1], axis[:, 0])


def _fill_gaps(values: np.ndarray, valid: np.ndarray, max_gap: int) -> np.ndarray:
    """Linearly interpolate interior runs of invalid rows no longer than ``max_gap``."""
    n = len(valid)
    out = np.array(values, dtype=float)
    if n == 0 or valid.all() or not valid.any() or max_gap <= 0:
        return out
    idx = np.arange(n)
    prev = np.maximum.accumulate(np.where(valid, idx, -1))
    nxt = np.minimum.accumulate(np.where(valid, idx, n)[::-1])[::-1]
    fill = ~valid & (prev >= 0) & (nxt < n) & (nxt - prev - 1 <= max_gap)
    if fill.any():
        good = idx[valid]
        for col in range(out.shape[1]):
            out[fill, col] = np.interp(idx[fill], good, out[valid, col])
    return out


def build_track(frames: np.ndarray, times: np.ndarray, xy: np.ndarray, heading: np.ndarray,
                max_gap: int) -> HeadTrack:
    """Put head samples on the contiguous frame grid; sort, de-duplicate, fill short gaps.

    :param frames: (N,) frame numbers, in any order, possibly repeated or with holes.
    :param times: (N,) sample times [s]; times of dropped frames are interpolated.
    :param xy: (N, 2) head points [m], NaN where not seen.
    :param heading: (N,) [rad].
    :param max_gap: longest run of missing frames to interpolate.
    """
    frames = np.asarray(frames, dtype=np.int64)
    if len(frames) == 0:
        empty = np.zeros(0)
        return HeadTrack(frames.copy(), empty, np.zeros((0, 2)), empty, np.zeros(0, bool),
                         np.zeros(0, bool), max_gap=max_gap)
    reordered = int(np.count_nonzero(np.diff(frames) < 0))
    order = np.argsort(frames, kind='stable')
    f_sorted = frames[order]
    first = np.concatenate([[True], np.diff(f_sorted) > 0])  # keep the first of repeats
    keep = order[first]
    f = frames[keep]
    if f[-1] - f[0] + 1 > MAX_GRID_FACTOR * len(f) + 100_000:
        big = int(np.argmax(np.diff(f)))
        raise MarkerError(f'frame numbers jump from {f[big]} to {f[big + 1]}: a restarted or '
                          'corrupt frame count; analyse the parts separately')
    grid = np.arange(f[0], f[-1] + 1)
    pos = f - f[0]
    t_known = np.asarray(times, dtype=float)[keep]
    t = np.interp(grid, f, t_known)
    n = len(grid)
    raw = np.full((n, 3), np.nan)
    raw[pos, :2] = np.asarray(xy, dtype=float)[keep]
    h = np.asarray(heading, dtype=float)[keep]
    ok = np.isfinite(h)
    h[ok] = np.unwrap(h[ok])  # so a gap across +-pi is interpolated the short way
    raw[pos, 2] = h
    measured = np.isfinite(raw[:, :2]).all(axis=1)
    raw[~measured, :2] = np.nan
    filled = _fill_gaps(raw[:, :2], measured, max_gap)
    head_valid = np.isfinite(raw[:, 2])
    heading_out = _fill_gaps(raw[:, 2:], head_valid, max_gap)[:, 0]
    heading_out = (heading_out + math.pi) % (2 * math.pi) - math.pi
    dropped = np.ones(n, dtype=bool)
    dropped[pos] = False
    return HeadTrack(frames=grid, t=t, xy=filled, heading=heading_out, measured=measured,
                     dropped=dropped, duplicates=int(len(frames) - len(keep)),
                     reordered=reordered, max_gap=max_gap)
