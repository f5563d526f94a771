"""Conversions between trident_msgs messages and the pure-core dataclasses."""
from __future__ import annotations

from builtin_interfaces.msg import Time

from trident_common.pulse import Pulse
from trident_msgs.msg import GaitPulse


def pulse_from_msg(msg: GaitPulse) -> Pulse:
    """Return the core :class:`Pulse` carried by a ``GaitPulse`` message."""
    return Pulse(gamma_max=msg.gamma_max, omega_c=msg.omega_c, omega_e=msg.omega_e,
                 rest_time=msg.rest_time, id=msg.id)


def pulse_to_msg(pulse: Pulse, msg: GaitPulse | None = None) -> GaitPulse:
    """Fill (or create) a ``GaitPulse`` message from a core :class:`Pulse`."""
    msg = msg if msg is not None else GaitPulse()
    msg.id = int(pulse.id)
    msg.gamma_max = float(pulse.gamma_max)
    msg.omega_c = float(pulse.omega_c)
    msg.omega_e = float(pulse.omega_e)
    msg.rest_time = float(pulse.rest_time)
    return msg


def stamp_from_ns(ns: int) -> Time:
    """Return a message stamp for ``ns`` nanoseconds (of whatever clock the caller uses)."""
    sec, nanosec = divmod(int(ns), 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


def stamp_from_seconds(t: float) -> Time:
    """Return a message stamp for ``t`` seconds, rounded to the nanosecond."""
    return stamp_from_ns(round(t * 1e9))
