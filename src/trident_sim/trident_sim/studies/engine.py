"""The study engine: a study cut into chunks of points, run on local processes or Dask.

A :class:`Study` is a set of robots (the product of its robot axes, times its Monte Carlo
samples) and a set of pulses (the product of its pulse axes). Each chunk is one robot and an
interleaved share of the pulses, integrated in one :class:`BatchIntegrator` call by
:func:`run_chunk`. Only the chunk (robot parameters and pulse arrays) goes to a worker and only
its result rows come back.

Chunking depends on the study alone (never on the number of workers), the chunk kernel is a
pure function of its chunk, and results are put back in point order, so a study gives the same
bits on one process, on a pool, on a Dask cluster, or resumed after a kill.

Storage (``out/results/``): one Parquet file per chunk, ``part-NNNNNN.parquet``, written
atomically once the chunk is done, and ``_common_metadata`` with the schema and the study's
full description (``trident.study``: axes, fixed parameters, tolerances, model version).
``--resume`` reads that description and computes only the chunks without a part file.

Executors: :class:`LocalExecutor` (process pool, the default; a pool broken by a killed worker
is rebuilt and the unfinished chunks are resubmitted) and :class:`DaskExecutor`
(``tcp://HOST:8786`` or ``local:N``; dask is imported only then, and it reschedules the chunks
of a lost worker itself).
"""
from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from concurrent.futures import FIRST_COMPLETED, CancelledError, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
import contextlib
from dataclasses import dataclass, field, fields, replace
import functools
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

FORMAT = 1  # version of the stored study layout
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

    def pulses(self) -> PulseArrays:
        """All pulses of one robot, in point order (first pulse axis slowest); cached."""
        return self._pulse_grid

    @functools.cached_property
    def _pulse_grid(self) -> PulseArrays:
        grid = np.meshgrid(*[np.asarray(a.values, float) for a in self.pulse_axes],
                           indexing='ij')
        varied = {a.name: g.ravel() for a, g in zip(self.pulse_axes, grid, strict=True)}
        n = self.n_pulses
        cols = [varied.get(name, np.full(n, float(self.pulse[name]))) for name in PULSE_FIELDS]
        return PulseArrays(*cols)

    def chunk(self, index: int) -> Chunk:
        """Return chunk ``index``: robot v, every c-th pulse from j (interleaved).

        Interleaving spreads the slow points (small omega_c) over all chunks.
        """
        c = self.chunks_per_variant
        v, j = divmod(index, c)
        params, _ = self.variant(v)
        local = np.arange(j, self.n_pulses, c)
        p = self.pulses()
        sub = PulseArrays(p.gamma_max[local], p.omega_c[local], p.omega_e[local],
                          p.rest_time[local])
        return Chunk(index, params, sub, v * self.n_pulses + local, self.drag, self.rtol,
                     self.atol)

    def describe(self) -> dict:
        """Return the JSON-able description stored with the results."""
        return {'format': FORMAT, 'kind': self.kind, 'model_version': model_version(),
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
        if desc.get('format') != FORMAT:
            raise StudyError(f'study format {desc.get("format")!r} is not {FORMAT}')
        axes = tuple(Axis(a['name'], tuple(a['values'])) for a in desc['axes'])
        return cls(desc['kind'], desc['robots'], desc['motor'], desc['pulse'], axes,
                   tuple(desc['samples']), desc['drag'], desc['rtol'], desc['atol'],
                   desc['chunk_size'], desc.get('extra', {}))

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


class LocalExecutor:
    """Chunks on a local process pool (all cores by default); no cluster needed."""

    max_breaks = 3  # pools rebuilt after a killed worker before the study gives up

    def __init__(self, workers: int | None = None) -> None:
        self.workers = max(1, workers or os.cpu_count() or 1)
        self.rescheduled = 0

    def __str__(self) -> str:
        return f'{self.workers} local process{"es" if self.workers > 1 else ""}'

    def run(self, make: Callable[[int], object], todo: list[int], done: Callable[[object], None],
            fn: Callable[[object], object] = run_chunk) -> None:
        """Run ``fn(make(i))`` for every i in ``todo``; hand each result to ``done``."""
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
        with ProcessPoolExecutor(workers, mp_context=_fork_context()) as pool:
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


class DaskExecutor:
    """Chunks on a Dask distributed cluster: ``tcp://HOST:PORT`` or ``local:N``."""

    def __init__(self, address: str) -> None:
        self.address = address
        self.rescheduled = 0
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

        try:
            self._connect(distributed, logging)
        except (OSError, CommClosedError) as err:
            self.close()
            raise StudyError(f'cannot reach the Dask scheduler {self.address}: {err}') from None
        return self

    def _connect(self, distributed: object, logging: object) -> None:
        if self.address.startswith('local:'):
            try:
                n = int(self.address.split(':', 1)[1])
            except ValueError:
                n = 0
            if n < 1:
                raise StudyError(f'--cluster {self.address}: expected local:N with N >= 1')
            self._cluster = distributed.LocalCluster(
                n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                silence_logs=logging.ERROR)
            self._client = distributed.Client(self._cluster)
        else:
            self._client = distributed.Client(self.address, timeout=10)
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

    def close(self) -> None:
        """Close the client and the local cluster if this executor made one."""
        if self._client is not None:
            self._client.close()
            self._client = None
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None

    def run(self, make: Callable[[int], object], todo: list[int], done: Callable[[object], None],
            fn: Callable[[object], object] = run_chunk) -> None:
        """Submit ``fn(make(i))`` for every i; the scheduler reruns the tasks of a lost worker."""
        from distributed import as_completed

        client = self._client
        tag = f'{getattr(fn, "__name__", "task")}-{os.getpid()}-{time.monotonic_ns()}'
        futures = [client.submit(fn, make(i), key=f'trident-{tag}-{i}', pure=False)
                   for i in todo]
        from distributed import KilledWorker
        from distributed.comm import CommClosedError

        try:
            for fut in as_completed(futures):
                done(fut.result())
                fut.release()
        except KeyboardInterrupt:
            client.cancel(futures)
            raise
        except KilledWorker as err:
            raise StudyError(f'a chunk killed every worker that ran it ({err}); the chunks '
                             f'done so far are kept: --resume') from None
        except (OSError, CommClosedError, CancelledError) as err:
            raise StudyError(f'lost the Dask scheduler {self.address} ({err!r}); the chunks '
                             f'done so far are kept: --resume') from None


def executor_for(cluster: str | None, workers: int | None = None) -> LocalExecutor | DaskExecutor:
    """Return the executor a ``--cluster`` value names (None: local processes).

    A :class:`DaskExecutor` must be entered (``with``) before use; see :func:`running`.
    """
    if not cluster:
        return LocalExecutor(workers)
    if cluster.startswith(('tcp://', 'tls://', 'local:')) or '://' in cluster:
        return DaskExecutor(cluster)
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


def stored_study(out: pathlib.Path) -> Study:
    """Return the study stored in ``out`` (for ``--resume``).

    :raises StudyError: if ``out`` holds no study.
    """
    import pyarrow.parquet as pq

    meta = out / RESULTS / '_common_metadata'
    if not meta.is_file():
        raise StudyError(f'{out} holds no study (no {RESULTS}/_common_metadata)')
    return Study.load(json.loads(pq.read_schema(meta).metadata[META_KEY]))


def done_chunks(out: pathlib.Path, study: Study) -> set[int]:
    """Chunks of ``study`` whose part file exists in ``out``."""
    return {i for i in range(study.n_chunks) if _part(out, i).is_file()}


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


class _Writer:
    """Turns chunk results into part files (atomically), with axis and pulse columns."""

    def __init__(self, study: Study, out: pathlib.Path) -> None:
        import pyarrow as pa

        self.pa = pa
        self.study, self.out = study, out
        self.pulses = study.pulses()
        self.schema = None

    def table(self, res: ChunkResult) -> object:
        pa, st = self.pa, self.study
        local = res.points % st.n_pulses
        v = int(res.points[0] // st.n_pulses)
        params, values = st.variant(v)
        cols: dict[str, object] = {'point': pa.array(res.points.astype(np.int64))}
        cols['gamma_max_rad'] = self.pulses.gamma_max[local]
        cols['omega_c_rad_s'] = self.pulses.omega_c[local]
        cols['omega_e_rad_s'] = self.pulses.omega_e[local]
        cols['rest_s'] = self.pulses.rest_time[local]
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
              resume: bool = False,
              progress: Callable[[int, int], None] | None = None,
              on_chunk: Callable[[ChunkResult], None] | None = None) -> RunReport:
    """Compute the chunks of ``study`` not yet stored in ``out``; return what was done.

    :param resume: keep the part files already in ``out`` (the stored study must equal
        ``study``); otherwise ``out``'s old results are removed first.
    :param progress: called as ``progress(points_done, points_total)``.
    :param on_chunk: called with each new chunk result after its part file is written.
    :raises StudyError: resuming a different study or a changed model.
    """
    results = out / RESULTS
    if resume:
        old = stored_study(out) if (results / '_common_metadata').is_file() else None
        if old is not None and not old.same_as(study):
            raise StudyError(f'{out} holds another study (or another model version); '
                             f'resume it with its own description or use another --out')
        have = done_chunks(out, study)
    else:
        if results.is_dir():
            for f in results.iterdir():
                if f.name.startswith(('part-', '_common_metadata')):
                    f.unlink()
        have = set()
    results.mkdir(parents=True, exist_ok=True)
    writer = _Writer(study, out)
    if have:
        import pyarrow.parquet as pq

        writer.schema = pq.read_schema(results / '_common_metadata')
    todo = [i for i in range(study.n_chunks) if i not in have]
    report = RunReport(study.n_chunks, skipped=len(have))
    counts = [study.chunk(i).points.size for i in sorted(have)]
    points_done = [sum(counts)]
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
        executor.run(study.chunk, todo, done)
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
    executor.run(study.chunk, list(range(study.n_chunks)), done)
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
    order = np.argsort(table.column('point').to_numpy(), kind='stable')
    return study, table.take(pa.array(order))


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

