"""Every node exits 0 without a traceback on SIGINT and on SIGTERM (one shutdown pattern).

``sim_node`` has its own test (it must also report the motors disabled); ``gait_node`` follows
the same pattern in its own package.
"""
from __future__ import annotations

import contextlib
import pathlib
import signal
import subprocess
import sys
import time

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]

NODES = {  # executable: (package, node name, arguments)
    'mocap_node': ('trident_mocap', 'mocap_node', ()),
    'driver_node': ('trident_driver', 'driver_node',
                    ('--ros-args', '-p', 'port:=/nonexistent/trident_tty')),
    'record': ('trident_bringup', 'trident_recorder', ()),
}
# mocap_node used to fail 1 time in 6 on SIGTERM (rclpy's handler invalidated the context under
# a spinning executor): a few rounds each
CASES = [(exe, sig, n) for exe in NODES for sig in (signal.SIGINT, signal.SIGTERM)
         for n in range(3 if exe == 'mocap_node' else 1)]


@pytest.mark.parametrize('executable,sig,_round', CASES,
                         ids=[f'{e}-{s.name}-{n}' for e, s, n in CASES])
def test_node_stops_cleanly_on_the_signal(executable, sig, _round, processes, make_node,
                                          tmp_path):
    package, name, args = NODES[executable]
    if executable == 'record':
        args = ('-o', str(tmp_path / 'bag'))
    proc = processes.start(package, executable, *args)
    probe = make_node('shutdown_probe')
    deadline = time.monotonic() + 20.0
    while name not in probe.get_node_names() and proc.poll() is None:
        assert time.monotonic() < deadline, processes.output(proc)
        time.sleep(0.05)  # graph discovery has no event to wait on from a plain node
    assert proc.poll() is None, processes.output(proc)
    proc.send_signal(sig)
    assert proc.wait(15.0) == 0, processes.output(proc)
    out = processes.output(proc)
    assert 'Traceback' not in out and 'RCLError' not in out, out


@pytest.mark.parametrize('executable', ['driver_node', 'mocap_node'])
def test_node_stops_cleanly_when_its_parent_is_killed(executable, ros_domain, make_node,
                                                      tmp_path):
    # what an upstream `ros2 launch` stopped by SIGTERM (or SIGKILL) does to its children
    import psutil

    package, name, args = NODES[executable]
    exe = ROOT / 'install' / package / 'lib' / package / executable
    log = tmp_path / 'node.log'
    parent = subprocess.Popen(
        [sys.executable, '-c', 'import subprocess, sys; '
         f'p = subprocess.Popen([sys.executable, *sys.argv[1:]], stdout=open({str(log)!r}, "wb"),'
         ' stderr=subprocess.STDOUT); print(p.pid, flush=True); p.wait()',
         str(exe), *args], stdout=subprocess.PIPE, text=True, start_new_session=True)
    try:
        child = psutil.Process(int(parent.stdout.readline()))
        probe = make_node('parent_probe')
        deadline = time.monotonic() + 20.0
        while name not in probe.get_node_names():
            assert time.monotonic() < deadline and child.is_running(), log.read_text()
            time.sleep(0.05)
        parent.kill()
        parent.wait()
        gone, _ = psutil.wait_procs([child], timeout=15.0)
        assert gone, f'{executable} outlived its parent:\n{log.read_text()}'
        out = log.read_text()
        assert 'Traceback' not in out, out
    finally:
        if parent.poll() is None:
            parent.kill()
            parent.wait()
        with contextlib.suppress(psutil.NoSuchProcess, NameError):
            child.kill()
