"""One backend per namespace and domain: a host lock at once, then a DDS check during start-up.

Two backends serving the same ``trident/enable`` would mix two robots' topics, and a request
(enable, disable, a lifecycle transition, a steer goal) would reach both. The check has two
parts (docs/contract.md#one-backend-per-namespace):

- :class:`HostClaim`: an ``flock`` on a file keyed by ``ROS_DOMAIN_ID`` and namespace, held for
  the bringup's lifetime and released by the kernel when the process ends (even on kill -9).
  A second bringup on the same host is refused before it starts anything.
- :class:`PeerCheck`: a probe node, created before any process, listens :data:`DISCOVERY_WINDOW`
  for a server of ``trident/enable`` in the namespace (:meth:`PeerCheck.quiet`) while the
  passive nodes start; any server seen then is another backend's (one on another host, or one
  started without bringup), since ours is started only afterwards. Then
  :meth:`PeerCheck.verdict` waits for our own server and refuses a second one.
"""
from __future__ import annotations

import fcntl
import os
import pathlib
import tempfile
import time

import rclpy
from rclpy.context import Context
from rclpy.signals import SignalHandlerOptions

from trident_common import names

# [s] how long the probe listens before "no other backend": a fresh probe saw an already running
# server either within its first announcements (~0.1 s) or only at the running participant's
# next periodic one (every 3 s in Fast DDS): at most 3.2 s on a loaded host
# (bench/bench_backend_check.py), so one period plus 1 s. It overlaps the start-up.
DISCOVERY_WINDOW = 4.0
OWN_SERVER_TIMEOUT = 30.0  # [s] for the bringup's own backend to serve trident/enable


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
    """Count the servers of ``trident/enable`` in a namespace, from before our backend starts."""

    def __init__(self, namespace: str = '/', window: float = DISCOVERY_WINDOW) -> None:
        self.namespace = names.check_namespace(namespace)
        self.window = window
        self.service = names.absolute(names.ENABLE, self.namespace)
        self._context = Context()
        # no signal handlers: the calling tool owns SIGINT/SIGTERM (bringup's shutdown sequence)
        rclpy.init(context=self._context, signal_handler_options=SignalHandlerOptions.NO)
        self._node = rclpy.create_node('trident_backend_probe', context=self._context,
                                       namespace=self.namespace)
        self.started = time.monotonic()

    def servers(self) -> int:
        """Return how many servers of the service the probe sees now."""
        return self._node.count_services(self.service)

    def quiet(self, step: float = 0.02) -> str | None:
        """Listen until :attr:`window` seconds after the probe started; return why not, or None.

        Call it before starting our own backend: any server seen is another backend's.
        """
        while True:
            if self.servers():
                return self._busy()
            if time.monotonic() - self.started >= self.window:
                return None
            time.sleep(step)

    def verdict(self, timeout: float = OWN_SERVER_TIMEOUT, step: float = 0.02) -> str | None:
        """After :meth:`quiet`, with our backend started: wait until its server is seen.

        Return why our backend must not run (two servers: another one appeared meanwhile),
        or None once ours is the one server, or after ``timeout`` without any (our backend did
        not start: the caller reports that).
        """
        deadline = time.monotonic() + timeout
        while True:
            count = self.servers()
            if count >= 2:
                return self._busy()
            if count == 1 or time.monotonic() > deadline:
                return None
            time.sleep(step)

    def _busy(self) -> str:
        return (f'another Trident backend already serves {_where(self.namespace)}; stop it, '
                'or use another --namespace or ROS_DOMAIN_ID')

    def close(self) -> None:
        """Destroy the probe node and its context."""
        self._node.destroy_node()
        rclpy.try_shutdown(context=self._context)
