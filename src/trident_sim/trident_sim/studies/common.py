"""Shared command-line plumbing of the studies: robot and engine flags, the progress bar."""
from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
from dataclasses import replace
import math
import pathlib
import sys
import time

from trident_sim.params import MOTOR_PRESETS, RobotParams, load_params
from trident_sim.studies import engine
from trident_sim.studies.engine import (
    WORKER_TIMEOUT,
    RunReport,
    Study,
    StudyError,
    check_resumable,
    robot_fields,
)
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


def positive_int(text: str) -> int:
    """Parse an integer >= 1 (an argparse type)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not an integer') from None
    if value < 1:
        raise argparse.ArgumentTypeError(f'{value}: must be >= 1')
    return value


def positive_float(text: str) -> float:
    """Parse a finite number > 0 (an argparse type)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not a number') from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f'{text}: must be > 0')
    return value


# Flags of the engine and of the output, not of the study: --resume may repeat or change them.
RUN_FLAGS = frozenset({'workers', 'cluster', 'resume', 'quiet', 'yes', 'overwrite',
                       'worker_timeout', 'out', 'csv', 'no_plots', 'plot', 'plot_at'})


def add_engine_flags(parser: argparse.ArgumentParser, chunk_size: int) -> None:
    """Add the study-engine flags: --workers, --cluster, --chunk-size, --resume, --yes, ..."""
    parser.add_argument('--workers', type=positive_int, default=None,
                        help='local processes (default: all cores)')
    parser.add_argument('--cluster', default=None, metavar='ADDRESS',
                        help='run the chunks on Dask: tcp://HOST:8786 (a running scheduler) '
                             'or local:N (a LocalCluster of N worker processes)')
    parser.add_argument('--worker-timeout', type=positive_float, default=WORKER_TIMEOUT,
                        metavar='S', help='wait this long for the first worker of a Dask '
                                          f'scheduler (default {WORKER_TIMEOUT:g} s)')
    parser.add_argument('--chunk-size', type=positive_int, default=None,
                        help=f'points per chunk, one batched call each (default: up to '
                             f'{chunk_size}, fewer so that every worker gets 2 chunks)')
    parser.add_argument('--resume', default=None, metavar='DIR',
                        help='finish the study stored in DIR (give no study flags: its own '
                             'description is used; only the missing chunks are computed)')
    parser.add_argument('--overwrite', action='store_true',
                        help='replace the study in a non-empty --out (its files are removed)')
    parser.add_argument('--yes', action='store_true',
                        help='run a study over the size, time or memory limits anyway')
    parser.add_argument('--quiet', action='store_true', help='no progress bar')


class ProgressBar:
    """A one-line text progress bar on stderr, redrawn at most 10 times a second."""

    def __init__(self, quiet: bool = False, unit: str = 'points') -> None:
        self.quiet = quiet
        self.unit = unit
        self.start = time.monotonic()
        self._drawn = -1.0

    def __call__(self, done: int, total: int) -> None:
        """Redraw the bar for ``done`` of ``total``."""
        if self.quiet:
            return
        now = time.monotonic()
        if done < total and now - self._drawn < 0.1:
            return
        self._drawn = now
        width = 30
        fill = int(width * done / max(total, 1))
        sys.stderr.write(f'\r[{"#" * fill}{"." * (width - fill)}] {done}/{total} {self.unit} '
                         f'{now - self.start:6.1f} s')
        if done >= total:
            sys.stderr.write('\n')
        sys.stderr.flush()


def robots_for(args: argparse.Namespace, motors: Sequence[str],
               **extra: float) -> dict[str, dict[str, float]]:
    """Resolve the robot (flags, robot YAML, ``extra`` overrides) for every motor preset."""
    return {motor: robot_fields(robot_params(argparse.Namespace(**{**vars(args),
                                                                   'motor': motor}), **extra))
            for motor in motors}


def explicit_flags(args: argparse.Namespace, parser: argparse.ArgumentParser) -> list[str]:
    """Return the study flags given with a value other than their default (as --flag-name)."""
    return ['--' + k.replace('_', '-') for k, v in vars(args).items()
            if k not in RUN_FLAGS and v != parser.get_default(k)]


def study_for(args: argparse.Namespace, kind: str,
              build: Callable[[argparse.Namespace], Study],
              parser: argparse.ArgumentParser | None = None) -> tuple[pathlib.Path, Study]:
    """Return (output directory, study): the one stored in ``--resume DIR``, or a new one.

    ``--resume DIR`` alone finishes the stored study. With study flags too, the study they
    describe must be the stored one (it is refused, the difference named, otherwise); an
    ``--out`` other than DIR is refused.

    :raises StudyError: if DIR holds no study, one of another kind or model version, or one
        that the flags contradict.
    """
    if not args.resume:
        return pathlib.Path(args.out), build(args)
    out = pathlib.Path(args.resume)
    if parser is not None and args.out != parser.get_default('out') and \
            pathlib.Path(args.out).resolve() != out.resolve():
        raise StudyError(f'--resume {out} with --out {args.out}: a study is finished in its '
                         f'own directory (drop --out)')
    study = check_resumable(out)
    if study.kind != kind:
        raise StudyError(f'{out} holds a {study.kind} study, not a {kind} one')
    given = explicit_flags(args, parser) if parser is not None else []
    if given:
        flags = build(args)
        if args.chunk_size is None:
            flags = replace(flags, chunk_size=study.chunk_size)
        check_resumable(out, flags)
        print(f'{kind}: resuming {out} (the flags {" ".join(given)} describe its study)')
    else:
        print(f'{kind}: resuming {out} (its stored study)')
    return out, study


def run_cli(args: argparse.Namespace, prog: str, study: Study, out: pathlib.Path,
            describe: Callable[[Study], str]) -> RunReport | int:
    """Run a study for a CLI: check --out, size the chunks, estimate, refuse, run.

    Prints what it does (the dashboard link, the estimate, what --overwrite removed) and
    returns the run's report, or an exit status (1 on a StudyError, 130 on Ctrl-C) after
    printing the reason on stderr.
    """
    resume = bool(args.resume)
    try:
        if not resume:
            engine.clear_output(out, args.overwrite, remove=False)
        with engine.running(engine.executor_for(args.cluster, args.workers,
                                                args.worker_timeout,
                                                say=lambda t: print(t, flush=True))) as ex:
            workers = ex.n_workers
            if not resume and args.chunk_size is None:
                study = replace(study, chunk_size=engine.chunk_size_for(study, workers,
                                                                        study.chunk_size))
            print(describe(study), flush=True)
            est = engine.check_size(study, workers, args.yes or resume)
            print(f'estimate: {est.text()}', flush=True)
            if not resume:
                removed = engine.clear_output(out, args.overwrite)
                if removed:
                    print(f'--overwrite: removed the old study in {out}: '
                          f'{", ".join(removed)}', flush=True)
            out.mkdir(parents=True, exist_ok=True)
            return engine.run_study(study, out, ex, resume=resume, overwrite=True,
                                    progress=ProgressBar(args.quiet))
    except StudyError as err:
        print(f'{prog}: {err}', file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        if (out / engine.RESULTS / '_common_metadata').is_file():
            print(f'\n{prog}: interrupted; finish with: {prog} --resume {out}',
                  file=sys.stderr)
        else:
            print(f'\n{prog}: interrupted before the first chunk was written; nothing to '
                  f'resume: run the same command again', file=sys.stderr)
        return 130
