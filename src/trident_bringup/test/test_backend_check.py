"""The host lock of the one-backend check (docs/contract.md#one-backend-per-namespace)."""
from __future__ import annotations

import os
import subprocess
import sys

import pytest

from trident_bringup.backend_check import BackendBusy, HostClaim, lock_path


@pytest.fixture
def domain(monkeypatch: pytest.MonkeyPatch) -> int:
    """A domain id no real bringup uses (the lock files are host-wide)."""
    value = 200 + os.getpid() % 1000  # beyond DDS's 0..232 port range: never a live domain
    monkeypatch.setenv('ROS_DOMAIN_ID', str(value))
    return value


def test_a_second_claim_of_the_namespace_is_refused_naming_service_domain_and_holder(domain):
    ns = f'/lock_test_{os.getpid()}'
    with HostClaim(ns):
        with pytest.raises(BackendBusy) as err:
            HostClaim(ns).acquire()
        text = str(err.value)
        assert f'{ns}/trident/enable' in text and f'ROS_DOMAIN_ID={domain}' in text
        assert f'(pid {os.getpid()})' in text
        with HostClaim(ns + '_other'):  # another namespace is another robot
            pass
    with HostClaim(ns):  # released
        pass


def test_the_lock_is_keyed_by_domain_and_namespace():
    assert lock_path('/r1', 3) != lock_path('/r1', 4) != lock_path('/r2', 3)
    assert lock_path('', 3) == lock_path('/', 3) != lock_path('/root', 3)
    assert lock_path('/a/b', 3) != lock_path('/a_b', 3)


@pytest.mark.integration
def test_a_killed_holder_leaves_the_namespace_free(domain):
    ns = f'/lock_kill_{os.getpid()}'
    code = ('import sys, time; from trident_bringup.backend_check import HostClaim; '
            f'HostClaim({ns!r}).acquire(); print("held", flush=True); time.sleep(60)')
    holder = subprocess.Popen([sys.executable, '-c', code], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == 'held'
        with pytest.raises(BackendBusy, match=f'pid {holder.pid}'):
            HostClaim(ns).acquire()
    finally:
        holder.kill()
        holder.wait()
    with HostClaim(ns):  # the kernel dropped the lock with the process
        pass
