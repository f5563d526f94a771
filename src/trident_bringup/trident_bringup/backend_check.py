"""One backend per namespace and domain: a host lock at once, then a DDS check beside the start-up.

Two backends serving the same ``trident/enable`` would mix two robots' topics, and a request
(enable, disable, a lifecycle transition, a steer goal) would reach both. The check has two
parts (docs/contract.md#one-backend-per-namespace):

- :class:`HostClaim`: an ``flock`` on a file keyed by ``ROS_DOMAIN_ID`` and namespace, held for
  the bringup's lifetime and released by the kernel when the process ends (even on kill -9).
  A second bringup on the same host is refused before it starts anything.
- :class:`PeerCheck`: a probe node, created before any process, subscribes to the backends'
  claims (``trident/backend``) and counts the servers of ``trident/enable`` in the namespace
  while every process starts. :meth:`PeerCheck.settle` returns once our backend's claim has
  arrived and :data:`DISCOVERY_WINDOW` has passed since the probe started with no other
  backend seen (:class:`trident_common.claim.ClaimCheck` decides); afterwards
  :meth:`PeerCheck.findings` reports backends that appear later.
"""
from __future__ import annotations

from collections.abc import Callable
import fcntl
import os
import pathlib
import tempfile
import time

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import String

from trident_bringup.launcher import LaunchError
from trident_common import names
from trident_common.claim import Action, BackendClaim, ClaimCheck, ClaimError, Finding, new_token
from trident_common_ros import qos

# [s] how long the probe listens before "no other backend": a fresh probe saw an already running
# server either within its first announcements (~0.1 s) or only at the running participant's
# next periodic one (every 3 s in Fast DDS): at most 3.2 s on a loaded host
# (bench/bench_backend_check.py), so one period plus 1 s. It runs beside the start-up of every
# process; only the calls of the namespace's services wait for it.
DISCOVERY_WINDOW = 4.0
OWN_CLAIM_TIMEOUT = 30.0  # [s] for the bringup's own backend to claim and serve trident/enable
CLAIMS_PER_WAIT = 10  # claims taken at most per wait beyond the first (they are few)


class BackendBusy(RuntimeError):
    """Another backend serves ``trident/enable`` in this namespace on this domain."""


def domain_id() -> int:
    """Return the ROS domain of this process (``ROS_DOMAIN_ID``, default 0)."""
    text = os.environ.get('ROS_DOMAIN_ID', '').strip()
    return int(text) if text.isdigit() else 0


def _where(namespace: str) -> str:
    return f'{names.absolute(names.ENABLE, namespace)} on ROS_DOMAIN_ID={domain_id()}'


def lock_path(namespace: str, domain: int) -> pathlib.Path:
    """Return the host-wide lock file of (domain, namespace), shared by every user."""
    ns = names.check_namespace(namespace)
    key = '' if ns == '/' else '-' + ns[1:].replace('/', '.')  # '.' is never in a token
    return pathlib.Path(tempfile.gettempdir(), f'trident-backend-{domain}{key}.lock')


class HostClaim:
    """Hold the host's lock of (domain, namespace) until :meth:`release` or process exit."""

    def __init__(self, namespace: str = '/') -> None:
        self.namespace = names.check_namespace(namespace)
        self.path = lock_path(self.namespace, domain_id())
        self._fd = -1

    def acquire(self) -> None:
        """Take the lock at once, or refuse.

        :raises BackendBusy: naming the service, the domain and the holder's pid.
        """
        try:  # another user's file is not writable for us, but an flock needs only a read fd
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o666)
            writable = True
        except PermissionError:
            fd = os.open(self.path, os.O_RDONLY | os.O_NOFOLLOW)
            writable = False
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 32, 0).decode(errors='replace').strip()
            os.close(fd)
            pid = f' (pid {holder})' if holder.isdigit() else ''
            raise BackendBusy(f'a Trident bringup{pid} on this host already runs the backend '
                              f'of {_where(self.namespace)}; stop it, or use another '
                              '--namespace or ROS_DOMAIN_ID') from None
        if writable:
            os.ftruncate(fd, 0)
            os.pwrite(fd, f'{os.getpid()}\n'.encode(), 0)
            try:
                os.fchmod(fd, 0o666)  # others may open it read-write too (umask)
            except PermissionError:
                pass
        self._fd = fd

    def release(self) -> None:
        """Drop the lock (the file stays: removing it would race with a new claimant)."""
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1

    def __enter__(self) -> HostClaim:
        self.acquire()
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()


class PeerCheck:
    """Watch the claims and servers of ``trident/enable`` in a namespace, from before any start.

    The probe's subscription is served only inside :meth:`wait` (no thread): the claims wait in
    its reader meanwhile.
    """

    def __init__(self, namespace: str = '/', window: float = DISCOVERY_WINDOW) -> None:
        self.namespace = names.check_namespace(namespace)
        self.service = names.absolute(names.ENABLE, self.namespace)
        self.token = new_token()  # give it to our backend (description.with_backend_token)
        self._context = Context()
        # no signal handlers: the calling tool owns SIGINT/SIGTERM (bringup's shutdown sequence)
        rclpy.init(context=self._context, signal_handler_options=SignalHandlerOptions.NO)
        self._node = rclpy.create_node('trident_backend_probe', context=self._context,
                                       namespace=self.namespace)
        self._executor = SingleThreadedExecutor(context=self._context)
        self._executor.add_node(self._node)
        self._bad: set[str] = set()
        self.check = ClaimCheck(self.token, _where(self.namespace), window, time.monotonic())
        self._node.create_subscription(String, names.BACKEND_CLAIM, self._on_claim,
                                       qos.CLAIM_LISTENER)

    def _on_claim(self, msg: String) -> None:
        try:
            self.check.add(BackendClaim.from_json(msg.data))
        except ClaimError as exc:
            if msg.data not in self._bad:  # said once; the check goes on without it
                self._bad.add(msg.data)
                self._node.get_logger().warning(f'ignored on {names.BACKEND_CLAIM}: {exc}')

    def servers(self) -> int:
        """Return how many servers of the service the probe sees now."""
        return self._node.count_services(self.service)

    def wait(self, seconds: float) -> None:
        """Take the claims that arrive within ``seconds`` (returns early after one)."""
        self._executor.spin_once(timeout_sec=seconds)
        for _ in range(CLAIMS_PER_WAIT):  # and any others already waiting, without waiting
            self._executor.spin_once(timeout_sec=0.0)

    def findings(self) -> list[Finding]:
        """Return what the probe has found since the last call (:meth:`ClaimCheck.findings`)."""
        self.wait(0.0)
        return self.check.findings(time.monotonic(), self.servers())

    def settle(self, gone: Callable[[], str | None] = lambda: None,
               timeout: float = OWN_CLAIM_TIMEOUT, step: float = 0.02) -> None:
        """Wait until the check has settled: our claim in, the window passed, no other backend.

        :param gone: returns why our backend cannot claim any more (its process exited), or
            None.
        :raises BackendBusy: another backend was seen (its claim, or a second server).
        :raises LaunchError: our backend exited, or did not claim within ``timeout`` seconds.
        """
        deadline = time.monotonic() + timeout
        while True:
            for finding in self.findings():
                if finding.action is Action.BUSY:
                    raise BackendBusy(finding.text)
                if finding.action is Action.READY:
                    return
            why = gone()
            if why is None and time.monotonic() > deadline:
                why = f'did not claim {names.absolute(names.BACKEND_CLAIM, self.namespace)} ' \
                      f'and serve {self.service} within {timeout:g} s'
            if why is not None:
                raise LaunchError(f'our backend {why}; nothing of the namespace was called')
            self.wait(step)

    def close(self) -> None:
        """Destroy the probe node and its context."""
        self._executor.shutdown(timeout_sec=0.0)
        self._node.destroy_node()
        rclpy.try_shutdown(context=self._context)
