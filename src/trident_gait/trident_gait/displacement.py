"""Per-regime displacement model: expected head motion per pulse, seeded from the sim (pure core).

The seed is a table of single-jump displacements over (gamma_max, |omega_c|) made with the
simulation (``config/displacement_table.yaml``); jumps measured on the robot then pull each
regime's estimate towards what the robot really does, with a running mean that starts from the
table value as a prior of ``prior_weight`` pseudo-jumps and forgets beyond ``memory`` jumps.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
import math
import pathlib

import numpy as np
import yaml

from trident_common.pulse import Pulse
from trident_gait.regimes import GaitSpec, Regime


class TableError(ValueError):
    """The displacement table file is missing or malformed; the message names the problem."""


@dataclass(frozen=True)
class Displacement:
    """Head displacement of one pulse in the wall frame [m] (x right, y up)."""

    dx: float
    dy: float


@dataclass(frozen=True)
class DisplacementTable:
    """Sim-made single-pulse displacements on a (gamma_max, |omega_c|) grid.

    ``dx`` is for a positive (leftward) omega_c; a negative omega_c mirrors it (reversing
    omega_c gives the same dy and a mirrored dx, docs/model.md#checks).
    """

    gamma_max: np.ndarray  # (G,) [rad], increasing
    omega_c: np.ndarray  # (W,) [rad/s], positive, increasing
    dx: np.ndarray  # (G, W) [m]
    dy: np.ndarray  # (G, W) [m]
    meta: Mapping[str, object] = field(default_factory=dict)

    def __post_init__(self) -> None:
        shape = (self.gamma_max.size, self.omega_c.size)
        if self.dx.shape != shape or self.dy.shape != shape:
            raise TableError(f'dx/dy must have shape {shape} (gamma_max x omega_c), got '
                             f'{self.dx.shape} and {self.dy.shape}')
        for name in ('gamma_max', 'omega_c'):
            axis = getattr(self, name)
            if axis.size < 1 or np.any(np.diff(axis) <= 0) or not np.all(np.isfinite(axis)):
                raise TableError(f'{name} axis must be finite and strictly increasing')
        if np.any(self.omega_c <= 0):
            raise TableError('omega_c axis must be positive (negative rates are mirrored)')
        if not (np.all(np.isfinite(self.dx)) and np.all(np.isfinite(self.dy))):
            raise TableError('dx/dy contain NaN or inf')

    @property
    def provisional(self) -> bool:
        """Return True when the table is not (yet) made by the simulation."""
        return bool(self.meta.get('provisional', False))

    def lookup(self, gamma_max: float, omega_c: float) -> Displacement:
        """Return the displacement of a pulse, interpolated bilinearly (clamped at the edges).

        :param gamma_max: peak joint angle [rad]
        :param omega_c: signed compression rate [rad/s]
        """
        g = float(np.clip(gamma_max, self.gamma_max[0], self.gamma_max[-1]))
        w = float(np.clip(abs(omega_c), self.omega_c[0], self.omega_c[-1]))
        dx = _bilinear(self.gamma_max, self.omega_c, self.dx, g, w)
        dy = _bilinear(self.gamma_max, self.omega_c, self.dy, g, w)
        return Displacement(dx=dx if omega_c > 0 else -dx, dy=dy)


def _bilinear(xs: np.ndarray, ys: np.ndarray, zs: np.ndarray, x: float, y: float) -> float:
    """Bilinear interpolation of grid ``zs`` at (x, y) inside the grid."""
    along_x = np.array([np.interp(x, xs, zs[:, j]) for j in range(ys.size)])
    return float(np.interp(y, ys, along_x))


def load_table(path: str | pathlib.Path) -> DisplacementTable:
    """Read a displacement table YAML file.

    :raises TableError: the file is missing, not YAML, or lacks/garbles a field.
    """
    p = pathlib.Path(path)
    try:
        data = yaml.safe_load(p.read_text())
    except FileNotFoundError:
        raise TableError(f'displacement table {p} not found') from None
    except yaml.YAMLError as err:
        raise TableError(f'displacement table {p} is not valid YAML: {err}') from None
    if not isinstance(data, dict):
        raise TableError(f'displacement table {p} must be a mapping')
    try:
        arrays = {k: np.asarray(data[k], dtype=float) for k in ('gamma_max', 'omega_c', 'dx',
                                                                  'dy')}
    except KeyError as err:
        raise TableError(f'displacement table {p} lacks the field {err}') from None
    except (TypeError, ValueError) as err:
        raise TableError(f'displacement table {p}: non-numeric data ({err})') from None
    meta = {k: v for k, v in data.items() if k not in arrays}
    return DisplacementTable(meta=meta, **arrays)


def default_table_path() -> pathlib.Path:
    """Return the installed (or source-tree) ``displacement_table.yaml``."""
    src = pathlib.Path(__file__).resolve().parents[1] / 'config' / 'displacement_table.yaml'
    if src.exists():
        return src
    from ament_index_python.packages import get_package_share_directory

    return pathlib.Path(get_package_share_directory('trident_gait')) / 'config' / \
        'displacement_table.yaml'


@dataclass
class Estimate:
    """Running estimate of one pulse kind's displacement."""

    prior: Displacement
    dx: float
    dy: float
    count: int = 0  # measured jumps folded in

    @property
    def displacement(self) -> Displacement:
        """Return the current estimate."""
        return Displacement(self.dx, self.dy)


# (regime, sign of omega_c, repeat): ``repeat`` is False for the first pulse after a change of
# regime. The body keeps swinging from one jump into the next, so the first lateral pulse after
# a reversal rises far more than the ones that follow (about +15 mm vs -5 mm in the sim).
PulseKey = tuple[Regime, int, bool]


def pulse_key(regime: Regime, pulse: Pulse, repeat: bool = True) -> PulseKey:
    """Return the model key of a pulse sent under ``regime`` (``repeat``: same as the last)."""
    return regime, 1 if pulse.omega_c > 0 else -1, repeat


_MIRROR = {Regime.LATERAL_LEFT: Regime.LATERAL_RIGHT, Regime.LATERAL_RIGHT: Regime.LATERAL_LEFT}


def mirror_key(key: PulseKey) -> PulseKey:
    """Return the kind mirrored about the wall's vertical axis (opposite omega_c sign)."""
    regime, sign, repeat = key
    return _MIRROR.get(regime, regime), -sign, repeat


class DisplacementModel:
    """Expected displacement per pulse of each regime, updated from measured jumps."""

    def __init__(self, table: DisplacementTable, gaits: Mapping[Regime, GaitSpec],
                 prior_weight: float = 3.0, memory: int = 20, mirror: bool = True) -> None:
        if not (prior_weight > 0 and memory >= 1):
            raise ValueError(f'prior_weight {prior_weight} must be > 0 and memory {memory} >= 1')
        self.table = table
        self.prior_weight = prior_weight
        self.memory = memory
        self.mirror = mirror
        self.estimates: dict[PulseKey, Estimate] = {}
        for regime, gait in gaits.items():
            for index in ((0, 1) if gait.alternate else (0,)):
                pulse = gait.pulse(index)
                seed = table.lookup(pulse.gamma_max, pulse.omega_c)
                for repeat in (False, True):
                    self.estimates[pulse_key(regime, pulse, repeat)] = Estimate(seed, seed.dx,
                                                                                seed.dy)

    def update(self, key: PulseKey, measured: Displacement) -> Displacement:
        """Fold one measured jump into the estimate of ``key`` and return the new estimate.

        The weight of a new jump is ``1 / (prior_weight + n)`` with n capped at ``memory``, a
        Bayesian mean with the table as prior that turns into an exponential mean. With
        ``mirror`` the mirrored kind (opposite sign of omega_c) learns the same jump with dx
        negated (mirror symmetry, docs/model.md#checks), so exploring one side does not make
        the other look better.

        :raises KeyError: ``key`` is not a modelled pulse kind.
        :raises ValueError: the measurement is NaN or infinite.
        """
        if not (math.isfinite(measured.dx) and math.isfinite(measured.dy)):
            raise ValueError(f'measured displacement {measured} is not finite')
        self._fold(self.estimates[key], measured)
        twin = self.estimates.get(mirror_key(key)) if self.mirror else None
        if twin is not None and twin is not self.estimates[key]:
            self._fold(twin, Displacement(-measured.dx, measured.dy))
        return self.estimates[key].displacement

    def _fold(self, est: Estimate, measured: Displacement) -> None:
        est.count += 1
        weight = 1.0 / (self.prior_weight + min(est.count, self.memory))
        est.dx += weight * (measured.dx - est.dx)
        est.dy += weight * (measured.dy - est.dy)

    def expected(self, key: PulseKey) -> Displacement:
        """Return the expected displacement of one pulse of kind ``key``."""
        return self.estimates[key].displacement

    def per_pulse(self, regime: Regime) -> Displacement:
        """Return the mean displacement per pulse of a regime's pulse train.

        For an alternating regime this is the mean of its two signs (half a stride).
        """
        ests = [e for (r, _, _), e in self.estimates.items() if r is regime]
        if not ests:
            raise KeyError(f'regime {regime.label} is not modelled')
        return Displacement(sum(e.dx for e in ests) / len(ests),
                            sum(e.dy for e in ests) / len(ests))
