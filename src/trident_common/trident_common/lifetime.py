"""A process that stops with its parent (Linux), so no stopped launch leaves it running.

Upstream ``ros2 launch`` leaves its children running when it is itself stopped by SIGTERM or
SIGKILL, and ``ros2 run`` does not pass SIGTERM on. A node that asks the kernel for a signal on
its parent's death shuts down the normal way (motors disabled) instead of lingering.
"""
from __future__ import annotations

import ctypes
import os
import signal
import sys

PR_SET_PDEATHSIG = 1  # <linux/prctl.h>


def stop_with_parent(sig: int = signal.SIGTERM) -> bool:
    """Have ``sig`` delivered to this process when its parent exits; False where unsupported.

    Install the handler for ``sig`` first: a parent that is already gone gets ``sig`` at once.
    """
    if not sys.platform.startswith('linux'):
        return False
    parent = os.getppid()
    if ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, int(sig)) != 0:
        return False
    if os.getppid() != parent:  # the parent died before the request took effect
        os.kill(os.getpid(), sig)
    return True
