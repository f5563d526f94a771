"""``bringup --backend sim|robot|emulator [--record]``: the launch file's node set, no ros2 launch.

Starts the processes of :func:`trident_bringup.description.describe` at once, beside a check
that no other backend serves ``trident/enable`` in the namespace on the domain
(:mod:`trident_bringup.backend_check`; refused: exit 1). Once it has settled, brings the managed
driver up (lifecycle configure, activate) and runs until Ctrl-C or SIGTERM, still watching for
another backend (an older one makes ours yield); then disables the motors (``trident/enable``
false), takes the driver down (deactivate, cleanup: motors off, port closed), stops the nodes
and the recorder last, and leaves nothing running.
"""
from __future__ import annotations

import argparse
from collections.abc import Callable
import os
import pathlib
import signal
import sys

from trident_bringup.backend_check import BackendBusy, HostClaim, PeerCheck
from trident_bringup.description import (
    LAUNCH_ARGUMENTS,
    BringupOptions,
    DescriptionError,
    describe,
    is_backend,
    published_topics,
    with_backend_token,
)
from trident_bringup.launcher import Bringup, LaunchError, child_environment
from trident_bringup.lifecycle import LifecycleError, change_state, managed
from trident_bringup.motors import MotorCommandError, set_motors
from trident_bringup.readiness import wait_for_subscriber
from trident_common.claim import Action

RECORDER_WAIT = 30.0  # [s] for the recorder to subscribe to every bringup topic
# [s] between two looks at the namespace and the processes once running (and the longest a
# Ctrl-C waits to be seen): each look costs a graph query and an executor wake-up
WATCH_PERIOD = 0.5


def build_parser() -> argparse.ArgumentParser:
    """Return the parser: one ``--flag`` per launch argument, same defaults and help."""
    parser = argparse.ArgumentParser(prog='bringup', description=__doc__.split('\n\n')[0])
    for arg in LAUNCH_ARGUMENTS:
        flag = '--' + arg.name.replace('_', '-')
        if arg.name == 'record':
            parser.add_argument(flag, action='store_true', help=arg.description)
        else:
            parser.add_argument(flag, dest=arg.name, default=arg.default, help=arg.description)
    parser.add_argument('--log-dir', type=pathlib.Path, default=None,
                        help='write each process output to DIR/<executable>.log')
    return parser


def options_from_args(ns: argparse.Namespace) -> BringupOptions:
    """Return the description options from parsed flags."""
    values = {a.name: str(getattr(ns, a.name)) for a in LAUNCH_ARGUMENTS}
    values['record'] = 'true' if ns.record else 'false'
    return BringupOptions.from_strings(values)


def disable_motors(namespace: str = '/') -> str:
    """Disable the motors of the robot in ``namespace``; return what the backend answered."""
    return 'motors: ' + set_motors(False, timeout=5.0, namespace=namespace)


def take_down(nodes: list[str], namespace: str = '/') -> str:
    """Disable the motors, then deactivate and clean up the managed nodes."""
    try:
        text = [disable_motors(namespace)]
    except MotorCommandError as exc:  # deactivate disables them too
        text = [f'could not disable the motors: {exc}']
    for name in nodes:
        text.append('lifecycle: ' + change_state(name, ['deactivate', 'cleanup']))
    return '\n'.join(text)


# Started once the check has settled (start_checked).
COMMANDING_PACKAGES = frozenset({'trident_gait'})


def start_checked(bringup: Bringup, peers: PeerCheck) -> None:
    """Start the processes of ``bringup`` at once, gait_node once ``peers`` has settled.

    ``peers`` was created before (its discovery window runs from then, beside the processes'
    start-up), and ``bringup``'s backend claims under ``peers.token``
    (:func:`~trident_bringup.description.with_backend_token`). Until the check has settled
    nothing calls a service of the namespace: an enable or a lifecycle transition would reach
    another robot too (docs/contract.md#one-backend-per-namespace).

    :raises BackendBusy: another backend serves the namespace; our processes are then stopped
        WITHOUT the disable call and the lifecycle take-down, which would reach it as well.
    :raises LaunchError: as :meth:`Bringup.start`, or our backend exited or did not claim
        (stopped the same way).
    """
    take_down, bringup.disable_motors = bringup.disable_motors, None  # no call before settled
    backend = [s for s in bringup.specs if is_backend(s)]

    def gone() -> str | None:
        ended = [r for r in bringup.exited() if r.spec in backend]
        return f'{ended[0].label} exited ({ended[0].process.returncode})' if ended else None

    # gait_node alone waits for the check: it is what turns a request into robot commands,
    # so until then a steer goal meant for another robot in the namespace cannot reach ours
    # and come back to that robot as our pulses. The rest only mirrors the namespace's
    # topics meanwhile (the remaining hazard: docs/contract.md#one-backend-per-namespace).
    later = [s for s in bringup.specs if s.package in COMMANDING_PACKAGES]
    bringup.start([s for s in bringup.specs if s not in later])  # a LaunchError stops all
    try:
        peers.settle(gone)
    except (BackendBusy, LaunchError):
        bringup.stop()
        raise
    if later:
        bringup.start(later)
    bringup.disable_motors = take_down


def watch_peers(peers: PeerCheck, bringup: Bringup, report: Callable[[str], None]) -> None:
    """Report a backend that appeared in the namespace after the check; yield to an older one.

    :raises BackendBusy: an older claim appeared, so ours yields: our processes are stopped
        without the disable call and the lifecycle take-down. A newer one is only reported
        (it yields: docs/contract.md#one-backend-per-namespace).
    """
    for finding in peers.findings():
        if finding.action is Action.YIELD:
            bringup.disable_motors = None
            bringup.stop()
            raise BackendBusy(finding.text)
        report(f'warning: {finding.text}')


def main(args: list[str] | None = None) -> int:
    """Run the bringup until Ctrl-C / SIGTERM."""
    args_ns = build_parser().parse_args(sys.argv[1:] if args is None else args)
    try:
        options = options_from_args(args_ns)
        specs, lifecycle_nodes = managed(describe(options))
    except DescriptionError as exc:
        print(f'bringup: {exc}', file=sys.stderr)
        return 2
    ns = options.ros_namespace
    # our own checks and calls reach what the nodes reach, no more (LOCALHOST by default)
    environment = child_environment(options.access)
    os.environ.update(environment)
    claim = HostClaim(ns)  # held until this process ends (the kernel drops it on any exit)
    try:
        claim.acquire()
    except BackendBusy as exc:
        print(f'bringup: {exc}', file=sys.stderr)
        return 1
    # a plain flag: Event.set() in a handler deadlocks when the signal lands inside Event.wait()
    stop: list[int] = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, _frame: stop.append(signum))
    peers = PeerCheck(ns)  # first: its discovery window starts before any process
    bringup = Bringup(with_backend_token(specs, peers.token), log_dir=args_ns.log_dir,
                      disable_motors=lambda: take_down(lifecycle_nodes, ns),
                      report=lambda text: print(text, flush=True), environment=environment)
    try:
        return _run(bringup, peers, lifecycle_nodes, options, args_ns.record, stop)
    finally:
        peers.close()
        claim.release()


def _run(bringup: Bringup, peers: PeerCheck, lifecycle_nodes: list[str],
         options: BringupOptions, record: bool, stop: list[int]) -> int:
    try:
        start_checked(bringup, peers)
        for name in lifecycle_nodes:
            print('bringup: lifecycle: ' + change_state(name, ['configure', 'activate']),
                  flush=True)
    except BackendBusy as exc:  # start_checked stopped our processes, without a disable
        print(f'bringup: {exc}', file=sys.stderr)
        return 1
    except (LaunchError, LifecycleError) as exc:
        print(f'bringup: {exc}', file=sys.stderr)
        bringup.stop()
        return 1
    if record:
        missing = wait_for_subscriber('trident_recorder', published_topics(options),
                                      RECORDER_WAIT)
        print('bringup: recording every topic' if not missing else
              f'bringup: warning: the recorder is not yet on {", ".join(missing)}', flush=True)
    print('bringup: running; Ctrl-C to stop', flush=True)
    reported: set[int] = set()
    while not stop:
        peers.wait(WATCH_PERIOD)  # returns early on a claim
        try:
            watch_peers(peers, bringup, lambda text: print(f'bringup: {text}', file=sys.stderr,
                                                           flush=True))
        except BackendBusy as exc:  # ours yielded: stopped without a disable
            print(f'bringup: {exc}; stopped without disabling', file=sys.stderr, flush=True)
            return 1
        for run in bringup.exited():
            if run.process.pid not in reported:
                reported.add(run.process.pid)
                print(f'bringup: {run.label} exited ({run.process.returncode}); see '
                      f'{run.log or "its output above"}', file=sys.stderr, flush=True)
    print('bringup: shutting down', flush=True)
    bringup.stop()
    return 0
