"""The driver's fault monitor per TELEMETRY frame (trident_driver.health) at 1 kHz.

``HealthMonitor.update`` runs on the reader thread for every frame. Baseline, run alongside it:
``to_sample`` (TELEMETRY -> SI sample), which the same thread already ran for every frame. Two
streams: motors off (the at-rest averages) and enabled, held at 0 with a joint out (the
DRIVE_REVERSED timer), the two branches of the monitor.

Timings are medians of --rounds rounds over --frames frames, in microseconds per frame (warm
cache).

    python bench/bench_health.py [--frames 20000] [--rounds 7] [--quick]

Oracle (bench/benchcheck.py): the monitor keeps up with 1 kHz telemetry, i.e. costs less than
a frame period per frame on both branches (a cost that absurd would stall the reader thread);
the ratio to ``to_sample`` is informative.
"""
from __future__ import annotations

import argparse
import math
import pathlib
import statistics
import sys
import time

from trident_driver.health import HealthMonitor
from trident_driver.messages import StatusFlag, Telemetry
from trident_driver.telemetry import to_sample

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from benchcheck import Oracle, add_quick_flag  # noqa: E402


def stream(n: int, flags: int) -> list[Telemetry]:
    """Return ``n`` frames 1 ms apart of a joint swinging at 2 Hz (0.9 rad), with ``flags``."""
    out = []
    for i in range(n):
        phase = 2.0 * math.pi * 2.0 * i * 1e-3
        out.append(Telemetry(i * 1000, round(130 * math.sin(phase)), -50, 0.1, 0.0,
                             0.4 * math.cos(phase), 0.05, 11.1, -0.5 * math.sin(phase), 0.0,
                             1, 4, flags, 0))
    return out


def per_frame(func, frames: list[Telemetry], rounds: int) -> float:
    """Return the median over ``rounds`` of the time per frame [us]."""
    times = []
    for _ in range(rounds):
        start = time.perf_counter()
        for t in frames:
            func(t)
        times.append((time.perf_counter() - start) / len(frames) * 1e6)
    return statistics.median(times)


def main() -> None:
    """Print the monitor's cost per frame against to_sample's, for both branches."""
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('--frames', type=int, default=20000)
    p.add_argument('--rounds', type=int, default=7)
    add_quick_flag(p, '2000 frames, 3 rounds')
    opts = p.parse_args()
    if opts.quick:
        opts.frames, opts.rounds = 2000, 3
    oracle = Oracle('bench_health')
    session = int(StatusFlag.HANDSHAKE)
    for name, flags in (('motors off', session),
                        ('enabled, held', session | int(StatusFlag.ENABLED))):
        frames = stream(opts.frames, flags)
        monitor = HealthMonitor()
        health = per_frame(monitor.update, frames, opts.rounds)
        sample = per_frame(lambda t: to_sample(t, 909.72, 0.1), frames, opts.rounds)
        print(f'{name:14}: HealthMonitor.update {health:.2f} us/frame, baseline to_sample '
              f'{sample:.2f} us/frame, ratio {health / sample:.2f}; at 1 kHz '
              f'{health * 1e-3:.2%} of a core')
        oracle.check(f'{name}: the monitor keeps up at 1 kHz', health < 1000.0,
                     f'{health:.2f} us per frame, a frame period is 1000 us')
    oracle.finish()


if __name__ == '__main__':
    main()
