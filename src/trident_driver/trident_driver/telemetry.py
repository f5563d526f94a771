"""TELEMETRY -> SI joint and motor sample (pure; the node copies it into messages)."""
from __future__ import annotations

import math
from typing import NamedTuple

from trident_driver.messages import StatusFlag, Telemetry

_ENABLED, _ESTOP = int(StatusFlag.ENABLED), int(StatusFlag.ESTOP)


class JointSample(NamedTuple):
    """One telemetry sample in SI units; index 0 = joint1, 1 = joint2.

    A named tuple: one is built per frame at 1 kHz, in a third of a frozen dataclass's time.
    """

    position: tuple[float, float]  # [rad], relative joint angles gamma
    velocity: tuple[float, float]  # [rad/s]
    effort: tuple[float, float]  # [N*m], k_T * current
    current: tuple[float, float]  # [A]
    duty: tuple[float, float]  # [-1, 1]
    bus_voltage: float  # [V]
    enabled: bool
    estop: bool


def to_sample(t: Telemetry, counts_per_rev: float, k_t: float) -> JointSample:
    """Return the SI sample of ``t``.

    :param counts_per_rev: encoder counts per joint revolution (from VERSION).
    :param k_t: joint-side torque constant [N*m/A].
    """
    scale = 2.0 * math.pi / counts_per_rev
    # int bit tests: building a StatusFlag per sample costs more than the rest (1 kHz)
    return JointSample((t.count1 * scale, t.count2 * scale), (t.rate1, t.rate2),
                       (k_t * t.current1, k_t * t.current2), (t.current1, t.current2),
                       (t.duty1, t.duty2), t.bus_voltage, bool(t.flags & _ENABLED),
                       bool(t.flags & _ESTOP))
