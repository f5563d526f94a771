"""Steering progress a person can read: one line per pulse, a live status line, stalls (pure core).

:class:`Progress` turns Steer feedback (any object with its fields) into text:

- one line per measured pulse: ``pulse 3 of ~6 | 85.0 deg, +1050 deg/s, e 900 deg/s | rise
  +62.1 mm, sideways -48.0 mm | 0.212 m left``;
- on a terminal, one status line redrawn in place: a progress bar over the estimated pulses,
  the distance left and the estimated time to the goal;
- a wait longer than ``stall_after`` (the normal wait for the landing's poses is a fraction of
  a second) as one line that says what was awaited and for how long, when it ends.
"""
from __future__ import annotations

from collections.abc import Callable
import math

from trident_common.pulse import Pulse
from trident_gait.displacement_map import Shape

STALL_AFTER = 1.0  # [s] a wait longer than this is reported
BAR = 20  # characters of the progress bar


def pulse_shape(pulse: Pulse) -> str:
    """Return a pulse's shape for people, e.g. ``'85.0 deg, +1050 deg/s, e 900 deg/s'``."""
    return Shape(pulse.gamma_max, pulse.omega_c, pulse.omega_e).describe()


def _mm(value: float) -> str:
    return f'{value * 1000:+.1f} mm' if math.isfinite(value) else '-'


def pulse_line(fb: object) -> str:
    """Return the line of the pulse just measured."""
    total = fb.pulses_measured + fb.pulses_left + (fb.pulses_sent - fb.pulses_measured)
    return (f'pulse {fb.pulses_measured} of ~{max(total, fb.pulses_measured)} | '
            f'{fb.last_shape or "-"} | rise {_mm(fb.last_dy)}, sideways {_mm(fb.last_dx)} | '
            f'{fb.distance_remaining:.3f} m left')


def status_line(fb: object, waited: float = 0.0) -> str:
    """Return the live status: progress bar, pulses, distance, time to goal, what is awaited."""
    total = max(fb.pulses_sent + fb.pulses_left, fb.pulses_measured, 1)
    done = min(fb.pulses_measured, total)
    filled = round(BAR * done / total)
    eta = f'ETA {fb.eta:.0f} s' if math.isfinite(fb.eta) else 'ETA -'
    line = (f'[{"#" * filled}{"-" * (BAR - filled)}] {done}/{total} pulses | '
            f'{fb.distance_remaining:.3f} m left | {eta}')
    if fb.status and waited > STALL_AFTER:
        line += f' | {fb.status.split(":")[0]} for {waited:.1f} s'
    return line


class Progress:
    """Feed it feedback as it comes and the clock now and then; it writes what a person needs.

    :param write: prints one finished line
    :param live: redraws the status line in place (None: not a terminal, no status line)
    :param clock: the time now [s]
    """

    def __init__(self, write: Callable[[str], None], live: Callable[[str], None] | None,
                 clock: Callable[[], float]) -> None:
        self.write = write
        self.live = live
        self.clock = clock
        self.fb: object | None = None
        self.measured = 0
        self.wait_since: float | None = None
        self.wait_what = ''

    def feedback(self, fb: object) -> None:
        """Take one feedback message."""
        now = self.clock()
        if fb.pulses_measured > self.measured:
            self.measured = fb.pulses_measured
            self._end_wait(now)
            self.write(pulse_line(fb))
        if fb.status and self.wait_since is None:
            self.wait_since, self.wait_what = now, fb.status
        elif fb.status:
            self.wait_what = fb.status
        elif self.wait_since is not None:
            self._end_wait(now)
        self.fb = fb
        self.tick()

    def tick(self) -> None:
        """Redraw the status line (a stall's time grows between feedback messages)."""
        if self.live is not None and self.fb is not None:
            waited = self.clock() - self.wait_since if self.wait_since is not None else 0.0
            self.live(status_line(self.fb, waited))

    def close(self) -> None:
        """Report a stall still running when the goal ends."""
        self._end_wait(self.clock())

    def _end_wait(self, now: float) -> None:
        if self.wait_since is not None and now - self.wait_since > STALL_AFTER:
            self.write(f'stalled {now - self.wait_since:.1f} s: {self.wait_what}')
        self.wait_since = None
