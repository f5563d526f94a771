"""Robot parameters that differ from point to point within one batch (pure core).

A calibration evaluates the model at the current estimate and at one small step along each
fitted parameter (its finite-difference Jacobian). The batched integrator's cost is mostly
per step, not per point (numpy call overhead: 120 points cost about as much as 30), so all
those evaluations are one batch when each point may carry its own values of the fittable
scalars (:data:`POINT_FIELDS`). Everything else (lengths, masses, joint limits, the wall)
is shared, since it shapes the integrator's precomputed matrices.

A :class:`PointParams` reads like a :class:`~trident_sim.params.RobotParams`: a point field is
an ``(n, 1)`` column, which broadcasts over the ``(n, 2)`` joint and ``(n, 3)`` link arrays of
the physics written for one parameter set (the motor envelope, the stops, the drag), and any
other attribute is the shared value.
"""
from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import fields
from typing import TypeVar

import numpy as np

from trident_sim.params import RobotParams

T = TypeVar('T')

# The calibration's fittable scalars (trident_sim.studies.identify.FIT_PARAMETERS' fields).
POINT_FIELDS = ('c_x', 'c_y', 'k_isf', 'tau_stall', 'omega_nl', 'kp', 'kd', 'stop_stiffness',
                'slip')


class PointParams:
    """Per-point :data:`POINT_FIELDS` of a batch over one shared :class:`RobotParams`.

    The points are drawn from a few distinct parameter sets (:attr:`variants`); :attr:`which`
    says whose each point is, for the pure-float path that takes one point at a time.
    """

    def __init__(self, variants: tuple[RobotParams, ...], which: np.ndarray,
                 columns: dict[str, np.ndarray], cache: dict) -> None:
        self._shared = variants[0]
        self._columns = columns
        self._cache = cache  # shared by every take(): per-variant objects built once
        self.variants = variants
        self.which = which
        for name, column in columns.items():
            setattr(self, name, column)

    @classmethod
    def of(cls, points: Sequence[RobotParams]) -> PointParams:
        """Return the per-point view of ``points`` (one RobotParams per point).

        :raises ValueError: naming a field outside :data:`POINT_FIELDS` that differs.
        """
        if not points:
            raise ValueError('no points')
        variants: list[RobotParams] = []
        which = []
        for p in points:
            if p not in variants:
                variants.append(p)
            which.append(variants.index(p))
        shared = variants[0]
        for f in fields(RobotParams):
            if f.name in POINT_FIELDS:
                continue
            value = getattr(shared, f.name)
            for k, p in enumerate(points):
                if getattr(p, f.name) != value:
                    raise ValueError(f'point {k} has {f.name} = {getattr(p, f.name)!r}, point 0 '
                                     f'{value!r}: only {", ".join(POINT_FIELDS)} may differ '
                                     'within a batch')
        return cls(tuple(variants), np.array(which),
                   {name: np.array([[float(getattr(p, name))] for p in points])
                    for name in POINT_FIELDS}, {})

    def take(self, idx: np.ndarray) -> PointParams:
        """Return the view of the points ``idx`` (in that order)."""
        return PointParams(self.variants, self.which[idx],
                           {n: c[idx] for n, c in self._columns.items()}, self._cache)

    def per_variant(self, key: str, build: Callable[[RobotParams], T]) -> list[T]:
        """Return ``build(variant)`` for each variant, built once per batch under ``key``."""
        if key not in self._cache:
            self._cache[key] = [build(v) for v in self.variants]
        return self._cache[key]

    def __len__(self) -> int:
        return len(self.which)

    def __getattr__(self, name: str) -> object:
        # Only reached for what is not a point column: the shared value.
        if name.startswith('_'):
            raise AttributeError(name)
        return getattr(self._shared, name)

    @property
    def inertia(self) -> np.ndarray:
        """Link moments of inertia ``k_isf*m*L^2/12`` (n, 1) [kg*m^2], as RobotParams'."""
        s = self._shared
        return self.k_isf * s.m * s.L ** 2 / 12.0
