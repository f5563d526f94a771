"""Study axes: which model parameters a study can vary, their units and ``--vary`` specs.

A study point is a robot (a :class:`~trident_sim.params.RobotParams`) and a pulse. The pulse
fields (``gamma_max``, ``omega_c``, ``omega_e``, ``rest``) vary inside one batched-integrator
call; every other parameter changes the robot, so points that differ in one are integrated in
separate calls. Values are SI inside; :data:`PARAMETERS` says what unit the command line uses
(degrees and deg/s for angles and rates) and the range a value must lie in, so that a spec
written in the wrong unit (``L=18:20:1``, centimetres taken as metres) is caught.
"""
from __future__ import annotations

from dataclasses import dataclass
import math

from trident_sim.params import MOTOR_PRESETS

DEG = math.pi / 180.0  # [rad/deg]; degrees exist only at the command line and in plots
PULSE_FIELDS = ('gamma_max', 'omega_c', 'omega_e', 'rest')


class SpecError(ValueError):
    """A ``--vary`` (or ``--interval``, ``--fix``) spec is malformed; the message says why."""


@dataclass(frozen=True)
class Parameter:
    """One variable model parameter: its CLI unit, SI scale and allowed CLI range."""

    name: str  # RobotParams field, a pulse field, or 'motor'
    unit: str  # unit at the command line
    si_unit: str  # unit inside, also the column suffix
    scale: float  # SI value = CLI value * scale
    lo: float  # allowed CLI range, inclusive
    hi: float
    column: str  # result column name

    def to_si(self, value: float) -> float:
        """Convert a CLI value to SI, checking the allowed range.

        :raises SpecError: for a value outside [lo, hi] (likely a unit mistake).
        """
        if not (math.isfinite(value) and self.lo <= value <= self.hi):
            raise SpecError(f'{self.name} = {value:g} {self.unit} is out of range '
                            f'[{self.lo:g}, {self.hi:g}] {self.unit} (values are in '
                            f'{self.unit})')
        return value * self.scale

    def to_cli(self, value: float) -> float:
        """Convert an SI value back to the CLI unit (for labels and messages)."""
        return value / self.scale


def _p(name: str, unit: str, si: str, scale: float, lo: float, hi: float) -> Parameter:
    suffix = si.replace('*', '_').replace('/', '_')
    return Parameter(name, unit, si, scale, lo, hi, name if si == '-' else f'{name}_{suffix}')


PARAMETERS: dict[str, Parameter] = {p.name: p for p in (
    _p('gamma_max', 'deg', 'rad', DEG, 1.0, 180.0),
    _p('omega_c', 'deg/s', 'rad/s', DEG, -20000.0, 20000.0),
    _p('omega_e', 'deg/s', 'rad/s', DEG, 1.0, 20000.0),
    _p('rest', 's', 's', 1.0, 0.0, 10.0),
    _p('L', 'm', 'm', 1.0, 0.01, 1.0),
    _p('m', 'kg', 'kg', 1.0, 0.001, 5.0),
    _p('c_x', 'N', 'N', 1.0, 0.0, 20.0),
    _p('c_y', 'N', 'N', 1.0, 0.0, 20.0),
    _p('k_isf', '-', '-', 1.0, 0.1, 20.0),
    _p('alpha', 'deg', 'rad', DEG, 0.0, 89.0),
    _p('slip', 'm', 'm', 1.0, 0.0, 0.2),
    _p('kp', 'N*m/rad', 'N*m/rad', 1.0, 0.0, 100.0),
    _p('kd', 'N*m*s/rad', 'N*m*s/rad', 1.0, 0.0, 10.0),
    _p('v_supply', 'V', 'V', 1.0, 0.1, 60.0),
)}
MOTOR = 'motor'
# Spellings of the paper and the issue tracker accepted for the field names.
ALIASES = {'gamma': 'gamma_max', 'gammamax': 'gamma_max', 'omegac': 'omega_c',
           'omegae': 'omega_e', 'cx': 'c_x', 'cy': 'c_y', 'mass': 'm', 'rest_time': 'rest',
           'kisf': 'k_isf', 'γmax': 'gamma_max', 'γ': 'gamma_max', 'ωc': 'omega_c',
           'ωe': 'omega_e'}


def canonical(name: str) -> str:
    """Return the canonical parameter name for ``name`` (case and underscores forgiven).

    :raises SpecError: for an unknown name, listing the known ones.
    """
    key = name.strip()
    if key in PARAMETERS or key == MOTOR:
        return key
    low = key.lower()
    for known in (*PARAMETERS, MOTOR):
        if low == known.lower():
            return known
    folded = ALIASES.get(low.replace('_', ''), ALIASES.get(low))
    if folded:
        return folded
    raise SpecError(f'unknown parameter {name!r}: choose one of '
                    f'{", ".join((*PARAMETERS, MOTOR))}')


@dataclass(frozen=True)
class Axis:
    """One varied parameter and its values (SI floats, or preset names for 'motor')."""

    name: str
    values: tuple

    @property
    def is_pulse(self) -> bool:
        """True if the axis varies inside one batched-integrator call."""
        return self.name in PULSE_FIELDS

    @property
    def column(self) -> str:
        """Result column holding this axis' value."""
        return MOTOR if self.name == MOTOR else PARAMETERS[self.name].column


def inclusive_range(start: float, stop: float, step: float, what: str) -> list[float]:
    """Return start, start+step, ..., stop; ``step`` must divide the range.

    :raises SpecError: for a non-positive step, an empty range or a step that does not
        divide ``stop - start``.
    """
    if not all(math.isfinite(v) for v in (start, stop, step)):
        raise SpecError(f'{what}: start, stop and step must be finite numbers')
    if step <= 0.0:
        raise SpecError(f'{what}: step {step:g} must be > 0')
    if stop < start:
        raise SpecError(f'{what}: empty range, stop {stop:g} < start {start:g}')
    count = (stop - start) / step
    n = round(count)
    if abs(count - n) > 1e-9 * max(1.0, abs(count)):
        raise SpecError(f'{what}: step {step:g} does not divide the range {start:g}..{stop:g} '
                        f'({count:.4g} steps)')
    # k * step from start (not accumulated) so that resumed and fresh studies agree bit for
    # bit, rounded to 12 significant digits so that 0.1:0.2:0.05 holds 0.15, not
    # 0.15000000000000002 (a CLI value has fewer digits than that)
    return [clean(start + k * step) for k in range(n + 1)]


def clean(value: float) -> float:
    """Return ``value`` rounded to 12 significant digits (the float nearest that decimal)."""
    return float(f'{value:.12g}')


def parse_assignment(spec: str, flag: str = '--vary') -> tuple[str, str]:
    """Split ``NAME=VALUE`` into (canonical name, value text)."""
    name, sep, value = spec.partition('=')
    if not sep or not name.strip() or not value.strip():
        raise SpecError(f'{flag} {spec!r}: expected NAME=VALUE')
    return canonical(name), value.strip()


def parse_vary(spec: str) -> Axis:
    """Parse ``NAME=START:STOP:STEP`` or ``NAME=V1,V2,...`` (CLI units) into an :class:`Axis`.

    ``motor=50:1,75:1,100:1`` lists motor presets.

    :raises SpecError: naming the problem (unknown name or preset, bad numbers, empty range,
        a step that does not divide the range, a value out of range for its unit).
    """
    name, text = parse_assignment(spec)
    what = f'--vary {spec}'
    if name == MOTOR:
        presets = tuple(v.strip() for v in text.split(','))
        unknown = [v for v in presets if v not in MOTOR_PRESETS]
        if unknown:
            raise SpecError(f'{what}: unknown motor preset {unknown[0]!r} (choose from '
                            f'{", ".join(MOTOR_PRESETS)})')
        return Axis(MOTOR, _unique(presets, what))
    try:
        if ',' in text:
            cli = [float(v) for v in text.split(',')]
        else:
            parts = [float(v) for v in text.split(':')]
            if len(parts) == 1:
                cli = parts
            elif len(parts) == 3:
                cli = inclusive_range(*parts, what)
            else:
                raise SpecError(f'{what}: expected START:STOP:STEP, a comma list or one value')
    except ValueError as err:
        if isinstance(err, SpecError):
            raise
        raise SpecError(f'{what}: not a number ({err})') from None
    return _axis(name, cli, what)


def range_axis(name: str, start: float, stop: float, step: float, what: str) -> Axis:
    """Return the axis ``start:stop:step`` of parameter ``name`` (CLI units)."""
    return _axis(canonical(name), inclusive_range(start, stop, step, what), what)


def _axis(name: str, cli: list[float], what: str) -> Axis:
    try:
        values = tuple(PARAMETERS[name].to_si(v) for v in cli)
    except SpecError as err:
        raise SpecError(f'{what}: {err}') from None
    if name == 'omega_c' and 0.0 in values:
        raise SpecError(f'{what}: omega_c = 0 deg/s is no pulse')
    return Axis(name, _unique(values, what))


def _unique(values: tuple, what: str) -> tuple:
    if len(set(values)) != len(values):
        raise SpecError(f'{what}: repeated values')
    return values


def parse_fixed(spec: str) -> tuple[str, float | str]:
    """Parse ``NAME=VALUE`` (CLI units) into (name, SI value or motor preset)."""
    name, text = parse_assignment(spec, '--fix')
    if name == MOTOR:
        if text not in MOTOR_PRESETS:
            raise SpecError(f'--fix {spec}: unknown motor preset {text!r}')
        return name, text
    try:
        return name, PARAMETERS[name].to_si(float(text))
    except ValueError as err:
        raise SpecError(f'--fix {spec}: {err}') from None
