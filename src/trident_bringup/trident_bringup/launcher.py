"""Run the described node set as separate processes; stop it motors-first (no rclpy here)."""
from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
import ctypes
from dataclasses import dataclass
import os
import pathlib
import signal
import subprocess
import sys
import time

from ament_index_python.packages import PackageNotFoundError, get_package_prefix

from trident_bringup.description import BRINGUP_PACKAGE, NodeSpec
from trident_common.ros_access import Access

READY_TIMEOUT = 10.0  # [s] for a ready_file (the emulator's pty link) to appear
STOP_TIMEOUT = 10.0  # [s] per process after SIGINT, before SIGTERM then SIGKILL
RECORDER_STOP_TIMEOUT = 30.0  # [s] the recorder writes its last chunks and metadata


PR_SET_PDEATHSIG = 1  # <linux/prctl.h>


class LaunchError(RuntimeError):
    """A process of the bringup cannot be started."""


def _die_with_bringup() -> None:
    """In the child: get SIGTERM if the bringup dies without stopping us (kill -9, a timeout)."""
    # a bringup started in the background ignores SIGINT; its nodes must still stop on it
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    if sys.platform.startswith('linux'):
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)


def executable_path(package: str, executable: str) -> pathlib.Path:
    """Return ``<prefix>/lib/<package>/<executable>``, where ``ros2 run`` finds it.

    :raises LaunchError: when the package or executable is not installed.
    """
    try:
        prefix = get_package_prefix(package)
    except PackageNotFoundError:
        raise LaunchError(f'package {package} is not installed (source the workspace)') from None
    path = pathlib.Path(prefix, 'lib', package, executable)
    if not path.is_file():
        raise LaunchError(f'{package} has no executable {executable} ({path})')
    return path


def command_line(spec: NodeSpec) -> list[str]:
    """Return the command that starts ``spec``, as ``ros2 run`` would."""
    exe = executable_path(spec.package, spec.executable)
    return [sys.executable, str(exe), *spec.arguments, *spec.ros_arguments()]


@dataclass
class Running:
    """A started process of the bringup."""

    spec: NodeSpec
    process: subprocess.Popen
    log: pathlib.Path | None

    @property
    def label(self) -> str:
        """Human-readable name."""
        return f'{self.spec.package}/{self.spec.executable}'


def _is_recorder(run: Running) -> bool:
    return run.spec.package == BRINGUP_PACKAGE and run.spec.executable == 'record'


def child_environment(access: Access | None = None,
                      base: Mapping[str, str] | None = None) -> dict[str, str]:
    """Return the environment of the bringup's processes: ``base`` (os.environ) with ``access``.

    The default access keeps ROS traffic on this computer
    (docs/contract.md#who-can-command-the-robot).
    """
    base = os.environ if base is None else base
    return {**base, **(Access() if access is None else access).environment()}


class Bringup:
    """Start ``specs`` in order; :meth:`stop` disables the motors, then stops everything.

    Each process gets ``environment`` (default :func:`child_environment`: LOCALHOST discovery).
    """

    def __init__(self, specs: Sequence[NodeSpec], *, log_dir: pathlib.Path | None = None,
                 disable_motors: Callable[[], str] | None = None,
                 report: Callable[[str], None] = print,
                 environment: Mapping[str, str] | None = None) -> None:
        self.environment = dict(child_environment() if environment is None else environment)
        self.specs = list(specs)
        self.log_dir = log_dir
        self.disable_motors = disable_motors
        self.report = report
        self.running: list[Running] = []

    def start(self, specs: Sequence[NodeSpec] | None = None) -> None:
        """Start every process (or those of ``specs``); on a failure stop all started.

        :raises LaunchError: naming the process that could not start.
        """
        if self.log_dir is not None:
            self.log_dir.mkdir(parents=True, exist_ok=True)
        try:
            for spec in self.specs if specs is None else specs:
                self._start_one(spec)
        except LaunchError:
            self.stop()
            raise

    def _start_one(self, spec: NodeSpec) -> None:
        cmd = command_line(spec)
        if spec.ready_file and os.path.islink(spec.ready_file) and not os.path.exists(
                spec.ready_file):
            os.unlink(spec.ready_file)  # dangling link of a killed emulator: not "ready"
        log_path = None
        out = None
        if self.log_dir is not None:
            log_path = self.log_dir / f'{spec.executable}.log'
            out = log_path.open('wb')
        # own session: a terminal Ctrl-C reaches only us, so we choose the shutdown order
        proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT if out else None,
                                env=self.environment, start_new_session=True,
                                preexec_fn=_die_with_bringup)
        if out is not None:
            out.close()
        run = Running(spec, proc, log_path)
        self.running.append(run)
        self.report(f'bringup: started {run.label} (pid {proc.pid})')
        if spec.ready_file:
            deadline = time.monotonic() + READY_TIMEOUT
            while not os.path.exists(spec.ready_file):
                if proc.poll() is not None or time.monotonic() > deadline:
                    raise LaunchError(f'{run.label} did not create {spec.ready_file}')
                time.sleep(0.05)

    def exited(self) -> list[Running]:
        """Return the processes that have ended on their own."""
        return [r for r in self.running if r.process.poll() is not None]

    def stop(self) -> None:
        """Disable the motors, stop the nodes (recorder last), leave nothing running."""
        if self.disable_motors is not None and any(r.process.poll() is None
                                                   for r in self.running):
            try:
                self.report(f'bringup: {self.disable_motors()}')
            except RuntimeError as exc:  # MotorCommandError: report, stop the nodes anyway
                self.report(f'bringup: could not disable the motors: {exc}')
        # reverse description order (gait, mocap, ..., backend, emulator), whatever the start order
        order = sorted((r for r in self.running if not _is_recorder(r)),
                       key=lambda r: self.specs.index(r.spec), reverse=True)
        order += [r for r in self.running if _is_recorder(r)]
        for run in order:
            timeout = RECORDER_STOP_TIMEOUT if _is_recorder(run) else STOP_TIMEOUT
            self._stop_one(run, timeout)
        self.running = []

    def _stop_one(self, run: Running, timeout: float) -> None:
        proc = run.process
        for sig, wait in ((signal.SIGINT, timeout), (signal.SIGTERM, 3.0),
                          (signal.SIGKILL, 3.0)):
            if proc.poll() is not None:
                break
            try:
                os.killpg(proc.pid, sig)  # the process group: children of the node go too
            except ProcessLookupError:
                break
            try:
                proc.wait(wait)
            except subprocess.TimeoutExpired:
                self.report(f'bringup: {run.label} ignored {sig.name}')
        try:
            os.killpg(proc.pid, signal.SIGKILL)  # anything the node left in its group
        except (ProcessLookupError, PermissionError):
            pass
        self.report(f'bringup: stopped {run.label} (exit {proc.returncode})')

    def __enter__(self) -> Bringup:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()
