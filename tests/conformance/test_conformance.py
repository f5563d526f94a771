"""The protocol conformance suite (conformance.py) against both device implementations.

The C++ host build (``trident_fw_host``) and the emulator (``teensy_emulator``, the same C++
core behind its C ABI) each get a fresh device per check, on their own pty.
"""
from __future__ import annotations

from collections.abc import Iterator
import contextlib
import fcntl
import importlib.util
import pathlib
import select
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import uuid

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
FW_DIR = ROOT / 'firmware' / 'trident_teensy'
EMULATOR = ROOT / 'install' / 'trident_emulator' / 'lib' / 'trident_emulator' / 'teensy_emulator'
_spec = importlib.util.spec_from_file_location('conformance', pathlib.Path(__file__).parent /
                                               'conformance.py')
conformance = importlib.util.module_from_spec(_spec)
sys.modules['conformance'] = conformance  # dataclasses look their module up there
_spec.loader.exec_module(conformance)


@pytest.fixture(scope='session')
def fw_host_binary() -> pathlib.Path:
    """Build trident_fw_host (make, incremental; locked against parallel runs)."""
    if shutil.which('make') is None or shutil.which('g++') is None:
        pytest.fail('make and g++ are needed to build trident_fw_host')
    build = FW_DIR / 'build' / 'pytest'
    build.mkdir(parents=True, exist_ok=True)
    with open(build / '.lock', 'w') as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        result = subprocess.run(
            ['make', '-j2', '-C', str(FW_DIR), 'BUILD=build/pytest',
             'CXXFLAGS=-std=c++17 -O0 -Wall -Wextra -Werror -Wshadow', 'build/pytest/'
             'trident_fw_host'], capture_output=True, text=True, timeout=240)
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-2000:]
    return build / 'trident_fw_host'


def _joint_mover(kind: str, proc: subprocess.Popen, control: pathlib.Path):
    """Return force_joint(out) for the device: beyond its trip angle (True) or back at 0."""
    if kind == 'fw_host':
        state = {'out': False}

        def toggle(out: bool) -> None:  # SIGUSR2 toggles joint 2 at its -100 deg stop
            if state['out'] != out:
                proc.send_signal(signal.SIGUSR2)
                state['out'] = out
        return toggle

    def hold(out: bool) -> None:  # the emulator's hand, through its control socket
        with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as sock:
            sock.settimeout(2.0)
            sock.connect(str(control))
            sock.sendall(b'hold-joint 2 -100\n' if out else b'hold-joint 2 0\n')
            assert sock.recv(256).startswith(b'ok')
    return hold


@pytest.fixture(params=['fw_host', 'emulator'])
def device(request, tmp_path) -> Iterator[object]:
    """A freshly booted device of each implementation, and a host session on its pty."""
    with _device(request, tmp_path, request.param, []) as dev:
        yield dev


@pytest.fixture(params=['fw_host', 'emulator'])
def kind(request) -> str:
    """Which implementation: the C++ host build or the emulator."""
    return request.param


@contextlib.contextmanager
def _device(request, tmp_path, kind: str, flags: list[str]) -> Iterator[object]:
    """Start a device of ``kind`` with ``flags``; yield a host session on its pty."""
    control = pathlib.Path(tempfile.gettempdir()) / f'trident-control-{uuid.uuid4().hex[:12]}'
    if kind == 'fw_host':
        cmd = [str(request.getfixturevalue('fw_host_binary')), *flags]
    else:
        cmd = [sys.executable, str(EMULATOR), '--control', str(control), *flags]
    log = open(tmp_path / 'device.log', 'wb')
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=log)
    try:
        assert select.select([proc.stdout], [], [], 20.0)[0], 'device printed no PTY line'
        line = proc.stdout.readline().decode()
        if kind == 'emulator':
            line = proc.stdout.readline().decode()  # PTY follows CONTROL
        assert line.startswith('PTY '), line
        dev = conformance.Device(line.split()[1])
        dev.tick_locked = kind == 'emulator'  # it stamps each tick's due time
        dev.force_joint = _joint_mover(kind, proc, control)
        try:
            yield dev
        finally:
            dev.close()
        assert proc.poll() is None, 'the device died'
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(5.0)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        proc.stdout.close()
        log.close()


@pytest.mark.parametrize('check', conformance.CHECKS, ids=lambda c: c.__name__[6:])
def test_conformance(device, check):
    check(device)


@pytest.mark.parametrize('check', list(conformance.FAULT_CHECKS), ids=lambda c: c.__name__[6:])
def test_conformance_with_a_fault(request, tmp_path, kind, check):
    """The protocol 3 trips and flags, each on a device started with its fault."""
    with _device(request, tmp_path, kind, conformance.FAULT_CHECKS[check]) as dev:
        check(dev)


def test_fuzz_2000_frames(device):
    conformance.check_fuzz(device, 2000)


@pytest.mark.slow
def test_fuzz_100000_frames(device):
    conformance.check_fuzz(device, 100_000, seed=2)
