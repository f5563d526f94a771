"""Shared command-line plumbing of the studies: robot and engine flags, the progress bar."""
from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
import math
import pathlib
import sys
import time

from trident_sim.params import MOTOR_PRESETS, RobotParams, load_params
from trident_sim.studies.engine import Study, StudyError, robot_fields, stored_study
from trident_sim.studies.space import DEG  # noqa: F401 (re-exported for the studies)


def add_robot_flags(parser: argparse.ArgumentParser) -> None:
    """Add --params, --motor, --kp, --kd, --slip and --no-drag."""
    parser.add_argument('--params', default=None,
                        help='robot-file overlay merged onto trident_description robot.yaml')
    parser.add_argument('--motor', default='75:1', choices=sorted(MOTOR_PRESETS),
                        help='motor preset (default 75:1)')
    parser.add_argument('--kp', type=float, default=None, help='PD gain [N*m/rad]')
    parser.add_argument('--kd', type=float, default=None, help='PD gain [N*m*s/rad]')
    parser.add_argument('--no-drag', action='store_true', help='switch the wall drag off')
    parser.add_argument('--rtol', type=float, default=1e-6,
                        help='integration relative tolerance (default 1e-6)')
    parser.add_argument('--atol', type=float, default=1e-9,
                        help='integration absolute tolerance (default 1e-9)')


def robot_params(args: argparse.Namespace, **extra: float) -> RobotParams:
    """Build :class:`RobotParams` from the robot flags (ParamError names a bad value)."""
    overrides = {k: v for k, v in (('kp', args.kp), ('kd', args.kd)) if v is not None}
    overrides.update(extra)
    return load_params(args.params, args.motor, **overrides)


def degree_range(lo: float, hi: float, step: float) -> list[float]:
    """Return lo, lo+step, ... <= hi (inclusive, robust to rounding), in the given unit."""
    if step <= 0 or hi < lo:
        raise ValueError(f'bad range {lo}..{hi} step {step}: need step > 0 and hi >= lo')
    n = int(math.floor((hi - lo) / step + 1e-9)) + 1
    return [lo + k * step for k in range(n)]


def add_engine_flags(parser: argparse.ArgumentParser, chunk_size: int) -> None:
    """Add the study-engine flags: --workers, --cluster, --chunk-size, --resume, --quiet."""
    parser.add_argument('--workers', type=int, default=None,
                        help='local processes (default: all cores)')
    parser.add_argument('--cluster', default=None, metavar='ADDRESS',
                        help='run the chunks on Dask: tcp://HOST:8786 (a running scheduler) '
                             'or local:N (a LocalCluster of N worker processes)')
    parser.add_argument('--chunk-size', type=int, default=chunk_size,
                        help=f'points per chunk, one batched call each (default {chunk_size})')
    parser.add_argument('--resume', default=None, metavar='DIR',
                        help='finish the study stored in DIR (its own description is used; '
                             'only the missing chunks are computed)')
    parser.add_argument('--quiet', action='store_true', help='no progress bar')


class ProgressBar:
    """A one-line text progress bar on stderr."""

    def __init__(self, quiet: bool = False) -> None:
        self.quiet = quiet
        self.start = time.monotonic()

    def __call__(self, done: int, total: int) -> None:
        """Redraw the bar for ``done`` of ``total`` points."""
        if self.quiet:
            return
        width = 30
        fill = int(width * done / max(total, 1))
        sys.stderr.write(f'\r[{"#" * fill}{"." * (width - fill)}] {done}/{total} points '
                         f'{time.monotonic() - self.start:6.1f} s')
        if done >= total:
            sys.stderr.write('\n')
        sys.stderr.flush()


def robots_for(args: argparse.Namespace, motors: Sequence[str],
               **extra: float) -> dict[str, dict[str, float]]:
    """Resolve the robot (flags, robot YAML, ``extra`` overrides) for every motor preset."""
    return {motor: robot_fields(robot_params(argparse.Namespace(**{**vars(args),
                                                                   'motor': motor}), **extra))
            for motor in motors}


def study_for(args: argparse.Namespace, kind: str,
              build: Callable[[argparse.Namespace], Study]) -> tuple[pathlib.Path, Study]:
    """Return (output directory, study): the one stored in ``--resume DIR``, or a new one.

    :raises StudyError: if DIR holds no study or one of another kind.
    """
    if not args.resume:
        return pathlib.Path(args.out), build(args)
    out = pathlib.Path(args.resume)
    study = stored_study(out)
    if study.kind != kind:
        raise StudyError(f'{out} holds a {study.kind} study, not a {kind} one')
    print(f'{kind}: resuming {out} (its stored study; study flags ignored)')
    return out, study
