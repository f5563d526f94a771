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
    dx_std: np.ndarray | None = None  # (G, W) [m], spread per pulse (uncertainty study)
    dy_std: np.ndarray | None = None  # (G, W) [m]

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
        for name in ('dx_std', 'dy_std'):
            spread = getattr(self, name)
            if spread is None:
                continue
            if spread.shape != shape:
                raise TableError(f'{name} must have shape {shape} like dx/dy, got {spread.shape}')
            if not (np.all(np.isfinite(spread)) and np.all(spread >= 0)):
                raise TableError(f'{name} must be finite and >= 0')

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

    def lookup_spread(self, gamma_max: float, omega_c: float) -> Displacement | None:
        """Return the table's standard deviation of a pulse's displacement, None if it has none."""
        if self.dx_std is None or self.dy_std is None:
            return None
        g = float(np.clip(gamma_max, self.gamma_max[0], self.gamma_max[-1]))
        w = float(np.clip(abs(omega_c), self.omega_c[0], self.omega_c[-1]))
        return Displacement(_bilinear(self.gamma_max, self.omega_c, self.dx_std, g, w),
                            _bilinear(self.gamma_max, self.omega_c, self.dy_std, g, w))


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
    try:
        spreads = {k: np.asarray(data[k], dtype=float) for k in ('dx_std', 'dy_std')
                   if k in data}
    except (TypeError, ValueError) as err:
        raise TableError(f'displacement table {p}: non-numeric spread ({err})') from None
    if len(spreads) == 1:
        raise TableError(f'displacement table {p} has only one of dx_std and dy_std')
    meta = {k: v for k, v in data.items() if k not in arrays and k not in spreads}
    return DisplacementTable(meta=meta, **arrays, **spreads)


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
    var_dx: float = 0.0  # [m^2], spread of single pulses about the mean
    var_dy: float = 0.0
    count: int = 0  # measured jumps folded in

    @property
    def displacement(self) -> Displacement:
        """Return the current estimate."""
        return Displacement(self.dx, self.dy)

    @property
    def spread(self) -> Displacement:
        """Return the standard deviation of one pulse's displacement [m]."""
        return Displacement(math.sqrt(self.var_dx), math.sqrt(self.var_dy))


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
                 prior_weight: float = 3.0, memory: int = 20, mirror: bool = True,
                 prior_sigma: float = 0.005) -> None:
        """Seed every pulse kind of ``gaits`` from ``table``.

        :param prior_sigma: spread per pulse [m] assumed where the table gives none
        """
        if not (prior_weight > 0 and memory >= 1):
            raise ValueError(f'prior_weight {prior_weight} must be > 0 and memory {memory} >= 1')
        if not (math.isfinite(prior_sigma) and prior_sigma >= 0):
            raise ValueError(f'prior_sigma {prior_sigma} m must be finite and >= 0')
        self.table = table
        self.prior_weight = prior_weight
        self.memory = memory
        self.mirror = mirror
        self.estimates: dict[PulseKey, Estimate] = {}
        for regime, gait in gaits.items():
            for index in ((0, 1) if gait.alternate else (0,)):
                pulse = gait.pulse(index)
                seed = table.lookup(pulse.gamma_max, pulse.omega_c)
                spread = table.lookup_spread(pulse.gamma_max, pulse.omega_c) or \
                    Displacement(prior_sigma, prior_sigma)
                for repeat in (False, True):
                    self.estimates[pulse_key(regime, pulse, repeat)] = Estimate(
                        seed, seed.dx, seed.dy, spread.dx ** 2, spread.dy ** 2)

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
        # The spread is the same weighted mean, of squared residuals: it starts from the prior
        # spread and follows what the robot really scatters, including a biased table.
        est.count += 1
        weight = 1.0 / (self.prior_weight + min(est.count, self.memory))
        rx, ry = measured.dx - est.dx, measured.dy - est.dy
        est.var_dx += weight * (rx * rx - est.var_dx)
        est.var_dy += weight * (ry * ry - est.var_dy)
        est.dx += weight * rx
        est.dy += weight * ry

    def expected(self, key: PulseKey) -> Displacement:
        """Return the expected displacement of one pulse of kind ``key``."""
        return self.estimates[key].displacement

    def spread(self, key: PulseKey) -> Displacement:
        """Return the standard deviation of one pulse of kind ``key`` [m]."""
        return self.estimates[key].spread

    def per_pulse(self, regime: Regime) -> Displacement:
        """Return the mean displacement per pulse of a regime's pulse train.

        For an alternating regime this is the mean of its two signs (half a stride).
        """
        ests = [e for (r, _, _), e in self.estimates.items() if r is regime]
        if not ests:
            raise KeyError(f'regime {regime.label} is not modelled')
        return Displacement(sum(e.dx for e in ests) / len(ests),
                            sum(e.dy for e in ests) / len(ests))
