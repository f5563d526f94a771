"""Fixtures shared by every package's tests and tests/: an isolated ROS 2 domain per test."""
from __future__ import annotations

from collections.abc import Callable, Iterator
import fcntl
import itertools
import os
import pathlib
import random
import signal
import subprocess
import sys
import tempfile
import time

import pytest

ROOT = pathlib.Path(__file__).resolve().parent
# Domain IDs 1..100 are safe for Fast DDS port arithmetic. Every test gets its own ID, and an
# flock on <tempdir>/trident-ros-domain-<id>.lock keeps concurrent runs on one machine off each
# other's domains (the lock is held until the test ends).
_DOMAINS = itertools.count(random.Random(os.getpid() ^ time.time_ns()).randrange(100))


# A test using any of these (directly or through another fixture) talks DDS or runs child
# processes; it is marked 'integration' automatically and left out of `make test-fast`.
INTEGRATION_FIXTURES = frozenset({'ros_domain', 'rclpy_context', 'make_node', 'executor',
                                  'processes'})


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption('--fast', action='store_true',
                     help='pure-core tests only (make test-fast): deselect tests marked '
                     'integration or slow, and skip a test that starts a process, opens a pty '
                     'or initialises rclpy without being marked')


def pytest_configure(config: pytest.Config) -> None:
    """Undo an inherited SIG_IGN for SIGINT (a run started with `&`), so child nodes get it."""
    # An ignored SIGINT is inherited across exec; a handled one is reset to the default.
    signal.signal(signal.SIGINT, signal.default_int_handler)


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Mark tests that use the DDS / process fixtures; with --fast, keep only the others."""
    for item in items:
        if INTEGRATION_FIXTURES & set(getattr(item, 'fixturenames', ())):
            item.add_marker(pytest.mark.integration)
    if not config.getoption('--fast'):
        return
    keep, drop = [], []
    for item in items:
        marked = item.get_closest_marker('integration') or item.get_closest_marker('slow')
        (drop if marked else keep).append(item)
    if drop:
        config.hook.pytest_deselected(items=drop)
        items[:] = keep


@pytest.fixture(autouse=True)
def _pure_core_guard(request: pytest.FixtureRequest,
                     monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    """Under --fast, refuse processes, ptys and rclpy: such a test is skipped, with a reason.

    So the fast selection cannot rot: a test that spawns a node without the fixtures (or an
    unmarked pty test) stops at its first process / pty / rclpy.init and is reported as a skip
    asking for the marker, instead of slowing `make test-fast` down or hanging it.
    """
    if not request.config.getoption('--fast'):
        yield
        return

    def refuse(what: str) -> Callable[..., object]:
        def call(*_args: object, **_kwargs: object) -> object:
            # Skipped (a BaseException) gets through the test's own except clauses.
            pytest.skip(f'{request.node.name} {what}: an integration test, run by make test; '
                        'mark it @pytest.mark.integration to leave it out of make test-fast')
        return call

    import pty
    monkeypatch.setattr(subprocess.Popen, '__init__', refuse('starts a process'))
    monkeypatch.setattr(os, 'openpty', refuse('opens a pty'))
    monkeypatch.setattr(pty, 'openpty', refuse('opens a pty'))
    if 'rclpy' in sys.modules:
        monkeypatch.setattr(sys.modules['rclpy'], 'init', refuse('initialises rclpy'))
    yield


def _claim_domain() -> tuple[int, object]:
    for _ in range(400):
        domain = next(_DOMAINS) % 100 + 1
        lock = open(pathlib.Path(tempfile.gettempdir()) / f'trident-ros-domain-{domain}.lock', 'w')
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            lock.close()
            continue
        return domain, lock
    raise RuntimeError('no free ROS_DOMAIN_ID in 1..100: too many concurrent test runs')


@pytest.fixture
def ros_domain(monkeypatch: pytest.MonkeyPatch) -> Iterator[int]:
    """Give the test its own ROS_DOMAIN_ID, localhost-only discovery; children inherit it."""
    domain, lock = _claim_domain()
    monkeypatch.setenv('ROS_DOMAIN_ID', str(domain))
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    try:
        yield domain
    finally:
        lock.close()


@pytest.fixture
def rclpy_context(ros_domain: int) -> Iterator[object]:
    """Init an rclpy context on the test's own domain; shut it down afterwards."""
    import rclpy
    from rclpy.context import Context

    context = Context()
    rclpy.init(context=context, domain_id=ros_domain)
    try:
        yield context
    finally:
        rclpy.try_shutdown(context=context)


@pytest.fixture
def make_node(rclpy_context: object) -> Iterator[Callable[..., object]]:
    """Create plain rclpy nodes in the test's context; destroyed at teardown."""
    import rclpy

    nodes = []

    def factory(name: str, **kwargs: object) -> object:
        node = rclpy.create_node(name, context=rclpy_context, **kwargs)
        nodes.append(node)
        return node

    yield factory
    for node in nodes:
        node.destroy_node()


@pytest.fixture
def executor(rclpy_context: object) -> Iterator[object]:
    """A single-threaded executor in the test's context."""
    from rclpy.executors import SingleThreadedExecutor

    ex = SingleThreadedExecutor(context=rclpy_context)
    yield ex
    ex.shutdown()


def spin_until(executor: object, predicate: Callable[[], bool], timeout: float,
               step: float = 0.05) -> bool:
    """Spin ``executor`` until ``predicate()`` is true or ``timeout`` seconds pass."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        executor.spin_once(timeout_sec=step)
    return predicate()


@pytest.fixture
def spin() -> Callable[..., bool]:
    """Return :func:`spin_until` for tests."""
    return spin_until


class Processes:
    """Start ROS executables as real child processes; terminate them all at teardown."""

    def __init__(self, log_dir: pathlib.Path) -> None:
        self.log_dir = log_dir
        self.procs: list[subprocess.Popen] = []

    def start(self, package: str, executable: str, *args: str,
              env: dict[str, str] | None = None) -> subprocess.Popen:
        """Run ``install/<package>/lib/<package>/<executable>`` as ``ros2 run`` would."""
        exe = ROOT / 'install' / package / 'lib' / package / executable
        log = open(self.log_dir / f'{executable}-{len(self.procs)}.log', 'wb')
        proc = subprocess.Popen([sys.executable, str(exe), *args], stdout=log,
                                stderr=subprocess.STDOUT, env={**os.environ, **(env or {})},
                                start_new_session=True)
        proc.log_path = log.name  # type: ignore[attr-defined]
        self.procs.append(proc)
        return proc

    def output(self, proc: subprocess.Popen) -> str:
        """Return what ``proc`` printed so far."""
        return pathlib.Path(proc.log_path).read_text(errors='replace')  # type: ignore

    def stop(self, proc: subprocess.Popen, timeout: float = 10.0) -> int:
        """SIGINT ``proc`` (as Ctrl-C would) and wait; kill it if it does not exit."""
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(timeout)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        return proc.returncode

    def stop_all(self) -> None:
        """Stop every process still running."""
        for proc in reversed(self.procs):
            self.stop(proc)


@pytest.fixture
def processes(ros_domain: int, tmp_path: pathlib.Path) -> Iterator[Processes]:
    """Start node executables on the test's domain; all are stopped at teardown."""
    procs = Processes(tmp_path)
    yield procs
    procs.stop_all()
