"""What every benchmark under bench/ shares: the machine line, the oracle, the --quick flag.

A benchmark prints its figures (timings, ratios, medians) and checks an *oracle*: its result
agrees with the baseline run alongside it, and its success rate or lost frames are within the
benchmark's own target. A failed check makes the benchmark exit non-zero with the reason in one
line. Timing figures never fail a run (machines and their load differ); a speed ratio may fail
only when it is absurd, by default below 1x (the project's code slower than its own baseline).
``make bench-check`` runs every ``bench/bench_*.py`` with ``--quick`` and fails if any fails.

API (import it as the benchmarks do: ``sys.path.insert(0, <dir of this file>)`` first)::

    from benchcheck import Oracle, add_quick_flag, machine_line

    ap = argparse.ArgumentParser()
    add_quick_flag(ap, 'node 2 s, one sweep')   # --quick: the CI mode, < 1 min on 2 cores
    args = ap.parse_args()
    oracle = Oracle('bench_x')                  # prints the machine line at once
    oracle.check('agreement', worst < 1e-4, f'max |d| {worst * 1e3:.5f} mm (limit 0.1 mm)')
    oracle.within('lost frames', lost, 0, 'frames')       # value <= limit
    oracle.at_least('goals reached', ok, n, f'of {n} runs')  # value >= limit
    oracle.ratio('speed vs baseline', ratio)    # fails only below `floor` (1.0x)
    oracle.finish()                             # exits 1 with one line when a check failed

- ``machine_line()`` returns (``Oracle`` prints it) ``machine: load 1.10 0.60 0.20 (1/5/15
  min) on 2 cores; yardstick 1.60 s CPU, 1.62 s wall (...)``. The yardstick is the
  pure-Python loop ``s = 0; for i in range(10**7): s += i`` run as module-scope statements
  (``s`` and ``i`` globals, as with ``python -c``), timed as a 10**6-step loop (best of 3) and
  scaled by 10, so that it costs well under a second per benchmark. CPU time compares
  machines; wall time above it shows the load. ``yardstick()`` returns ``(cpu_s, wall_s)``,
  computed once per process.
- ``Oracle.check(name, ok, detail)`` records a named check and prints ``check <name>: OK|FAIL
  (<detail>)`` at once; ``within`` / ``at_least`` / ``ratio`` are its common forms and return
  ``ok``. ``Oracle.failed`` lists the failed checks.
- ``Oracle.finish()`` prints ``bench-check <name>: OK (<n> checks)`` or ``bench-check <name>:
  FAIL: <check> (<detail>); <check> (<detail>)`` -- always one line, the last of the run -- and
  exits 1 on a failure (returns on success). A benchmark with no recorded check fails: a
  benchmark that checks nothing is a defect.
- A benchmark that dies of an uncaught exception after creating its ``Oracle`` prints the
  traceback and then ``bench-check <name>: FAIL: crashed: <Type>: <message>`` (the oracle
  installs a ``sys.excepthook``); the exit status stays 1.
"""
from __future__ import annotations

import argparse
import functools
import os
import sys
import time
import traceback

YARDSTICK_STEPS = 10**7
_TIMED_STEPS = 10**6


# Statements at module scope (s and i are globals), as in `python -c` or a script.
_LOOP = compile(f's = 0\nfor i in range({_TIMED_STEPS}):\n    s += i\n', '<yardstick>', 'exec')


@functools.cache
def yardstick() -> tuple[float, float]:
    """Return (CPU s, wall s) of the 10**7-step loop: 10**6 steps timed, best of 3, x10."""
    cpu = wall = float('inf')
    for _ in range(3):
        t0, c0 = time.perf_counter(), time.process_time()
        exec(_LOOP, {})  # a fresh globals dict each time: the same loop every round
        cpu = min(cpu, time.process_time() - c0)
        wall = min(wall, time.perf_counter() - t0)
    scale = YARDSTICK_STEPS / _TIMED_STEPS
    return cpu * scale, wall * scale


def machine_line() -> str:
    """Return one line with the load averages, the core count and the yardstick."""
    l1, l5, l15 = os.getloadavg()
    cpu, wall = yardstick()
    return (f'machine: load {l1:.2f} {l5:.2f} {l15:.2f} (1/5/15 min) on {os.cpu_count()} '
            f'cores; yardstick {cpu:.2f} s CPU, {wall:.2f} s wall (s = 0; for i in '
            f'range(10**7): s += i; at module scope, timed as 10**6 x10, best of 3)')


def add_quick_flag(parser: argparse.ArgumentParser, what: str) -> None:
    """Add ``--quick``: the mode ``make bench-check`` runs; ``what`` says what it shortens."""
    parser.add_argument('--quick', action='store_true',
                        help=f'CI mode (make bench-check), under a minute on 2 cores: {what}')


class Oracle:
    """Named checks of one benchmark run; :meth:`finish` turns them into the exit status."""

    def __init__(self, name: str, *, print_machine: bool = True) -> None:
        self.name = name
        self.results: list[tuple[str, bool, str]] = []
        sys.excepthook = self._crashed
        if print_machine:
            print(machine_line(), flush=True)

    def _crashed(self, kind: type[BaseException], exc: BaseException, tb: object) -> None:
        """Print the traceback, then the one-line verdict (the interpreter exits 1)."""
        traceback.print_exception(kind, exc, tb)
        sys.stderr.flush()
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else ''
        print(f'bench-check {self.name}: FAIL: crashed: {kind.__name__}'
              + (f': {first}' if first else ''), flush=True)

    def check(self, name: str, ok: bool, detail: str = '') -> bool:
        """Record the check ``name`` (``ok`` is its outcome); print it; return ``ok``."""
        ok = bool(ok)
        self.results.append((name, ok, detail))
        tail = f' ({detail})' if detail else ''
        print(f'check {name}: {"OK" if ok else "FAIL"}{tail}', flush=True)
        return ok

    def within(self, name: str, value: float, limit: float, unit: str = '') -> bool:
        """Check ``value <= limit`` (lost frames, an error, a deviation)."""
        u = f' {unit}' if unit else ''
        return self.check(name, value <= limit, f'{value:g}{u}, limit {limit:g}{u}')

    def at_least(self, name: str, value: float, limit: float, unit: str = '') -> bool:
        """Check ``value >= limit`` (a success count or rate)."""
        u = f' {unit}' if unit else ''
        return self.check(name, value >= limit, f'{value:g}{u}, need >= {limit:g}{u}')

    def ratio(self, name: str, ratio: float, floor: float = 1.0) -> bool:
        """Check a speed ratio (baseline time / ours) only against an absurd ``floor``."""
        return self.check(name, ratio >= floor,
                          f'{ratio:.2f}x, fails only below {floor:g}x; timing is informative')

    @property
    def failed(self) -> list[tuple[str, bool, str]]:
        """The failed checks as ``(name, False, detail)``."""
        return [r for r in self.results if not r[1]]

    def summary(self) -> str:
        """Return the closing one-line verdict."""
        if not self.results:
            return f'bench-check {self.name}: FAIL: no check was recorded'
        if not self.failed:
            return f'bench-check {self.name}: OK ({len(self.results)} checks)'
        reasons = '; '.join(f'{n} ({d})' if d else n for n, _, d in self.failed)
        return f'bench-check {self.name}: FAIL: {reasons}'

    def finish(self) -> None:
        """Print the verdict line; exit 1 if a check failed (or none was recorded)."""
        line = self.summary()
        print(line, flush=True)
        if not self.results or self.failed:
            sys.exit(1)
