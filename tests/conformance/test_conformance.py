"""The protocol conformance suite (conformance.py) against both device implementations.

The C++ host build (``trident_fw_host``) and the emulator (``teensy_emulator``, the same C++
core behind its C ABI) each get a fresh device per check, on their own pty.
"""
from __future__ import annotations

from collections.abc import Iterator
import fcntl
import importlib.util
import pathlib
import select
import shutil
import signal
import subprocess
import sys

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


@pytest.fixture(params=['fw_host', 'emulator'])
def device(request, tmp_path) -> Iterator[object]:
    """A freshly booted device of each implementation, and a host session on its pty."""
    if request.param == 'fw_host':
        cmd = [str(request.getfixturevalue('fw_host_binary'))]
    else:
        cmd = [sys.executable, str(EMULATOR)]
    log = open(tmp_path / 'device.log', 'wb')
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=log)
    try:
        assert select.select([proc.stdout], [], [], 20.0)[0], 'device printed no PTY line'
        line = proc.stdout.readline().decode()
        assert line.startswith('PTY '), line
        dev = conformance.Device(line.split()[1])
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


def test_fuzz_2000_frames(device):
    conformance.check_fuzz(device, 2000)


@pytest.mark.slow
def test_fuzz_100000_frames(device):
    conformance.check_fuzz(device, 100_000, seed=2)
