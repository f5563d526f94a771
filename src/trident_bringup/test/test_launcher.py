"""The process launcher: start order, shutdown when the motors cannot be disabled."""
from __future__ import annotations

import time

import psutil
import pytest

from trident_bringup.description import NodeSpec
from trident_bringup.launcher import Bringup, LaunchError
from trident_bringup.motors import MotorCommandError, set_motors


def test_stop_reports_a_failed_disable_and_still_stops_everything(ros_domain, tmp_path):
    lines: list[str] = []
    calls: list[str] = []

    def disable() -> str:
        calls.append('disable')
        return set_motors(False, timeout=0.5)  # no backend on this domain

    spec = NodeSpec('trident_bringup', 'record', 'trident_recorder',
                    arguments=('-o', str(tmp_path / 'bag')))
    bringup = Bringup([spec], log_dir=tmp_path / 'logs', disable_motors=disable,
                      report=lines.append)
    bringup.start()
    pid = bringup.running[0].process.pid
    log = tmp_path / 'logs' / 'record.log'
    deadline = time.monotonic() + 20.0
    while 'recording to' not in log.read_text():
        assert time.monotonic() < deadline, log.read_text()
        time.sleep(0.05)  # polling a log file: nothing to block on
    bringup.stop()
    assert calls == ['disable']
    assert any('could not disable the motors: no backend serves /trident/enable' in line
               for line in lines)
    assert not psutil.pid_exists(pid) or psutil.Process(pid).status() == psutil.STATUS_ZOMBIE
    assert (tmp_path / 'bag' / 'metadata.yaml').is_file()  # the recorder closed its bag
    assert bringup.running == []


@pytest.mark.integration  # runs the installed executable as a process
def test_missing_executable_is_named_and_nothing_is_left(tmp_path):
    ok = NodeSpec('trident_bringup', 'record', 'trident_recorder',
                  arguments=('-o', str(tmp_path / 'bag')))
    bad = NodeSpec('trident_bringup', 'no_such_tool', 'x')
    bringup = Bringup([ok, bad], report=lambda _: None)
    with pytest.raises(LaunchError, match='trident_bringup has no executable no_such_tool'):
        bringup.start()
    assert bringup.running == []


def test_set_motors_names_the_missing_service(ros_domain):
    with pytest.raises(MotorCommandError, match='no backend serves /trident/enable'):
        set_motors(True, timeout=0.3)
