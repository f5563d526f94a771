"""Steering regimes of the Trident robot and the pulses they produce (pure core).

The regimes are the ones run on the robot (docs/model.md#regimes): VERTICAL alternates the
sign of omega_c every pulse so the lateral motions cancel, LATERAL_LEFT and LATERAL_RIGHT repeat
one signed pulse, CUSTOM takes its own parameters.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
import enum
import math

from trident_common.pulse import Pulse, PulseLimits, validate_pulse

DEG = math.pi / 180.0
PAPER_PULSE_RATE = 1.3  # [Hz], actuation rate of the climbing experiments (paper)
PAPER_OMEGA_E = 900.0 * DEG  # [rad/s], 75:1 optimum extension rate (paper, docs/model.md#regimes)
MAX_PULSE_RATE = 20.0  # [Hz], above this a rate is almost certainly a unit mistake


class GaitError(ValueError):
    """A gait request is malformed (unknown regime, bad rate); the message names the problem."""


class Regime(enum.IntEnum):
    """Gait regimes; values equal the ``SetGait.Request.REGIME_*`` constants."""

    STOP = 0
    VERTICAL = 1
    LATERAL_LEFT = 2
    LATERAL_RIGHT = 3
    CUSTOM = 4

    @property
    def label(self) -> str:
        """Lower-case name used in logs, segments and the CLI."""
        return self.name.lower()


@dataclass(frozen=True)
class RegimeShape:
    """Default amplitude and signed compression rate of a regime, and whether the sign alternates.

    VERTICAL's omega_c is the first pulse's rate; later pulses alternate its sign.
    """

    gamma_max: float  # [rad]
    omega_c: float  # [rad/s], signed (+ = jump left)
    alternate: bool = False


# docs/model.md#regimes (robot experiments of the paper).
REGIME_SHAPES: dict[Regime, RegimeShape] = {
    Regime.VERTICAL: RegimeShape(90.0 * DEG, 1000.0 * DEG, alternate=True),
    Regime.LATERAL_LEFT: RegimeShape(50.0 * DEG, 2000.0 * DEG),
    Regime.LATERAL_RIGHT: RegimeShape(50.0 * DEG, -2000.0 * DEG),
}


@dataclass(frozen=True)
class GaitSettings:
    """Parameters shared by every regime (node parameters ``omega_e``, ``rest_time``, ...)."""

    omega_e: float = PAPER_OMEGA_E  # [rad/s]
    rest_time: float = 0.0  # [s], minimum rest after extension
    pulse_rate: float = PAPER_PULSE_RATE  # [Hz], rest is stretched so pulses come at this rate
    custom_gamma_max: float = 60.0 * DEG  # [rad], CUSTOM default amplitude
    custom_omega_c: float = 1500.0 * DEG  # [rad/s], CUSTOM default signed rate
    limits: PulseLimits = PulseLimits()

    def __post_init__(self) -> None:
        if not (math.isfinite(self.pulse_rate) and 0.0 < self.pulse_rate <= MAX_PULSE_RATE):
            raise GaitError(f'pulse_rate {self.pulse_rate} Hz outside (0, {MAX_PULSE_RATE}] Hz')


def active_duration(gamma_max: float, omega_c: float, omega_e: float) -> float:
    """Return the compression plus extension time of a pulse [s].

    :param gamma_max: peak commanded joint angle [rad]
    :param omega_c: compression rate [rad/s], signed
    :param omega_e: extension rate [rad/s], > 0
    """
    return gamma_max / abs(omega_c) + gamma_max / omega_e


def pulse_duration(pulse: Pulse) -> float:
    """Return the full duration of a pulse, rest included [s]."""
    return active_duration(pulse.gamma_max, pulse.omega_c, pulse.omega_e) + pulse.rest_time


@dataclass(frozen=True)
class GaitSpec:
    """A validated gait: the pulse train one regime produces."""

    regime: Regime
    gamma_max: float  # [rad]
    omega_c: float  # [rad/s], signed rate of pulse 0
    omega_e: float  # [rad/s]
    rest_time: float  # [s]
    alternate: bool

    def pulse(self, index: int, pulse_id: int = 0) -> Pulse:
        """Return pulse number ``index`` (0-based) of this gait, tagged ``pulse_id``."""
        sign = -1.0 if self.alternate and index % 2 else 1.0
        return Pulse(gamma_max=self.gamma_max, omega_c=sign * self.omega_c,
                     omega_e=self.omega_e, rest_time=self.rest_time, id=pulse_id)

    @property
    def period(self) -> float:
        """Return the time between pulse starts [s]."""
        return pulse_duration(self.pulse(0))

    def describe(self) -> str:
        """Return a one-line human summary (degrees for reading only)."""
        alt = ', alternating sign' if self.alternate else ''
        return (f'{self.regime.label}: gamma_max {math.degrees(self.gamma_max):.1f} deg, '
                f'omega_c {math.degrees(self.omega_c):+.0f} deg/s{alt}, '
                f'omega_e {math.degrees(self.omega_e):.0f} deg/s, rest {self.rest_time:.3f} s, '
                f'{1.0 / self.period:.2f} Hz')


def parse_regime(value: int | str | Regime) -> Regime:
    """Return the :class:`Regime` named or numbered by ``value``.

    :raises GaitError: for an unknown name or number.
    """
    if isinstance(value, Regime):
        return value
    if isinstance(value, str):
        try:
            return Regime[value.strip().upper()]
        except KeyError:
            raise GaitError(f'unknown regime {value!r}: expected one of '
                            f'{", ".join(r.label for r in Regime)}') from None
    try:
        return Regime(int(value))
    except ValueError:
        raise GaitError(f'unknown regime {value}: expected one of '
                        f'{", ".join(f"{r.value} ({r.label})" for r in Regime)}') from None


def make_gait(regime: int | str | Regime, settings: GaitSettings = GaitSettings(), *,
              gamma_max: float = 0.0, omega_c: float = 0.0, omega_e: float = 0.0,
              rest_time: float = 0.0) -> GaitSpec:
    """Build and validate the gait of ``regime``; a zero override means the regime default.

    Without an explicit ``rest_time`` the rest is stretched so pulses come at
    ``settings.pulse_rate`` (never shorter than ``settings.rest_time``). For VERTICAL the sign of
    an ``omega_c`` override sets the first pulse's direction.

    :raises GaitError: unknown regime or STOP (which has no pulses).
    :raises trident_common.pulse.PulseError: a pulse field is NaN or beyond a limit.
    """
    reg = parse_regime(regime)
    if reg is Regime.STOP:
        raise GaitError('STOP has no pulses')
    shape = REGIME_SHAPES.get(reg, RegimeShape(settings.custom_gamma_max,
                                               settings.custom_omega_c))
    g = gamma_max if gamma_max != 0.0 else shape.gamma_max
    if omega_c == 0.0:
        w = shape.omega_c
    elif reg in (Regime.LATERAL_LEFT, Regime.LATERAL_RIGHT):
        # The direction is the regime's meaning; the override only sets the speed.
        w = math.copysign(omega_c, shape.omega_c) if math.isfinite(omega_c) else omega_c
    else:
        w = omega_c
    we = omega_e if omega_e != 0.0 else settings.omega_e
    probe = Pulse(gamma_max=g, omega_c=w, omega_e=we, rest_time=rest_time)
    validate_pulse(probe, settings.limits)
    if rest_time == 0.0:
        active = active_duration(g, w, we)
        rest = max(settings.rest_time, 1.0 / settings.pulse_rate - active)
        probe = validate_pulse(replace(probe, rest_time=rest), settings.limits)
    return GaitSpec(regime=reg, gamma_max=probe.gamma_max, omega_c=probe.omega_c,
                    omega_e=probe.omega_e, rest_time=probe.rest_time, alternate=shape.alternate)
