"""The study engine: a study cut into chunks of points, run on local processes or Dask.

A :class:`Study` is a set of robots (the product of its robot axes, times its Monte Carlo
samples) and a set of pulses (the product of its pulse axes). Each chunk is one robot and a
contiguous run of its pulses, integrated in one :class:`BatchIntegrator` call by
:func:`run_chunk`. Only the chunk (robot parameters and pulse arrays, built for that chunk
alone) goes to a worker and only its result rows come back.

Chunking depends on the study alone (its stored ``chunk_size``; the CLIs choose it from the
worker count with :func:`chunk_size_for` before the study starts), the chunk kernel is a pure
function of its chunk, and results are put back in point order, so a study gives the same
bits on one process, on a pool, on a Dask cluster, or resumed after a kill.

Storage (``out/results/``): one Parquet file per chunk, ``part-NNNNNN.parquet`` (in name
order the points in order), written atomically once the chunk is done, and
``_common_metadata`` with the schema and the study's full description (``trident.study``:
axes, fixed parameters, tolerances, model version). ``--resume`` reads that description,
checks it (:func:`check_resumable`) and computes only the chunks without a part file.

Before a study runs, :func:`check_size` estimates it (:class:`Estimate`) and refuses one over
:data:`LIMITS`; :func:`clear_output` refuses a non-empty output directory unless told to
replace it.

Executors: :class:`LocalExecutor` (process pool, the default; a pool broken by a killed worker
is rebuilt and the unfinished chunks are resubmitted; its workers exit when the study's
process dies) and :class:`DaskExecutor` (``tcp://HOST:8786`` or ``local:N``; dask is imported
only then, and it reschedules the chunks of a lost worker itself). Both keep at most 2 chunks
per worker in flight, so the client's memory does not grow with the study.
"""
from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator, Mapping
from concurrent.futures import FIRST_COMPLETED, CancelledError, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
import contextlib
from dataclasses import dataclass, field, fields, replace
import hashlib
import itertools
import json
import math
import multiprocessing as mp
import os
import pathlib
import time

import numpy as np

from trident_sim.integrator import IDX, BatchIntegrator, PulseArrays, rest_state
from trident_sim.model import summarize
from trident_sim.params import RobotParams
from trident_sim.studies.space import MOTOR, PARAMETERS, PULSE_FIELDS, Axis

FORMAT = 2  # version of the stored study layout (1: interleaved chunks, still read)
META_KEY = b'trident.study'
RESULTS = 'results'
# JumpSummary field -> result column (SI unit in the name)
OUTPUTS = {'lifted_off': 'lifted_off', 'liftoff_time': 'liftoff_time_s',
           'apex_time': 'apex_time_s', 'apex_dy': 'apex_dy_m', 'apex_dx': 'apex_dx_m',
           'net_dy': 'net_dy_m', 'work_signed': 'work_signed_j',
           'work_positive': 'work_positive_j', 'efficiency': 'efficiency',
           'specific_resistance': 'specific_resistance'}
_MODEL_FILES = ('controller.py', 'dynamics.py', 'integrator.py', 'model.py', 'params.py',
                'plant.py')


class StudyError(RuntimeError):
    """A study cannot run or resume (bad directory, changed model, lost executor)."""


def model_version() -> str:
    """Return a digest of the model's source, stored with every study (resume checks it)."""
    digest = hashlib.sha256()
    here = pathlib.Path(__file__).resolve().parent.parent
    for name in _MODEL_FILES:
        digest.update((here / name).read_bytes())
    return digest.hexdigest()[:16]


@dataclass(frozen=True)
class Study:
    """A study's full description; JSON round-trips through :meth:`describe`/:meth:`load`.

    :param robots: the resolved RobotParams fields (SI) for every motor preset in play.
    :param motor: the motor preset used unless an axis varies it.
    :param pulse: the fixed pulse fields (SI), used unless an axis varies them.
    :param axes: varied parameters, outermost first.
    :param samples: Monte Carlo robot overrides, one mapping per sample (SI), or empty.
    """

    kind: str
    robots: Mapping[str, Mapping[str, float]]
    motor: str
    pulse: Mapping[str, float]
    axes: tuple[Axis, ...] = ()
    samples: tuple[Mapping[str, float], ...] = ()
    drag: bool = True
    rtol: float = 1e-6
    atol: float = 1e-9
    chunk_size: int = 256
    extra: Mapping[str, object] = field(default_factory=dict)
    # Studies of format 1 dealt every c-th pulse into a chunk; newer ones cut contiguous runs
    # of points, so that the part files in name order are the points in order.
    interleaved: bool = False

    @property
    def robot_axes(self) -> tuple[Axis, ...]:
        """Axes that change the robot (one integrator call each)."""
        return tuple(a for a in self.axes if not a.is_pulse)

    @property
    def pulse_axes(self) -> tuple[Axis, ...]:
        """Axes varied inside one integrator call."""
        return tuple(a for a in self.axes if a.is_pulse)

    @property
    def n_variants(self) -> int:
        """Number of distinct robots."""
        return math.prod(len(a.values) for a in self.robot_axes) * max(1, len(self.samples))

    @property
    def n_pulses(self) -> int:
        """Number of pulses every robot jumps."""
        return math.prod(len(a.values) for a in self.pulse_axes)

    @property
    def n_points(self) -> int:
        """Number of jumps in the study."""
        return self.n_variants * self.n_pulses

    @property
    def chunks_per_variant(self) -> int:
        """Chunks each robot's pulses are dealt into."""
        return max(1, math.ceil(self.n_pulses / self.chunk_size))

    @property
    def n_chunks(self) -> int:
        """Number of chunks."""
        return self.n_variants * self.chunks_per_variant

    def variant(self, v: int) -> tuple[RobotParams, dict[str, float | str]]:
        """Return robot ``v`` and its varied values (axis columns and sampled fields)."""
        n_samples = max(1, len(self.samples))
        combo = np.unravel_index(v // n_samples, [len(a.values) for a in self.robot_axes]) \
            if self.robot_axes else ()
        values: dict[str, float | str] = {a.name: a.values[int(k)]
                                          for a, k in zip(self.robot_axes, combo, strict=True)}
        motor = str(values.get(MOTOR, self.motor))
        overrides = {k: float(x) for k, x in values.items() if k != MOTOR}
        if self.samples:
            overrides.update(self.samples[v % n_samples])
            values.update(self.samples[v % n_samples])
        params = replace(RobotParams(**self.robots[motor]), **overrides)
        return params, values

    def pulses(self, local: np.ndarray | None = None) -> PulseArrays:
        """Pulses ``local`` of one robot (all of them if None), in point order.

        Built from the axes for just those pulses: a study of 10^9 pulses never holds its
        whole grid.
        """
        n = self.n_pulses
        idx = np.arange(n) if local is None else np.asarray(local, np.int64)
        shape = [len(a.values) for a in self.pulse_axes]
        at = np.unravel_index(idx, shape) if shape else ()
        varied = {a.name: np.asarray(a.values, float)[k]
                  for a, k in zip(self.pulse_axes, at, strict=True)}
        return PulseArrays(*[varied.get(name, np.full(len(idx), float(self.pulse[name])))
                             for name in PULSE_FIELDS])

    def chunk_pulses(self, j: int) -> np.ndarray:
        """Return the pulse indices (of one robot) of chunk ``j`` of that robot."""
        c = self.chunks_per_variant
        if self.interleaved:
            return np.arange(j, self.n_pulses, c)
        size = math.ceil(self.n_pulses / c)
        return np.arange(j * size, min((j + 1) * size, self.n_pulses))

    def chunk_points(self, index: int) -> int:
        """Return the number of points in chunk ``index`` (without building it)."""
        c = self.chunks_per_variant
        j = index % c
        if self.interleaved:
            return len(range(j, self.n_pulses, c))
        size = math.ceil(self.n_pulses / c)
        return max(0, min((j + 1) * size, self.n_pulses) - j * size)

    def chunk(self, index: int) -> Chunk:
        """Return chunk ``index``: robot v and a run of its pulses in point order.

        The chunks of a robot are as even as the pulse count allows (sizes differ by at most
        one point per chunk of ``chunk_size``).
        """
        v, j = divmod(index, self.chunks_per_variant)
        params, _ = self.variant(v)
        local = self.chunk_pulses(j)
        return Chunk(index, params, self.pulses(local), v * self.n_pulses + local, self.drag,
                     self.rtol, self.atol)

    def describe(self) -> dict:
        """Return the JSON-able description stored with the results."""
        return {'format': 1 if self.interleaved else FORMAT, 'kind': self.kind,
                'model_version': model_version(),
                'robots': {k: dict(v) for k, v in self.robots.items()}, 'motor': self.motor,
                'pulse': dict(self.pulse),
                'axes': [{'name': a.name, 'values': list(a.values),
                          'unit': 'preset' if a.name == MOTOR else PARAMETERS[a.name].si_unit}
                         for a in self.axes],
                'samples': [dict(s) for s in self.samples], 'drag': self.drag,
                'rtol': self.rtol, 'atol': self.atol, 'chunk_size': self.chunk_size,
                'n_points': self.n_points, 'n_chunks': self.n_chunks,
                'extra': dict(self.extra)}

    @classmethod
    def load(cls, desc: Mapping) -> Study:
        """Rebuild a study from :meth:`describe` output."""
        if desc.get('format') not in (1, FORMAT):
            raise StudyError(f'study format {desc.get("format")!r} is not 1 or {FORMAT}')
        axes = tuple(Axis(a['name'], tuple(a['values'])) for a in desc['axes'])
        return cls(desc['kind'], desc['robots'], desc['motor'], desc['pulse'], axes,
                   tuple(desc['samples']), desc['drag'], desc['rtol'], desc['atol'],
                   desc['chunk_size'], desc.get('extra', {}), desc['format'] == 1)

    def same_as(self, other: Study) -> bool:
        """Return True if both describe the same computation."""
        return json.dumps(self.describe(), sort_keys=True) == \
            json.dumps(other.describe(), sort_keys=True)


@dataclass(frozen=True)
class Chunk:
    """What crosses the wire to a worker: one robot, its pulses and their point numbers."""

    index: int
    params: RobotParams
    pulses: PulseArrays
    points: np.ndarray
    drag: bool
    rtol: float
    atol: float


@dataclass(frozen=True)
class ChunkResult:
    """What comes back: one row per point (the :data:`OUTPUTS` columns), compute time [s]."""

    index: int
    points: np.ndarray
    columns: dict[str, np.ndarray]
    seconds: float


def run_chunk(chunk: Chunk) -> ChunkResult:
    """Integrate one chunk in one batched call and summarise every point (pure)."""
    start = time.perf_counter()
    n = len(chunk.points)
    integ = BatchIntegrator(chunk.params, drag=chunk.drag, rtol=chunk.rtol, atol=chunk.atol)
    y0 = rest_state(n)
    try:
        out = integ.run(chunk.pulses, y0)
    except FloatingPointError as err:
        raise StudyError(f'chunk {chunk.index} (points {chunk.points[0]}..): {err}') from None
    rows = summarize(chunk.params, out, y0[:, IDX['head']], chunk.params.slip)
    cols = {col: np.array([getattr(r, name) for r in rows],
                          dtype=bool if name == 'lifted_off' else float)
            for name, col in OUTPUTS.items()}
    return ChunkResult(chunk.index, chunk.points, cols, time.perf_counter() - start)


# -- executors ------------------------------------------------------------------------------


def _fork_context() -> mp.context.BaseContext:
    return mp.get_context('fork' if 'fork' in mp.get_all_start_methods() else 'spawn')


PARENT_CHECK_S = 0.5  # how often a pool worker checks that the study's process still lives


def _die_with_parent(parent: int) -> None:
    """Pool-worker initializer: exit as soon as ``parent`` is gone (even after a SIGKILL).

    A killed parent closes no pipe the worker would notice while it waits for its next task,
    so the worker would live on under init; a thread polling the parent pid ends it.
    """
    import threading

    def watch() -> None:
        while True:
            time.sleep(PARENT_CHECK_S)
            if os.getppid() != parent:
                os._exit(1)
    threading.Thread(target=watch, name='trident-parent-check', daemon=True).start()


def _as_list(todo: Iterable[int]) -> list[int]:
    return todo if isinstance(todo, list) else list(todo)


class LocalExecutor:
    """Chunks on a local process pool (all cores by default); no cluster needed."""

    max_breaks = 3  # pools rebuilt after a killed worker before the study gives up

    def __init__(self, workers: int | None = None) -> None:
        if workers is not None and workers < 1:
            raise StudyError(f'--workers {workers}: must be >= 1')
        self.workers = workers or os.cpu_count() or 1
        self.rescheduled = 0

    def __str__(self) -> str:
        return f'{self.workers} local process{"es" if self.workers > 1 else ""}'

    @property
    def n_workers(self) -> int:
        """Processes the chunks run on."""
        return self.workers

    def run(self, make: Callable[[int], object], todo: Iterable[int],
            done: Callable[[object], None], fn: Callable[[object], object] = run_chunk) -> None:
        """Run ``fn(make(i))`` for every i in ``todo``; hand each result to ``done``."""
        todo = _as_list(todo)  # indices only: a few bytes each, even for 10^8 points
        if self.workers == 1 or len(todo) <= 1:
            for i in todo:
                done(fn(make(i)))
            return
        finished: set[int] = set()
        for _ in range(self.max_breaks + 1):
            pending = [i for i in todo if i not in finished]
            if not pending:
                return
            try:
                self._pool_run(fn, make, pending, finished, done)
                return
            except BrokenProcessPool:
                continue  # a worker died: a new pool takes the chunks not finished
        left = len(todo) - len(finished)
        raise StudyError(f'the process pool broke {self.max_breaks + 1} times; '
                         f'{left} chunks left (resume with --resume)')

    def _pool_run(self, fn: Callable[[object], object], make: Callable[[int], object],
                  pending: list[int], finished: set[int], done: Callable[[object], None]
                  ) -> None:
        workers = min(self.workers, len(pending))
        with ProcessPoolExecutor(workers, mp_context=_fork_context(),
                                 initializer=_die_with_parent,
                                 initargs=(os.getpid(),)) as pool:
            # At most 2 chunks per worker are queued: a broken pool then loses little.
            queue = iter(pending)
            running = {pool.submit(fn, make(i)): i for i in itertools.islice(queue, 2 * workers)}
            try:
                while running:
                    ready, _ = wait(running, return_when=FIRST_COMPLETED)
                    for fut in ready:
                        res = fut.result()  # BrokenProcessPool propagates to run()
                        i = running.pop(fut)
                        done(res)
                        finished.add(i)
                        nxt = next(queue, None)
                        if nxt is not None:
                            running[pool.submit(fn, make(nxt))] = nxt
            except BrokenProcessPool:
                self.rescheduled += len(running)  # the chunks that were on the dead pool
                raise
            except KeyboardInterrupt:
                pool.shutdown(wait=False, cancel_futures=True)
                raise


WORKER_TIMEOUT = 60.0  # [s] default wait for the first worker of a Dask scheduler
_QUIET_LOGGERS = ('distributed.client', 'distributed.core', 'distributed.comm',
                  'distributed.batched', 'distributed.utils')


class DaskExecutor:
    """Chunks on a Dask distributed cluster: ``tcp://HOST:PORT`` or ``local:N``.

    :param worker_timeout: seconds to wait for the first worker of a scheduler that has none.
    :param say: where the messages for the user go (the dashboard link, the wait for workers).
    """

    def __init__(self, address: str, worker_timeout: float = WORKER_TIMEOUT,
                 say: Callable[[str], None] | None = None) -> None:
        self.address = address
        self.worker_timeout = worker_timeout
        self.say = say or (lambda text: None)
        self.rescheduled = 0
        self.dashboard: str | None = None
        self._cluster = None
        self._client = None

    def __str__(self) -> str:
        return f'Dask cluster {self.address}'

    def __enter__(self) -> DaskExecutor:
        try:
            import distributed
        except ImportError:
            raise StudyError('--cluster needs dask[distributed] (pip install '
                             '"dask[distributed]")') from None
        import logging

        from distributed.comm import CommClosedError

        # The client logs a traceback per lost connection; the study says it in one line
        # (these loggers stay quiet in this process afterwards).
        for name in _QUIET_LOGGERS:
            logging.getLogger(name).setLevel(logging.CRITICAL)
        try:
            self._connect(distributed, logging)
        except (OSError, CommClosedError) as err:
            self.close()
            raise StudyError(f'cannot reach the Dask scheduler {self.address}: {err}') from None
        return self

    def _connect(self, distributed: object, logging: object) -> None:
        dashboard = _dashboard_available()
        if self.address.startswith('local:'):
            try:
                n = int(self.address.split(':', 1)[1])
            except ValueError:
                n = 0
            if n < 1:
                raise StudyError(f'--cluster {self.address}: expected local:N with N >= 1')
            # a free port on this machine only: never the shared 8787, never a warning
            self._cluster = distributed.LocalCluster(
                n_workers=n, threads_per_worker=1, processes=True, host='127.0.0.1',
                dashboard_address='127.0.0.1:0' if dashboard else None,
                silence_logs=logging.CRITICAL)
            self._client = distributed.Client(self._cluster)
            self._client.wait_for_workers(n, timeout=self.worker_timeout)  # all, to size
        else:
            self._client = distributed.Client(self.address, timeout=10)
        if dashboard:
            self.dashboard = self._client.dashboard_link
            self.say(f'Dask dashboard: {self.dashboard}')
        else:
            self.say('Dask dashboard off (bokeh is not installed: pip install bokeh)')
        if not self._client.scheduler_info().get('workers'):
            self.say(f'waiting for workers on {self.address} (up to '
                     f'{self.worker_timeout:g} s): start them with dask worker '
                     f'{self._client.scheduler.address} --nthreads 1')
            try:
                self._client.wait_for_workers(1, timeout=self.worker_timeout)
            except (TimeoutError, OSError) as err:
                self.close()
                raise StudyError(f'no worker joined the Dask scheduler {self.address} in '
                                 f'{self.worker_timeout:g} s ({type(err).__name__}); nothing '
                                 f'was written') from None
        versions = set(self._client.run(model_version).values())
        if versions - {model_version()}:
            self.close()
            raise StudyError(f'the cluster workers run another model ({sorted(versions)}) '
                             f'than this client ({model_version()}): install the same '
                             f'trident_sim on them')

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def client(self) -> object:
        """The distributed.Client (after ``with``)."""
        return self._client

    @property
    def n_workers(self) -> int:
        """Workers the scheduler knows now (at least 1)."""
        return max(1, len(self._client.scheduler_info().get('workers', {})))

    def close(self) -> None:
        """Close the client and the local cluster if this executor made one."""
        if self._client is not None:
            with contextlib.suppress(Exception):  # a lost scheduler: nothing left to close
                self._client.close(timeout=5)
            self._client = None
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None

    def run(self, make: Callable[[int], object], todo: Iterable[int],
            done: Callable[[object], None], fn: Callable[[object], object] = run_chunk,
            window: int | None = None) -> None:
        """Run ``fn(make(i))`` for every i, at most ``window`` tasks in flight at a time.

        The window (2 per worker, as the local pool) keeps the client's memory and the
        scheduler's task list constant however many chunks the study has; the scheduler
        reruns the tasks of a lost worker.
        """
        from distributed import KilledWorker, as_completed
        from distributed.comm import CommClosedError

        client = self._client
        tag = f'{getattr(fn, "__name__", "task")}-{os.getpid()}-{time.monotonic_ns()}'
        window = window or 2 * self.n_workers
        queue = iter(todo)
        flight: dict[object, int] = {}

        def submit(i: int) -> object:
            fut = client.submit(fn, make(i), key=f'trident-{tag}-{i}', pure=False)
            flight[fut] = i
            return fut
        try:
            pending = as_completed([submit(i) for i in itertools.islice(queue, window)])
            for fut in pending:
                res = fut.result()
                del flight[fut]
                fut.release()
                done(res)
                nxt = next(queue, None)
                if nxt is not None:
                    pending.add(submit(nxt))
        except KeyboardInterrupt:
            with contextlib.suppress(Exception):
                client.cancel(list(flight))
            raise
        except KilledWorker as err:
            raise StudyError(f'a chunk killed every worker that ran it ({err}); the chunks '
                             f'done so far are kept: --resume') from None
        except (OSError, CommClosedError, CancelledError) as err:
            raise StudyError(f'lost the Dask scheduler {self.address} ({type(err).__name__}); '
                             f'the chunks done so far are kept: --resume') from None


def _dashboard_available() -> bool:
    """Whether the Dask dashboard can be served (it needs bokeh)."""
    import importlib.util

    return importlib.util.find_spec('bokeh') is not None


def executor_for(cluster: str | None, workers: int | None = None,
                 worker_timeout: float = WORKER_TIMEOUT,
                 say: Callable[[str], None] | None = None) -> LocalExecutor | DaskExecutor:
    """Return the executor a ``--cluster`` value names (None: local processes).

    A :class:`DaskExecutor` must be entered (``with``) before use; see :func:`running`.
    """
    if not cluster:
        return LocalExecutor(workers)
    if cluster.startswith(('tcp://', 'tls://', 'local:')) or '://' in cluster:
        return DaskExecutor(cluster, worker_timeout, say)
    raise StudyError(f'--cluster {cluster!r}: expected tcp://HOST:PORT or local:N')


@contextlib.contextmanager
def running(executor: LocalExecutor | DaskExecutor) -> Iterator[LocalExecutor | DaskExecutor]:
    """Enter ``executor`` if it holds a cluster connection (Dask), and close it afterwards."""
    if isinstance(executor, DaskExecutor):
        with executor:
            yield executor
    else:
        yield executor


# -- storage --------------------------------------------------------------------------------
def _part(out: pathlib.Path, index: int) -> pathlib.Path:
    return out / RESULTS / f'part-{index:06d}.parquet'


def stored_description(out: pathlib.Path) -> dict:
    """Return the description stored in ``out`` as written (its model version included).

    :raises StudyError: if ``out`` holds no study.
    """
    import pyarrow.parquet as pq

    meta = out / RESULTS / '_common_metadata'
    if not meta.is_file():
        parts = list((out / RESULTS).glob('part-*.parquet')) if (out / RESULTS).is_dir() else []
        why = 'parts without a description' if parts else 'nothing was written'
        raise StudyError(f'{out} holds no study ({why}; no {RESULTS}/_common_metadata): '
                         f'start it again without --resume')
    return json.loads(pq.read_schema(meta).metadata[META_KEY])


def stored_study(out: pathlib.Path) -> Study:
    """Return the study stored in ``out`` (for ``--resume``).

    :raises StudyError: if ``out`` holds no study.
    """
    return Study.load(stored_description(out))


def done_chunks(out: pathlib.Path, study: Study) -> set[int]:
    """Chunks of ``study`` whose part file exists in ``out`` (one directory listing)."""
    results = out / RESULTS
    if not results.is_dir():
        return set()
    have = set()
    for path in results.iterdir():
        name = path.name
        if name.startswith('part-') and name.endswith('.parquet'):
            try:
                index = int(name[5:-8])
            except ValueError:
                continue
            if index < study.n_chunks:
                have.add(index)
    return have


def differences(stored: Mapping, given: Mapping) -> list[str]:
    """Name what differs between two study descriptions (stored first), one phrase each.

    The model version is not compared here (see :func:`check_resumable`).
    """
    out = []
    for key in sorted(set(stored) | set(given)):
        if key in ('model_version', 'n_points', 'n_chunks'):
            continue
        a, b = stored.get(key), given.get(key)
        if json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True):
            continue
        if key == 'axes':
            sa = {x['name']: x['values'] for x in a or []}
            sb = {x['name']: x['values'] for x in b or []}
            for name in [x['name'] for x in a or []] + [x['name'] for x in b or []
                                                          if x['name'] not in sa]:
                if name not in sb:
                    out.append(f'axis {name} is varied in the stored study, not in the flags')
                elif name not in sa:
                    out.append(f'axis {name} is varied in the flags, not in the stored study')
                elif sa[name] != sb[name]:
                    out.append(f'axis {name}: stored {_values(name, sa[name])}, flags '
                               f'{_values(name, sb[name])}')
            if not out and [x['name'] for x in a] != [x['name'] for x in b]:
                out.append('the axes are in another order')
        elif key == 'robots':
            for motor in sorted(set(a or {}) | set(b or {})):
                ra, rb = (a or {}).get(motor, {}), (b or {}).get(motor, {})
                for f in sorted(set(ra) | set(rb)):
                    if ra.get(f) != rb.get(f):
                        out.append(f'robot {motor} {f}: stored {ra.get(f)!r}, flags '
                                   f'{rb.get(f)!r}')
        elif key == 'samples':
            out.append(f'Monte Carlo samples: stored {len(a or [])}, flags {len(b or [])}'
                       + (' (other draws)' if len(a or []) == len(b or []) else ''))
        elif key == 'pulse':
            for f in sorted(set(a or {}) | set(b or {})):
                if (a or {}).get(f) != (b or {}).get(f):
                    out.append(f'{f}: stored {(a or {}).get(f)!r}, flags {(b or {}).get(f)!r}')
        else:
            out.append(f'{key}: stored {a!r}, flags {b!r}')
    return out


def _values(name: str, values: list) -> str:
    """Axis values for a message, in CLI units."""
    if name == MOTOR:
        return ','.join(values)
    p = PARAMETERS[name]
    cli = [p.to_cli(float(v)) for v in values]
    if len(cli) <= 4:
        return ', '.join(f'{v:.6g}' for v in cli) + f' {p.unit}'
    return f'{cli[0]:.6g}..{cli[-1]:.6g} {p.unit} ({len(cli)} values)'


def check_resumable(out: pathlib.Path, study: Study | None = None) -> Study:
    """Return the study stored in ``out`` if it can be resumed by this model.

    :param study: the study the caller means; it must describe the same computation.
    :raises StudyError: naming the difference: no study written, another model version,
        another study.
    """
    desc = stored_description(out)
    stored = Study.load(desc)
    if desc.get('model_version') != model_version():
        raise StudyError(f'{out} was computed by model version {desc.get("model_version")}, '
                         f'this trident_sim is {model_version()}: resuming would mix two '
                         f"models' results (start a new study with another --out)")
    if study is not None and not stored.same_as(study):
        diff = differences(stored.describe(), study.describe())
        raise StudyError(f'{out} holds another study: {"; ".join(diff) or "its description"} '
                         f'(resume it with --resume alone, or use another --out)')
    return stored


# Files the studies write beside results/ (removed by overwrite).
OUTPUT_FILES = ('sweep.csv', 'sweep_*.png', 'uncertainty.csv', 'optimize.csv')


def clear_output(out: pathlib.Path, overwrite: bool = False, remove: bool = True
                 ) -> list[str]:
    """Make ``out`` ready for a new study; return what was removed.

    :param remove: False only checks (nothing is removed).
    :raises StudyError: if ``out`` is not empty and ``overwrite`` is False (nothing is
        removed then).
    """
    if not out.exists():
        return []
    if not out.is_dir():
        raise StudyError(f'--out {out}: not a directory')
    entries = sorted(p.name for p in out.iterdir())
    if not entries:
        return []
    if not overwrite:
        shown = ', '.join(entries[:4]) + (', ...' if len(entries) > 4 else '')
        raise StudyError(f'--out {out} is not empty ({len(entries)} entries: {shown}); '
                         f'give --overwrite to replace the study in it, --resume {out} to '
                         f'finish it, or another --out')
    if not remove:
        return []
    removed = []
    results = out / RESULTS
    if results.is_dir():
        parts = [f for f in results.iterdir() if f.name.startswith(('part-', '_common'))]
        for f in parts:
            f.unlink()
        removed.append(f'{RESULTS}/ ({len(parts)} files)')
    for pattern in OUTPUT_FILES:
        for f in sorted(out.glob(pattern)):
            f.unlink()
            removed.append(f.name)
    return removed


# -- estimates ------------------------------------------------------------------------------
# Cost of one point on one whole core, for the time estimate (this times the points over the
# workers): the paper's 880-point grid (drag on, chunks of 220) took 99 ms per point on one
# process of the shared 2-core development machine at a load average of 16, about 12 ms of a
# core. Slow points (small omega_C) cost more than fast ones; the figure is the paper's mix.
SECONDS_PER_POINT = 12e-3
# Client memory per result row once the whole study is read back (the sweep's CSV and plots,
# the uncertainty summary): the pyarrow table and its numpy columns, 407 bytes measured at
# 10^6 rows by bench_study_scale.py --memory, plus the sweep's two derived columns and margin.
ROW_BYTES = 450
PART_BYTES_PER_ROW = 130  # Parquet on disk: 121 bytes per row measured on the paper's grid
LIMITS = {'points': 10 ** 7, 'seconds': 3600.0, 'memory': 0.5}  # memory: of physical RAM


def chunk_size_for(study: Study, workers: int, cap: int = 256) -> int:
    """Return the chunk size that gives every worker 2 chunks, at most ``cap`` points.

    A study of few robots (a pulse-only grid is one) is cut finer so that it spreads over
    the workers; the size is stored with the study, so a resume cuts it the same way.
    """
    per_variant = math.ceil(2 * max(1, workers) / study.n_variants)
    return max(1, min(cap, math.ceil(study.n_pulses / per_variant)))


@dataclass(frozen=True)
class Estimate:
    """A study's size before it runs: points, chunks, time, client memory, disk."""

    points: int
    chunks: int
    workers: int
    seconds: float  # wall time on ``workers`` processes
    memory: int  # [bytes] client memory at the end (all rows read back)
    disk: int  # [bytes] Parquet written

    def text(self) -> str:
        """One line of figures (CLI units: h, GiB)."""
        return (f'{self.points} points in {self.chunks} chunks: about {_duration(self.seconds)} '
                f'on {self.workers} worker{"s" if self.workers != 1 else ""} '
                f'({SECONDS_PER_POINT * 1e3:g} ms of a core per point), {_size(self.memory)} '
                f'of client memory to read the results back, {_size(self.disk)} of Parquet')

    def over(self, limits: Mapping[str, float] = LIMITS) -> list[str]:
        """Return the limits this study exceeds, each with its figure."""
        ram = _physical_memory()
        reasons = []
        if self.points > limits['points']:
            reasons.append(f'{self.points} points (limit {int(limits["points"])})')
        if self.seconds > limits['seconds']:
            reasons.append(f'{_duration(self.seconds)} (limit {_duration(limits["seconds"])})')
        if ram and self.memory > limits['memory'] * ram:
            reasons.append(f'{_size(self.memory)} of memory (limit {limits["memory"]:.0%} of '
                           f"this machine's {_size(ram)})")
        return reasons


def estimate(study: Study, workers: int) -> Estimate:
    """Estimate ``study`` on ``workers`` processes from the measured costs above."""
    n = study.n_points
    workers = max(1, workers)
    return Estimate(n, study.n_chunks, workers, n * SECONDS_PER_POINT / workers,
                    n * ROW_BYTES, n * PART_BYTES_PER_ROW)


def check_size(study: Study, workers: int, yes: bool = False) -> Estimate:
    """Return the estimate; refuse a study over :data:`LIMITS` unless ``yes``.

    :raises StudyError: with the figures and what goes over.
    """
    est = estimate(study, workers)
    reasons = est.over()
    if reasons and not yes:
        raise StudyError(f'refusing a study of {est.text()}: {"; ".join(reasons)}. Nothing '
                         f'was written; give --yes to run it anyway, or a coarser --vary')
    return est


def _physical_memory() -> int:
    try:
        return os.sysconf('SC_PAGE_SIZE') * os.sysconf('SC_PHYS_PAGES')
    except (ValueError, OSError, AttributeError):
        return 0


def _duration(seconds: float) -> str:
    if seconds < 120:
        return f'{seconds:.0f} s'
    if seconds < 7200:
        return f'{seconds / 60:.0f} min'
    if seconds < 2 * 86400:
        return f'{seconds / 3600:.1f} h'
    return f'{seconds / 86400:.1f} days'


def _size(n: float) -> str:
    for unit, scale in (('GiB', 2 ** 30), ('MiB', 2 ** 20), ('KiB', 2 ** 10)):
        if n >= scale:
            return f'{n / scale:.1f} {unit}'
    return f'{n:.0f} B'


@dataclass
class RunReport:
    """What one run did: chunks computed and skipped, times, rescheduling."""

    n_chunks: int
    computed: int = 0
    skipped: int = 0
    rescheduled: int = 0
    wall_s: float = 0.0
    compute_s: float = 0.0  # sum over chunks of the time spent integrating, on the workers
    write_s: float = 0.0  # time this process spent writing part files
    chunk_s: list[float] = field(default_factory=list)
    removed: list[str] = field(default_factory=list)  # what overwrite removed


class _Writer:
    """Turns chunk results into part files (atomically), with axis and pulse columns."""

    def __init__(self, study: Study, out: pathlib.Path) -> None:
        import pyarrow as pa

        self.pa = pa
        self.study, self.out = study, out
        self.schema = None

    def table(self, res: ChunkResult) -> object:
        pa, st = self.pa, self.study
        local = res.points % st.n_pulses
        v = int(res.points[0] // st.n_pulses)
        params, values = st.variant(v)
        pulses = st.pulses(local)
        cols: dict[str, object] = {'point': pa.array(res.points.astype(np.int64))}
        cols['gamma_max_rad'] = pulses.gamma_max
        cols['omega_c_rad_s'] = pulses.omega_c
        cols['omega_e_rad_s'] = pulses.omega_e
        cols['rest_s'] = pulses.rest_time
        n = len(local)
        if st.samples:
            cols['sample'] = np.full(n, v % len(st.samples), dtype=np.int64)
        for name, value in values.items():
            column = MOTOR if name == MOTOR else PARAMETERS[name].column
            cols[column] = pa.array([value] * n) if name == MOTOR else np.full(n, value)
        cols.update(res.columns)
        cols['kp'], cols['kd'] = np.full(n, params.kp), np.full(n, params.kd)
        cols['slip_m'] = np.full(n, params.slip)
        return pa.table(cols)

    def write(self, res: ChunkResult) -> None:
        import pyarrow.parquet as pq

        table = self.table(res)
        if self.schema is None:
            self.schema = table.schema
            desc = json.dumps(self.study.describe()).encode()
            pq.write_metadata(self.schema.with_metadata({META_KEY: desc}),
                              self.out / RESULTS / '_common_metadata')
        path = _part(self.out, res.index)
        tmp = path.with_suffix('.tmp')
        pq.write_table(table, tmp)
        os.replace(tmp, path)


def run_study(study: Study, out: pathlib.Path, executor: LocalExecutor | DaskExecutor, *,
              resume: bool = False, overwrite: bool = False,
              progress: Callable[[int, int], None] | None = None,
              on_chunk: Callable[[ChunkResult], None] | None = None,
              kernel: Callable[[Chunk], ChunkResult] = run_chunk) -> RunReport:
    """Compute the chunks of ``study`` not yet stored in ``out``; return what was done.

    :param resume: keep the part files already in ``out`` (the stored study must equal
        ``study`` and come from this model version).
    :param overwrite: a new study (not ``resume``) into a non-empty ``out`` removes the old
        study's files (listed in the report's ``removed``); without it that is refused.
    :param progress: called as ``progress(points_done, points_total)``.
    :param on_chunk: called with each new chunk result after its part file is written.
    :param kernel: what computes a chunk (the benchmark's stand-in measures the client alone).
    :raises StudyError: resuming a different study or a changed model, or a non-empty ``out``.
    """
    results = out / RESULTS
    removed: list[str] = []
    if resume:
        check_resumable(out, study)
        have = done_chunks(out, study)
    else:
        removed = clear_output(out, overwrite)
        have = set()
    results.mkdir(parents=True, exist_ok=True)
    writer = _Writer(study, out)
    if have:
        import pyarrow.parquet as pq

        writer.schema = pq.read_schema(results / '_common_metadata')
    todo = (i for i in range(study.n_chunks) if i not in have)
    report = RunReport(study.n_chunks, skipped=len(have), removed=removed)
    points_done = [sum(study.chunk_points(i) for i in have)]
    start = time.monotonic()
    if progress:
        progress(points_done[0], study.n_points)

    def done(res: ChunkResult) -> None:
        t0 = time.perf_counter()
        writer.write(res)
        report.write_s += time.perf_counter() - t0
        report.computed += 1
        report.compute_s += res.seconds
        report.chunk_s.append(res.seconds)
        points_done[0] += res.points.size
        if progress:
            progress(points_done[0], study.n_points)
        if on_chunk:
            on_chunk(res)

    try:
        executor.run(study.chunk, todo, done, fn=kernel)
    finally:
        report.wall_s = time.monotonic() - start
        report.rescheduled = executor.rescheduled
    return report


def compute(study: Study, executor: LocalExecutor | DaskExecutor,
            progress: Callable[[int, int], None] | None = None) -> dict[str, np.ndarray]:
    """Run every chunk of ``study`` and return the :data:`OUTPUTS` columns in point order.

    Nothing is stored (no resume): for small studies and library use.
    """
    n = study.n_points
    cols: dict[str, np.ndarray] = {}
    finished = [0]

    def done(res: ChunkResult) -> None:
        for name, values in res.columns.items():
            cols.setdefault(name, np.empty(n, dtype=values.dtype))[res.points] = values
        finished[0] += res.points.size
        if progress:
            progress(finished[0], n)
    executor.run(study.chunk, range(study.n_chunks), done)
    return cols


def load_results(out: pathlib.Path) -> tuple[Study, object]:
    """Read the study and all its rows (a pyarrow Table in point order).

    :raises StudyError: if chunks are missing (the study is not finished).
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    study = stored_study(out)
    missing = study.n_chunks - len(done_chunks(out, study))
    if missing:
        raise StudyError(f'{out}: {missing} of {study.n_chunks} chunks missing; '
                         f'finish it with --resume {out}')
    parts = [pq.read_table(_part(out, i)) for i in range(study.n_chunks)]
    table = pa.concat_tables(parts)
    if study.interleaved:
        order = np.argsort(table.column('point').to_numpy(), kind='stable')
        table = table.take(pa.array(order))
    return study, table


def columns(table: object) -> dict[str, np.ndarray]:
    """Return a pyarrow Table's columns as numpy arrays (strings as object arrays)."""
    return {name: table.column(name).to_numpy(zero_copy_only=False)
            for name in table.column_names}


def robot_fields(params: RobotParams) -> dict[str, float | bool | str]:
    """Return a RobotParams as the plain (JSON-able) mapping a :class:`Study` stores."""
    return {f.name: _plain(getattr(params, f.name)) for f in fields(params)}


def _plain(value: object) -> float | bool | str:
    # numbers become floats so that 1 and 1.0 describe the same study; flags and names stay
    return value if isinstance(value, (bool, str)) else float(value)
