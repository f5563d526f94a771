"""The firmware-clock fit against batched, stalled and wrapping telemetry (no ROS)."""
from __future__ import annotations

import random

import pytest

from trident_driver.clock import FW_TIME_MODULO, MAX_DRIFT, ClockFit

DRIFT = 40e-6  # host runs 40 ppm fast
OFFSET = 1234.5  # [s] host clock at firmware time 0


def host_of(fw_us: int) -> float:
    return OFFSET + fw_us * 1e-6 * (1.0 + DRIFT)


def bursty_arrivals(n: int, seed: int = 1, start_us: int = 0) -> list[tuple[int, float]]:
    """1 kHz samples delivered in batches 1-8 ms apart, and a 40 ms stall every 2 s."""
    rng = random.Random(seed)
    out, i = [], 0
    while i < n:
        size = rng.randint(1, 8) if i % 2000 > 40 else 40
        release = host_of(start_us + (i + size - 1) * 1000) + rng.uniform(50e-6, 300e-6)
        for k in range(i, min(i + size, n)):
            out.append((start_us + k * 1000, release + (k - i) * 1e-6))
        i += size
    return out


def test_stamps_keep_the_firmware_spacing_while_arrivals_are_off_by_milliseconds():
    fit = ClockFit()
    samples = bursty_arrivals(20_000)
    stamps = [fit.stamp(fw, arrival) for fw, arrival in samples]
    arrival_steps = [b[1] - a[1] for a, b in zip(samples, samples[1:], strict=False)]
    assert max(arrival_steps) > 0.03 and min(arrival_steps) < 1e-5  # really bursty
    steps = [b - a for a, b in zip(stamps, stamps[1:], strict=False)]
    assert all(abs(s - 1e-3) < 50e-6 for s in steps), (min(steps), max(steps))
    # converged: stamps within 0.3 ms of the true sample time (the minimum delay is 50 us)
    late = [s - host_of(fw) for (fw, _), s in zip(samples[10_000:], stamps[10_000:],
                                                  strict=True)]
    assert all(0.0 <= e < 0.3e-3 for e in late), (min(late), max(late))
    stats = fit.stats()
    assert stats.drift == pytest.approx(DRIFT, abs=5e-6)
    assert stats.jitter > 1e-3  # arrivals are spread by milliseconds
    assert stats.resets == 0 and stats.samples == 20_000


def test_the_uint32_wrap_is_unwrapped_and_a_firmware_reboot_resets_the_fit():
    fit = ClockFit()
    start = FW_TIME_MODULO - 500_000  # 0.5 s before the wrap
    stamps = [fit.stamp((start + k * 1000) % FW_TIME_MODULO, 100.0 + k * 1e-3 + 1e-4)
              for k in range(1000)]
    steps = [b - a for a, b in zip(stamps, stamps[1:], strict=False)]
    assert all(abs(s - 1e-3) < 1e-6 for s in steps)
    assert fit.stats().resets == 0
    rebooted = fit.stamp(0, 101.5)  # the firmware restarted: its clock is back at 0
    assert rebooted == pytest.approx(101.5)
    assert fit.stats().resets == 1 and fit.stats().samples == 1


def test_a_growing_reader_backlog_is_not_taken_for_clock_drift():
    fit = ClockFit()
    # for 3 s the reader falls behind by 1 % (30 ms in all), then catches up at once
    samples = [(k * 1000, OFFSET + k * 1e-3 + 0.01 * k * 1e-3) for k in range(3000)]
    stamps = [fit.stamp(fw, arrival) for fw, arrival in samples]
    assert abs(fit.stats().drift) <= MAX_DRIFT
    steps = [b - a for a, b in zip(stamps, stamps[1:], strict=False)]
    assert all(abs(s - 1e-3) < 20e-6 for s in steps)


def test_a_stall_in_the_first_bins_does_not_step_the_stamps():
    """200 ms without a frame 50 ms after the start: 4 of the first 6 bins have no quick one."""
    fit = ClockFit()
    samples = []
    for k in range(1000):
        arrival = host_of(k * 1000) + 1e-4
        if 50 <= k < 250:
            arrival = host_of(250_000) + 1e-4 + (k - 50) * 1e-6  # released together
        samples.append((k * 1000, arrival))
    stamps = [fit.stamp(fw, arrival) for fw, arrival in samples]
    steps = [b - a for a, b in zip(stamps, stamps[1:], strict=False)]
    assert all(abs(s - 1e-3) < 50e-6 for s in steps), (min(steps), max(steps))
    assert fit.stats().resets == 0
