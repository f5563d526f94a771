"""Import and analyse a 10-minute 100 Hz Vicon Nexus capture (4 head markers, 60,000 frames).

Target (issue 7): under 2 s for import + analysis. Baseline in the same run: the stdlib csv
module reading the same file (rows only, and rows converted to floats).

The capture tiles a trident_sim climb (4 alternating vertical pulses and a lateral one, 5 mm
slip), each tile followed by a 0.5 s hold and a reset to the start, with 0.05 mm marker noise,
1 % single-marker occlusions and a few dropped frames.

Oracle (benchcheck.py): the analysis finds every simulated jump of the whole tiles and no more
than landed in the capture, and read_nexus reads every frame written (the timing target is
informative).

Run: python bench/bench_mocap_import.py (``--quick``: a 2-minute capture, 1 run each)
"""
from __future__ import annotations

import argparse
import csv
import math
import pathlib
import statistics
import sys
import tempfile
import time

import numpy as np

from trident_common.names import HEAD_MARKERS
from trident_common.pulse import Pulse
from trident_mocap.analysis import analyze, capture_from_nexus
from trident_mocap.markers import MarkerConfig, contract_markers
from trident_mocap.metrics import MetricsParams
from trident_mocap.nexus import NexusTrajectories, read_nexus, write_nexus
from trident_sim.model import simulate_climb
from trident_sim.params import load_params

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from benchcheck import Oracle, add_quick_flag  # noqa: E402

RATE = 100.0  # [Hz]
FRAMES = 60_000  # 10 min
RUNS = 5


def make_capture(path: pathlib.Path, frames: int = FRAMES) -> tuple[int, int, int]:
    """Write the capture file of ``frames`` frames.

    :return: (jumps of the whole tiles, those plus the jumps of the last, cut tile that landed
        before the cut, frames kept)
    """
    deg = math.radians
    pulses = [Pulse(deg(90), deg(1000) * (1 if k % 2 else -1), deg(900), 0.1, id=k)
              for k in range(4)] + [Pulse(deg(70), deg(1500), deg(900), 0.2, id=4)]
    climb = simulate_climb(load_params(), pulses, slip=0.005)
    s = climb.series
    t_tile = np.arange(0.0, float(s.t[-1]) + 0.5, 1.0 / RATE)
    t_src = np.concatenate([s.t, [t_tile[-1]]])
    head = np.stack([np.interp(t_tile, t_src, np.append(s.head[:, k], s.head[-1, k]))
                     for k in range(2)], axis=1)
    theta1 = np.interp(t_tile, t_src, np.append(s.theta[:, 0], s.theta[-1, 0]))
    reps = math.ceil(frames / len(t_tile))
    head = np.tile(head, (reps, 1))[:frames]
    theta1 = np.tile(theta1, reps)[:frames]
    rng = np.random.default_rng(0)
    world = contract_markers(head, theta1, origin=(0.5, -0.4, 0.2)) * 1000.0  # [mm]
    world += rng.normal(0.0, 0.05, world.shape)
    hidden = rng.random(world.shape[:2]) < 0.01
    world[hidden] = np.nan
    keep = rng.random(frames) > 0.001
    traj = NexusTrajectories(RATE, np.arange(1, frames + 1)[keep], np.zeros(keep.sum(), int),
                             list(HEAD_MARKERS), world[keep], subject='Trident')
    write_nexus(path, traj)
    full, cut = divmod(frames, len(t_tile))
    ends = [*climb.pulse_start[1:], float(s.t[-1])]
    landed = sum(j.lifted_off and end < cut / RATE for j, end in zip(climb.jumps, ends,
                                                                        strict=True))
    whole = full * sum(j.lifted_off for j in climb.jumps)
    return whole, whole + landed, int(keep.sum())


def ours(path: pathlib.Path) -> int:
    capture = capture_from_nexus(read_nexus(path), MarkerConfig(origin=(0.5, -0.4, 0.2)))
    return len(analyze(capture, MetricsParams()).jumps)


def csv_rows(path: pathlib.Path) -> int:
    with open(path, newline='') as f:
        return sum(1 for _ in csv.reader(f))


def csv_floats(path: pathlib.Path) -> int:
    n = 0
    with open(path, newline='') as f:
        for row in csv.reader(f):
            if row and row[0].isdigit() and len(row) > 2:
                [float(c) if c else math.nan for c in row]
                n += 1
    return n


def median_time(fn, path: pathlib.Path, runs: int = RUNS) -> tuple[float, object]:
    times, out = [], None
    for _ in range(runs):
        t0 = time.perf_counter()
        out = fn(path)
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_quick_flag(ap, 'a 2-minute capture (12,000 frames), 1 run of each reader')
    args = ap.parse_args()
    frames, runs = (12_000, 1) if args.quick else (FRAMES, RUNS)
    oracle = Oracle('bench_mocap_import')
    with tempfile.TemporaryDirectory() as tmp:
        path = pathlib.Path(tmp) / 'capture.csv'
        whole, expected, kept = make_capture(path, frames)
        size = path.stat().st_size / 1e6
        print(f'capture: {frames} frames at {RATE:.0f} Hz, 4 head markers, {size:.1f} MB, '
              f'{expected} simulated jumps (median of {runs} runs)')
        t_ours, jumps = median_time(ours, path, runs)
        t_rows, _ = median_time(csv_rows, path, runs)
        t_floats, rows = median_time(csv_floats, path, runs)
        t_read, traj = median_time(read_nexus, path, runs)
        print(f'  trident_mocap read_nexus only        {t_read:7.3f} s')
        print(f'  trident_mocap import + analysis      {t_ours:7.3f} s  ({jumps} jumps found; '
              f'target < 2 s for 60,000 frames: {"met" if t_ours < 2.0 else "missed"})')
        print(f'  baseline stdlib csv, rows only       {t_rows:7.3f} s  '
              f'(ours / baseline = {t_ours / t_rows:.2f})')
        print(f'  baseline stdlib csv + float cells    {t_floats:7.3f} s  '
              f'(ours / baseline = {t_ours / t_floats:.2f})')
    # a jump of the cut tile may be missed (the capture ends in its tile, before the hold)
    oracle.check('every jump of the whole tiles found, none invented',
                 whole <= jumps <= expected,
                 f'{jumps} found; {whole} in the whole tiles, {expected} landed in all')
    # the baseline counts the Devices section's rows too (rows - kept of them)
    oracle.check('read_nexus reads every frame written', len(traj.frames) == kept,
                 f'{len(traj.frames)} of {kept}; the csv baseline read {rows} numeric rows')
    oracle.finish()


if __name__ == '__main__':
    main()
