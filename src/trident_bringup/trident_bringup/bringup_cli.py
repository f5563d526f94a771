"""``bringup --backend sim|robot|emulator [--record]``: the launch file's node set, no ros2 launch.

Refuses to start when another backend serves ``trident/enable`` in the namespace on the domain
(:mod:`trident_bringup.backend_check`). Starts the processes of
:func:`trident_bringup.description.describe`, brings the managed driver up (lifecycle configure,
activate) and runs until Ctrl-C or SIGTERM; then disables the motors (``trident/enable`` false),
takes the driver down (deactivate, cleanup: motors off, port closed), stops the nodes and the
recorder last, and leaves nothing running.
"""
from __future__ import annotations

import argparse
import pathlib
import signal
import sys
import time

from trident_bringup.backend_check import BackendBusy, HostClaim, PeerCheck
from trident_bringup.description import (
    LAUNCH_ARGUMENTS,
    BringupOptions,
    DescriptionError,
    describe,
    published_topics,
)
from trident_bringup.launcher import Bringup, LaunchError
from trident_bringup.lifecycle import LifecycleError, change_state, managed
from trident_bringup.motors import MotorCommandError, set_motors
from trident_bringup.readiness import wait_for_subscriber

RECORDER_WAIT = 30.0  # [s] for the recorder to subscribe to every bringup topic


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


# What acts on the robot, serves its services or feeds its controller: started only once the
# probe found no other backend (a second gait_node would take the other robot's steer goals, a
# second emulator or mocap_node feed its gait_node markers or head poses). The others (recorder,
# state_publisher, visualizer) at most mirror the robot's own topics while the probe listens.
ACTING_PACKAGES = frozenset({'trident_sim', 'trident_driver', 'trident_emulator',
                             'trident_mocap', 'trident_gait'})


def start_checked(bringup: Bringup, namespace: str = '/') -> None:
    """Start ``bringup`` once a probe has found no other backend in ``namespace``.

    The passive nodes start at once; the backend, the emulator and gait_node once the probe has
    listened its discovery window without seeing a server of ``trident/enable`` (so any server
    it saw was another's); then returns when our backend's server is the only one
    (docs/contract.md#one-backend-per-namespace). Until then nothing calls a service of the
    namespace: an enable or a lifecycle transition would reach the other robot too.

    :raises BackendBusy: another backend serves it; our processes are then stopped WITHOUT the
        disable call and the lifecycle take-down, which would reach the other robot as well.
    :raises LaunchError: as :meth:`Bringup.start`.
    """
    acting = [s for s in bringup.specs if s.package in ACTING_PACKAGES]
    peers = PeerCheck(namespace)  # first: its window starts before any process
    try:
        bringup.start([s for s in bringup.specs if s not in acting])
        busy = peers.quiet()
        if busy is None:
            bringup.start(acting)
            busy = peers.verdict()
    finally:
        peers.close()
    if busy is not None:
        bringup.disable_motors = None
        bringup.stop()
        raise BackendBusy(busy)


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
    bringup = Bringup(specs, log_dir=args_ns.log_dir,
                      disable_motors=lambda: take_down(lifecycle_nodes, ns),
                      report=lambda text: print(text, flush=True))
    try:
        start_checked(bringup, ns)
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
    if args_ns.record:
        missing = wait_for_subscriber('trident_recorder', published_topics(options),
                                      RECORDER_WAIT)
        print('bringup: recording every topic' if not missing else
              f'bringup: warning: the recorder is not yet on {", ".join(missing)}', flush=True)
    print('bringup: running; Ctrl-C to stop', flush=True)
    reported: set[int] = set()
    while not stop:
        time.sleep(0.2)
        for run in bringup.exited():
            if run.process.pid not in reported:
                reported.add(run.process.pid)
                print(f'bringup: {run.label} exited ({run.process.returncode}); see '
                      f'{run.log or "its output above"}', file=sys.stderr, flush=True)
    print('bringup: shutting down', flush=True)
    bringup.stop()
    claim.release()
    return 0
