"""``bringup --backend sim|robot|emulator [--record]``: the launch file's node set, no ros2 launch.

Starts the processes of :func:`trident_bringup.description.describe`, brings the managed driver
up (lifecycle configure, activate) and runs until Ctrl-C or SIGTERM; then disables the motors
(``/trident/enable`` false), takes the driver down (deactivate, cleanup: motors off, port
closed), stops the nodes and the recorder last, and leaves nothing running.
"""
from __future__ import annotations

import argparse
import pathlib
import signal
import sys
import threading

from trident_bringup.description import (
    LAUNCH_ARGUMENTS,
    BringupOptions,
    DescriptionError,
    describe,
    published_topics,
)
from trident_bringup.launcher import Bringup, LaunchError
from trident_bringup.lifecycle import LifecycleError, change_state, managed
from trident_bringup.motors import MotorCommandError, other_backend, set_motors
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


def disable_motors() -> str:
    """Disable the motors; return what the backend answered."""
    return 'motors: ' + set_motors(False, timeout=5.0)


def take_down(nodes: list[str]) -> str:
    """Disable the motors, then deactivate and clean up the managed nodes."""
    try:
        text = [disable_motors()]
    except MotorCommandError as exc:  # deactivate disables them too
        text = [f'could not disable the motors: {exc}']
    for name in nodes:
        text.append('lifecycle: ' + change_state(name, ['deactivate', 'cleanup']))
    return '\n'.join(text)


def main(args: list[str] | None = None) -> int:
    """Run the bringup until Ctrl-C / SIGTERM."""
    ns = build_parser().parse_args(sys.argv[1:] if args is None else args)
    try:
        options = options_from_args(ns)
        specs, lifecycle_nodes = managed(describe(options))
    except DescriptionError as exc:
        print(f'bringup: {exc}', file=sys.stderr)
        return 2
    if (busy := other_backend()) is not None:
        print(f'bringup: {busy}', file=sys.stderr)
        return 1
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    bringup = Bringup(specs, log_dir=ns.log_dir,
                      disable_motors=lambda: take_down(lifecycle_nodes),
                      report=lambda text: print(text, flush=True))
    try:
        bringup.start()
        for name in lifecycle_nodes:
            print('bringup: lifecycle: ' + change_state(name, ['configure', 'activate']),
                  flush=True)
    except (LaunchError, LifecycleError) as exc:
        print(f'bringup: {exc}', file=sys.stderr)
        bringup.stop()
        return 1
    if ns.record:
        missing = wait_for_subscriber('trident_recorder', published_topics(options),
                                      RECORDER_WAIT)
        print('bringup: recording every topic' if not missing else
              f'bringup: warning: the recorder is not yet on {", ".join(missing)}', flush=True)
    print('bringup: running; Ctrl-C to stop', flush=True)
    reported: set[int] = set()
    while not stop.wait(0.5):
        for run in bringup.exited():
            if run.process.pid not in reported:
                reported.add(run.process.pid)
                print(f'bringup: {run.label} exited ({run.process.returncode}); see '
                      f'{run.log or "its output above"}', file=sys.stderr, flush=True)
    print('bringup: shutting down', flush=True)
    bringup.stop()
    return 0
