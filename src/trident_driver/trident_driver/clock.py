"""Firmware clock -> host clock: a running minimum-delay fit of offset and drift.

Each TELEMETRY frame carries the firmware's sample time ``fw_time_us``; the host sees it at
``arrival = host(fw) + delay`` with ``delay >= 0``. USB (1 ms frames) and BLE (connection
intervals) deliver frames in bursts, so most delays are far from the smallest one, but in any
short stretch at least one frame arrives almost at once. The fit therefore keeps, per bin of
firmware time, the sample with the smallest ``arrival - fw`` (the lower envelope), and fits a
line through those minima over a sliding window: ``host(fw) = fw + offset + drift * (fw - ref)``.

Stamps from the fit advance with the firmware clock (1 ms per 1 kHz sample, times 1 + drift),
whatever the arrival jitter. A new fit does not jump the stamps: the applied offset slews
towards it by at most ``max_slew`` per sample, so stamp spacing stays within that of the
firmware's; only a step beyond ``resync`` (firmware reboot, host clock stall) is applied at once.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass
import math

FW_TIME_MODULO = 1 << 32  # fw_time_us is a uint32 [us], wraps after 71.6 min
# Crystal (Teensy: +-50 ppm) against an NTP-disciplined host clock: far below 0.05 %. A
# steeper fit is a growing backlog of the reader (no quick frame for seconds), not drift.
MAX_DRIFT = 5e-4


@dataclass(frozen=True)
class ClockStats:
    """What the fit reports (diagnostics): all in seconds except ``drift``."""

    offset: float  # host - firmware clock at the latest sample [s]
    drift: float  # host seconds per firmware second - 1 (e.g. 20e-6 = 20 ppm)
    jitter: float  # RMS of arrival - stamp over the window [s] (transport delay spread)
    delay: float  # mean arrival - stamp over the window [s]
    samples: int  # samples since the last reset
    resets: int  # firmware clock restarts or steps beyond ``resync``


class ClockFit:
    """Map firmware sample times to host times, robust to batched delivery."""

    def __init__(self, *, bin_width: float = 0.05, window: float = 10.0,
                 max_slew: float = 10e-6, resync: float = 0.05) -> None:
        """Create an empty fit.

        :param bin_width: firmware time per lower-envelope bin [s].
        :param window: firmware time spanned by the fitted bins [s].
        :param max_slew: largest change of the applied offset per sample [s].
        :param resync: a fit this far from the applied offset is applied at once [s].
        """
        self.bin_width = bin_width
        self.max_slew = max_slew
        self.resync = resync
        self._bins: deque[tuple[float, float]] = deque(maxlen=max(2, round(window / bin_width)))
        self._delays: deque[float] = deque(maxlen=1000)
        self.resets = 0
        self._reset_state()

    def _reset_state(self) -> None:
        self._bins.clear()
        self._delays.clear()
        self._last_raw: int | None = None
        self._wraps = 0
        self._bin_index: int | None = None
        self._bin_min = (0.0, math.inf)  # (fw, arrival - fw) of the open bin
        self._ref = 0.0  # [s] firmware time of the fit's origin
        self._fit_offset = 0.0
        self._drift = 0.0
        self._applied: float | None = None  # offset used for stamps, slewed to the fit
        self._samples = 0

    def reset(self) -> None:
        """Forget everything (the link went down; the next firmware may be another board)."""
        self._reset_state()

    def _unwrap(self, fw_time_us: int) -> float | None:
        """Return firmware time [s], unwrapped; None if the clock went back (reboot)."""
        if self._last_raw is not None:
            step = (fw_time_us - self._last_raw) % FW_TIME_MODULO
            if step >= FW_TIME_MODULO // 2:
                return None
            if fw_time_us < self._last_raw:
                self._wraps += 1
        self._last_raw = fw_time_us
        return (self._wraps * FW_TIME_MODULO + fw_time_us) * 1e-6

    def stamp(self, fw_time_us: int, arrival: float) -> float:
        """Add one sample and return its firmware sample time in the host clock [s].

        :param fw_time_us: TELEMETRY.fw_time_us of the frame [us].
        :param arrival: host time the frame was read [s] (the clock the stamp is in).
        """
        fw = self._unwrap(fw_time_us)
        if fw is None:
            self.resets += 1
            self._reset_state()
            fw = self._unwrap(fw_time_us)
            assert fw is not None
        self._samples += 1
        self._add(fw, arrival - fw)
        target = self._fit_offset + self._drift * (fw - self._ref)
        if self._applied is None or abs(target - self._applied) > self.resync:
            if self._applied is not None:
                self.resets += 1
            self._applied = target
        else:
            step = max(-self.max_slew, min(self.max_slew, target - self._applied))
            self._applied += step
        host = fw + self._applied
        self._delays.append(arrival - host)
        return host

    def _add(self, fw: float, lag: float) -> None:
        index = math.floor(fw / self.bin_width)
        if self._bin_index is None:
            self._bin_index = index
        if index != self._bin_index:
            self._bins.append(self._bin_min)
            self._bin_index, self._bin_min = index, (fw, lag)
            self._refit()
        elif lag < self._bin_min[1]:
            self._bin_min = (fw, lag)
        if not self._bins:
            # Nothing closed yet: the lowest lag seen is the best offset there is.
            self._ref, self._fit_offset = fw, self._bin_min[1]

    def _refit(self) -> None:
        """Fit the window's lower envelope: a line through the bin minima, twice.

        The second pass keeps the lower half of them: a bin spent in a stall has no quick frame.
        With fewer than 6 bins (the first 0.3 s) the lowest bin alone is the offset: one stall
        among 2-5 bins would drag a mean beyond ``resync``.
        """
        points = list(self._bins)
        if len(points) < 6:
            ref, offset = min(points, key=lambda p: p[1])
            self._ref, self._fit_offset, self._drift = ref, offset, 0.0
            return
        ref, offset, slope = _line(points)
        residuals = sorted(lag - offset - slope * (t - ref) for t, lag in points)
        cut = residuals[len(residuals) // 2]
        ref, offset, slope = _line([(t, lag) for t, lag in points
                                    if lag - offset - slope * (t - ref) <= cut])
        self._ref, self._fit_offset, self._drift = ref, offset, max(-MAX_DRIFT,
                                                                  min(MAX_DRIFT, slope))

    def stats(self) -> ClockStats:
        """Return the current offset, drift and arrival jitter."""
        delays = list(self._delays)
        mean = sum(delays) / len(delays) if delays else 0.0
        rms = math.sqrt(sum((d - mean) ** 2 for d in delays) / len(delays)) if delays else 0.0
        return ClockStats(offset=self._applied or 0.0, drift=self._drift, jitter=rms,
                          delay=mean, samples=self._samples, resets=self.resets)


def _line(points: list[tuple[float, float]]) -> tuple[float, float, float]:
    """Return (mean t, mean lag, slope) of the least-squares line through ``points``."""
    n = len(points)
    mean_t = sum(t for t, _ in points) / n
    mean_l = sum(lag for _, lag in points) / n
    var = sum((t - mean_t) ** 2 for t, _ in points)
    slope = 0.0
    if n >= 3 and var > 0.0:
        slope = sum((t - mean_t) * (lag - mean_l) for t, lag in points) / var
    return mean_t, mean_l, slope
