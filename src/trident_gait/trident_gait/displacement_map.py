"""Continuous displacement map: a pulse's expected head step and its spread (pure core).

The map is the model's single-jump displacement (dx, dy) and its standard deviation over the
pulse limits, on a (gamma_max, |omega_c|, omega_e) grid made by ``tools/make_table.py --map``
from the study engine (sweep for the means, uncertainty study for the spread) and shipped as
``config/displacement_map.yaml``. Between grid points it is interpolated linearly; a negative
omega_c mirrors dx (docs/model.md#checks). :class:`AdaptiveMap` pulls it towards the jumps the
robot really makes, per region of the map: today's running mean per regime, generalised to every
pulse shape.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
import math
import pathlib

import numpy as np
from scipy.interpolate import RegularGridInterpolator
import yaml

from trident_common.pulse import Pulse
from trident_gait.displacement import Displacement, TableError

AXES = ('gamma_max', 'omega_c', 'omega_e')
FIELDS = ('dx', 'dy', 'dx_std', 'dy_std')


@dataclass(frozen=True)
class Shape:
    """One pulse's shape: amplitude [rad], signed compression rate [rad/s], extension rate."""

    gamma_max: float
    omega_c: float  # + = jump left
    omega_e: float

    def pulse(self, rest_time: float = 0.0, pulse_id: int = 0) -> Pulse:
        """Return the pulse of this shape."""
        return Pulse(gamma_max=self.gamma_max, omega_c=self.omega_c, omega_e=self.omega_e,
                     rest_time=rest_time, id=pulse_id)

    def describe(self) -> str:
        """Return e.g. ``'62.5 deg, +1500 deg/s, e 900 deg/s'`` (degrees for reading only)."""
        return (f'{math.degrees(self.gamma_max):.1f} deg, {math.degrees(self.omega_c):+.0f} '
                f'deg/s, e {math.degrees(self.omega_e):.0f} deg/s')


@dataclass(frozen=True)
class Prediction:
    """Expected displacement of a pulse and its standard deviation [m]."""

    mean: Displacement
    spread: Displacement


@dataclass(frozen=True)
class DisplacementMap:
    """Model displacements on a (gamma_max, |omega_c|, omega_e) grid, with their spread.

    ``dx`` is for a positive (leftward) omega_c; arrays are shaped (G, W, E).
    """

    gamma_max: np.ndarray  # (G,) [rad], increasing
    omega_c: np.ndarray  # (W,) [rad/s], positive, increasing
    omega_e: np.ndarray  # (E,) [rad/s], positive, increasing
    dx: np.ndarray  # [m]
    dy: np.ndarray  # [m]
    dx_std: np.ndarray  # [m]
    dy_std: np.ndarray  # [m]
    meta: Mapping[str, object] = field(default_factory=dict)

    def __post_init__(self) -> None:
        shape = tuple(getattr(self, a).size for a in AXES)
        for name in AXES:
            axis = getattr(self, name)
            if axis.ndim != 1 or axis.size < 1 or not np.all(np.isfinite(axis)) or \
                    np.any(np.diff(axis) <= 0):
                raise TableError(f'map axis {name} must be finite and strictly increasing')
            if np.any(axis <= 0):
                raise TableError(f'map axis {name} must be positive (negative omega_c is '
                                 'mirrored)')
        for name in FIELDS:
            values = getattr(self, name)
            if values.shape != shape:
                raise TableError(f'map field {name} must have shape {shape} (gamma_max x '
                                 f'omega_c x omega_e), got {values.shape}')
            if not np.all(np.isfinite(values)):
                raise TableError(f'map field {name} contains NaN or inf')
        if np.any(self.dx_std < 0) or np.any(self.dy_std < 0):
            raise TableError('map spreads dx_std/dy_std must be >= 0')
        # Axes with one value are constant directions: interpolate over the others only.
        keep = [i for i, a in enumerate(AXES) if getattr(self, a).size > 1]
        values = np.stack([getattr(self, f) for f in FIELDS], axis=-1)
        values = values.reshape([shape[i] for i in keep] + [len(FIELDS)])
        grid = tuple(getattr(self, AXES[i]) for i in keep)
        object.__setattr__(self, '_keep', keep)
        object.__setattr__(self, '_interp', RegularGridInterpolator(grid, values)
                           if keep else None)
        object.__setattr__(self, '_flat', values.reshape(-1, len(FIELDS)))

    @property
    def bounds(self) -> dict[str, tuple[float, float]]:
        """Return each axis' (min, max), the range the map knows."""
        return {a: (float(getattr(self, a)[0]), float(getattr(self, a)[-1])) for a in AXES}

    def clamp(self, gamma_max: np.ndarray, omega_c: np.ndarray, omega_e: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return the inputs clamped into the map (|omega_c|, sign kept apart by the caller)."""
        return (np.clip(gamma_max, self.gamma_max[0], self.gamma_max[-1]),
                np.clip(np.abs(omega_c), self.omega_c[0], self.omega_c[-1]),
                np.clip(omega_e, self.omega_e[0], self.omega_e[-1]))

    def predict_arrays(self, gamma_max: np.ndarray, omega_c: np.ndarray,
                       omega_e: np.ndarray) -> np.ndarray:
        """Return (N, 4) rows dx, dy, dx_std, dy_std [m] for N pulse shapes (clamped)."""
        g, w, e = (np.atleast_1d(np.asarray(v, float)) for v in (gamma_max, omega_c, omega_e))
        g, w, e = np.broadcast_arrays(g, w, e)
        sign = np.where(np.asarray(omega_c, float) * np.ones_like(g) < 0.0, -1.0, 1.0)
        cg, cw, ce = self.clamp(g, w, e)
        if self._interp is None:
            out = np.repeat(self._flat, g.size, axis=0)
        else:
            pts = np.stack([(cg, cw, ce)[i].ravel() for i in self._keep], axis=-1)
            out = self._interp(pts)
        out = out.reshape(-1, len(FIELDS)).copy()
        out[:, 0] *= sign.ravel()
        return out

    def predict(self, shape: Shape) -> Prediction:
        """Return the expected displacement and spread of one pulse of ``shape``."""
        dx, dy, sx, sy = self.predict_arrays(shape.gamma_max, shape.omega_c, shape.omega_e)[0]
        return Prediction(Displacement(float(dx), float(dy)), Displacement(float(sx), float(sy)))


def load_map(path: str | pathlib.Path) -> DisplacementMap:
    """Read a displacement map YAML file.

    :raises TableError: the file is missing, not YAML, or lacks/garbles a field.
    """
    p = pathlib.Path(path)
    try:
        data = yaml.safe_load(p.read_text())
    except FileNotFoundError:
        raise TableError(f'displacement map {p} not found') from None
    except yaml.YAMLError as err:
        raise TableError(f'displacement map {p} is not valid YAML: {err}') from None
    if not isinstance(data, dict):
        raise TableError(f'displacement map {p} must be a mapping')
    try:
        arrays = {k: np.asarray(data[k], dtype=float) for k in AXES + FIELDS}
    except KeyError as err:
        raise TableError(f'displacement map {p} lacks the field {err}') from None
    except (TypeError, ValueError) as err:
        raise TableError(f'displacement map {p}: non-numeric or ragged data ({err})') from None
    meta = {k: v for k, v in data.items() if k not in arrays}
    try:
        return DisplacementMap(meta=meta, **arrays)
    except TableError as err:
        raise TableError(f'displacement map {p}: {err}') from None


def default_map_path() -> pathlib.Path:
    """Return the installed (or source-tree) ``displacement_map.yaml``."""
    src = pathlib.Path(__file__).resolve().parents[1] / 'config' / 'displacement_map.yaml'
    if src.exists():
        return src
    from ament_index_python.packages import get_package_share_directory

    return pathlib.Path(get_package_share_directory('trident_gait')) / 'config' / \
        'displacement_map.yaml'


class AdaptiveMap:
    """The map corrected by measured jumps, per region (grid cell) of the map.

    Each measured jump's residual (measured - predicted) is shared among the grid corners of
    its shape by their interpolation weights: a corner's correction is a running mean with
    ``prior_weight`` pseudo-jumps of the global residual as its prior, forgetting beyond
    ``memory`` jumps, so a region never pulsed follows what the robot does everywhere (a robot
    weaker than the model is weaker at every shape) and a pulsed one what it does there. The
    squared residuals make the spread the same way, from the map's spread as prior. A
    negative omega_c's jump is learnt mirrored (dx negated), as the map is.
    """

    def __init__(self, base: DisplacementMap, prior_weight: float = 3.0, memory: int = 20
                 ) -> None:
        if not (prior_weight > 0 and memory >= 1):
            raise ValueError(f'prior_weight {prior_weight} must be > 0 and memory {memory} >= 1')
        self.base = base
        self.prior_weight = prior_weight
        self.memory = memory
        shape = base.dx.shape
        self.count = np.zeros(shape)
        self.res = np.zeros(shape + (2,))  # local mean residual (dx, dy)
        self.var = np.stack([base.dx_std ** 2, base.dy_std ** 2], axis=-1)
        # robot / map gain per axis over all jumps (least squares, forgetting beyond memory),
        # from gain 1 worth prior_weight jumps of a typical step: a region never pulsed is
        # corrected in proportion to its own step, so a small pulse stays small
        typical = float(np.mean(base.dx ** 2 + base.dy ** 2) / 2.0)
        self._sxy = np.full(2, prior_weight * typical)
        self._sxx = np.full(2, prior_weight * typical)
        self.global_count = 0
        # squared residual relative to the step, over all jumps: a region never pulsed is at
        # least this uncertain (on the robot, the body's swing from the last jump adds to the
        # map's spread everywhere, in proportion to the step)
        self.rel_var = 0.0
        self.jumps = 0
        self._corr: tuple[int, DisplacementMap] | None = None  # (jumps, correction map)
        self._counts: tuple[int, RegularGridInterpolator] | None = None  # (jumps, of count)

    def _corners(self, shape: Shape) -> list[tuple[tuple[int, int, int], float]]:
        """Return the grid corners around ``shape`` and their linear interpolation weights."""
        values = self.base.clamp(np.array(shape.gamma_max), np.array(shape.omega_c),
                                 np.array(shape.omega_e))
        per_axis = []
        for name, v in zip(AXES, values, strict=True):
            axis = getattr(self.base, name)
            if axis.size == 1:
                per_axis.append([(0, 1.0)])
                continue
            i = int(np.clip(np.searchsorted(axis, float(v)) - 1, 0, axis.size - 2))
            t = (float(v) - axis[i]) / (axis[i + 1] - axis[i])
            per_axis.append([(i, 1.0 - t), (i + 1, t)])
        out = []
        for a, wa in per_axis[0]:
            for b, wb in per_axis[1]:
                for c, wc in per_axis[2]:
                    if wa * wb * wc > 0.0:
                        out.append(((a, b, c), wa * wb * wc))
        return out

    @property
    def gain(self) -> np.ndarray:
        """Return the (dx, dy) gain of the robot over the map, over all jumps."""
        return self._sxy / self._sxx

    def _correction(self) -> tuple[np.ndarray, np.ndarray]:
        """Return per-corner mean residual and variance (G, W, E, 2) with the global prior."""
        k = self.prior_weight
        n = self.count[..., None]
        prior = (self.gain - 1.0) * np.stack([self.base.dx, self.base.dy], axis=-1)
        res = (n * self.res + k * prior) / (n + k)
        return res, self.var

    def local_jumps(self, gamma_max: np.ndarray, omega_c: np.ndarray, omega_e: np.ndarray
                    ) -> np.ndarray:
        """Return (N,) the jumps learnt around each shape (its corners' counts, interpolated)."""
        keep = self.base._keep
        g, w, e = np.broadcast_arrays(*(np.atleast_1d(np.asarray(v, float))
                                        for v in (gamma_max, omega_c, omega_e)))
        if not keep:
            return np.full(g.size, float(self.count.sum()))
        if self._counts is None or self._counts[0] != self.jumps:
            grid = tuple(getattr(self.base, AXES[i]) for i in keep)
            values = self.count.reshape([self.count.shape[i] for i in keep])
            self._counts = (self.jumps, RegularGridInterpolator(grid, values))
        clamped = self.base.clamp(g, w, e)
        return self._counts[1](np.stack([clamped[i].ravel() for i in keep], axis=-1))

    def _correction_map(self) -> DisplacementMap:
        """Return the correction as a map, built once per learnt jump (planning asks often)."""
        if self._corr is None or self._corr[0] != self.jumps:
            res, var = self._correction()
            self._corr = (self.jumps, DisplacementMap(
                self.base.gamma_max, self.base.omega_c, self.base.omega_e, res[..., 0],
                res[..., 1], np.sqrt(var[..., 0]), np.sqrt(var[..., 1])))
        return self._corr[1]

    def predict_arrays(self, gamma_max: np.ndarray, omega_c: np.ndarray,
                       omega_e: np.ndarray) -> np.ndarray:
        """Return (N, 4) rows dx, dy, dx_std, dy_std [m], corrected by what was learnt."""
        out = self.base.predict_arrays(gamma_max, omega_c, omega_e)
        if self.jumps == 0:
            return out
        delta = self._correction_map().predict_arrays(gamma_max, omega_c, omega_e)
        out[:, 0] += delta[:, 0]  # mirrored by the sign like the map's dx
        out[:, 1] += delta[:, 1]
        rel = self.rel_var * self.global_count / (self.global_count + self.prior_weight)
        floor = np.sqrt(rel) * np.hypot(out[:, 0], out[:, 1])
        out[:, 2:] = np.maximum(delta[:, 2:], floor[:, None])
        return out

    def predict(self, shape: Shape) -> Prediction:
        """Return the corrected expected displacement and spread of one pulse."""
        dx, dy, sx, sy = self.predict_arrays(shape.gamma_max, shape.omega_c, shape.omega_e)[0]
        return Prediction(Displacement(float(dx), float(dy)), Displacement(float(sx), float(sy)))

    def update(self, shape: Shape, measured: Displacement) -> Prediction:
        """Fold one measured jump of ``shape`` into the map; return the new prediction.

        :raises ValueError: the measurement is NaN or infinite.
        """
        if not (math.isfinite(measured.dx) and math.isfinite(measured.dy)):
            raise ValueError(f'measured displacement {measured} is not finite')
        sign = -1.0 if shape.omega_c < 0.0 else 1.0
        base = self.base.predict(shape).mean
        now = self.predict(shape).mean
        # in the map's frame (positive omega_c): a mirrored jump's dx is negated
        r_base = np.array([sign * (measured.dx - base.dx), measured.dy - base.dy])
        r_now = np.array([measured.dx - now.dx, measured.dy - now.dy])
        self.global_count += 1
        keep = 1.0 - 1.0 / self.memory
        b = np.array([sign * base.dx, base.dy])  # in the map's frame, as r_base
        m = b + r_base
        self._sxy = keep * self._sxy + b * m
        self._sxx = keep * self._sxx + b * b
        size = max(math.hypot(now.dx, now.dy), 1e-3)
        rel = 0.5 * float(r_now @ r_now) / size ** 2
        self.rel_var += (rel - self.rel_var) / min(self.global_count, self.memory)
        for idx, w in self._corners(shape):
            self.count[idx] += w
            self.res[idx] += w / min(self.count[idx], self.memory) * (r_base - self.res[idx])
            rate = w / (self.prior_weight + min(self.count[idx], self.memory))
            self.var[idx] += rate * (r_now * r_now - self.var[idx])
        self.jumps += 1
        return self.predict(shape)


AFTER_SAME = 'after_same'  # a pulse that follows one to the same side
AFTER_REVERSAL = 'after_reversal'  # a pulse that follows one to the other side


def context_after(last_sign: float | None, shape: Shape) -> str | None:
    """Return what ``shape`` follows, given the sign of the last pulse's omega_c (None: none)."""
    if not last_sign:
        return None
    return AFTER_SAME if math.copysign(1.0, shape.omega_c) == last_sign else AFTER_REVERSAL


class ContextMap:
    """The adaptive map, and one more per what a pulse follows: a pulse to the same side or not.

    The map is of single jumps from a body at rest. Climbing on, a pulse starts where the last
    left the body: after one to the same side it goes further sideways and rises less, after a
    reversal the reverse (in the sim at 1.3 Hz, 90 deg pulses rose 11-16 mm more than the map
    after a reversal, 10-19 mm less after a pulse to the same side). Every jump adapts the map
    of all jumps, and the map of its context; a pulse with none before it, or a context not yet
    seen, is predicted from the map of all jumps.
    """

    def __init__(self, base: DisplacementMap, prior_weight: float = 3.0, memory: int = 20
                 ) -> None:
        self.base = base
        self.every = AdaptiveMap(base, prior_weight, memory)
        self.after = {c: AdaptiveMap(base, prior_weight, memory)
                      for c in (AFTER_SAME, AFTER_REVERSAL)}

    @property
    def jumps(self) -> int:
        """Return the jumps learnt."""
        return self.every.jumps

    def for_context(self, context: str | None) -> AdaptiveMap | ContextView:
        """Return the map that predicts a pulse in ``context`` (None: after no pulse)."""
        m = self.after.get(context) if context is not None else None
        return ContextView(m, self.every) if m is not None and m.jumps > 0 else self.every

    def predict_arrays(self, gamma_max: np.ndarray, omega_c: np.ndarray,
                       omega_e: np.ndarray) -> np.ndarray:
        """Return the map of all jumps' (N, 4) rows (see :meth:`AdaptiveMap.predict_arrays`)."""
        return self.every.predict_arrays(gamma_max, omega_c, omega_e)

    def predict(self, shape: Shape) -> Prediction:
        """Return the map of all jumps' prediction of one pulse."""
        return self.every.predict(shape)

    def update(self, shape: Shape, measured: Displacement, context: str | None = None
               ) -> Prediction:
        """Fold one measured jump into the map of all jumps and that of its ``context``.

        :raises ValueError: the measurement is NaN or infinite.
        """
        out = self.every.update(shape, measured)
        if context is not None:
            self.after[context].update(shape, measured)
        return out


class ContextView:
    """One context's map, its spread kept from the map of all jumps until it has jumps of its own.

    A context learnt from a jump or two is sure of itself too soon, and so is a region of it no
    jump of the context went near (its correction there is the context's gain alone: a 90 deg,
    250 deg/s pulse after two to the same side rose 15 mm more than that said). The map of all
    jumps has seen the spread between the contexts. A context's spread is at least that one's,
    shrunk as the context's own jumps around the shape outnumber the prior
    (``prior_weight`` / (local jumps + ``prior_weight``)).
    """

    def __init__(self, context: AdaptiveMap, every: AdaptiveMap) -> None:
        self.context, self.every = context, every
        self.base = context.base

    def predict_arrays(self, gamma_max: np.ndarray, omega_c: np.ndarray,
                       omega_e: np.ndarray) -> np.ndarray:
        """Return (N, 4) rows dx, dy, dx_std, dy_std [m] of the context."""
        out = self.context.predict_arrays(gamma_max, omega_c, omega_e)
        k = self.context.prior_weight
        prior = self.every.predict_arrays(gamma_max, omega_c, omega_e)[:, 2:]
        near = self.context.local_jumps(gamma_max, omega_c, omega_e)[:, None]
        out[:, 2:] = np.maximum(np.abs(out[:, 2:]), np.abs(prior) * k / (near + k))
        return out

    def predict(self, shape: Shape) -> Prediction:
        """Return the context's prediction of one pulse."""
        dx, dy, sx, sy = self.predict_arrays(shape.gamma_max, shape.omega_c, shape.omega_e)[0]
        return Prediction(Displacement(float(dx), float(dy)), Displacement(float(sx), float(sy)))
