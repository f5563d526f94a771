"""``ros2 run trident_gait steer --goal X Y``: send a Steer goal and follow it to the end.

Exit codes: 0 reached, 1 not reached (the reason is printed), 2 no gait node or no head pose,
3 timed out (the goal is canceled), 130 interrupted by Ctrl-C (the goal is canceled).
"""
from __future__ import annotations

import argparse
from collections.abc import Sequence
import math
import sys
import time

from rclpy.executors import ExternalShutdownException
from rclpy.utilities import remove_ros_args

from trident_common import names
from trident_gait.commander import CommanderError, TridentCommander, describe_result
from trident_gait.progress import Progress
from trident_gait.regimes import Regime
from trident_msgs.action import Steer

EXIT_REACHED, EXIT_FAILED, EXIT_UNAVAILABLE, EXIT_TIMEOUT, EXIT_INTERRUPTED = 0, 1, 2, 3, 130


def parse_args(argv: Sequence[str]) -> argparse.Namespace:
    """Parse the command line (ROS arguments already removed)."""
    parser = argparse.ArgumentParser(
        prog='steer', description='Steer the Trident head to a goal in the wall frame.')
    parser.add_argument('--goal', nargs=2, type=float, required=True, metavar=('X', 'Y'),
                        help='target head position [m], wall frame (x right, y up)')
    parser.add_argument('--relative', action='store_true',
                        help='the goal is relative to the current head position')
    parser.add_argument('--tolerance', type=float, default=0.0, metavar='M',
                        help='goal tolerance [m] (default: the node parameter)')
    parser.add_argument('--obstacle', nargs=4, type=float, action='append', default=[],
                        metavar=('X0', 'Y0', 'X1', 'Y1'),
                        help='axis-aligned obstacle corners [m], wall frame; repeatable')
    parser.add_argument('--max-pulses', type=int, default=0,
                        help='pulse budget (default: the node parameter)')
    parser.add_argument('--timeout', type=float, default=120.0, metavar='S',
                        help='give up and cancel after S seconds')
    parser.add_argument('--server-timeout', type=float, default=10.0, metavar='S',
                        help='wait this long for the gait node')
    args = parser.parse_args(list(argv))
    if not all(math.isfinite(v) for v in args.goal):
        parser.error(f'--goal {args.goal} must be finite numbers')
    if args.tolerance < 0.0 or not math.isfinite(args.tolerance):
        parser.error(f'--tolerance {args.tolerance} must be >= 0')
    for corners in args.obstacle:
        if corners[0] > corners[2] or corners[1] > corners[3]:
            parser.error(f'--obstacle {corners}: need X0 <= X1 and Y0 <= Y1')
    if args.max_pulses < 0:
        parser.error('--max-pulses must be >= 0')
    return args


def progress_line(fb: Steer.Feedback) -> str:
    """Return one line with every field of a feedback message (for logs)."""
    try:
        regime = Regime(fb.regime).label
    except ValueError:
        regime = str(fb.regime)
    rise = f'{fb.last_rise * 1000:+.1f} mm' if math.isfinite(fb.last_rise) else '-'
    line = (f'distance {fb.distance_remaining:.3f} m | {regime} | pulses {fb.pulses_sent} | '
            f'last rise {rise} | plan {fb.segment or "-"}')
    return f'{line} | {fb.status}' if fb.status else line


def terminal_progress(stream: object = None) -> Progress:
    """Return a :class:`Progress` printing to ``stream`` (stdout); live status on a terminal."""
    out = sys.stdout if stream is None else stream
    tty = out.isatty()

    def write(line: str) -> None:
        out.write(('\r\033[K' if tty else '') + line + '\n')
        out.flush()

    def live(line: str) -> None:
        out.write('\r\033[K' + line)
        out.flush()

    return Progress(write, live if tty else None, time.monotonic)


def run(commander: TridentCommander, args: argparse.Namespace) -> int:
    """Send the goal, print progress and the result; return the exit code."""
    progress = terminal_progress()
    try:
        if not commander.wait_until_ready(args.server_timeout):
            steer = commander.node.resolve_service_name(names.STEER)
            print(f'steer: no action server on {steer} (is gait_node running?)',
                  file=sys.stderr)
            return EXIT_UNAVAILABLE
        accepted = commander.steer_to(
            args.goal[0], args.goal[1], tolerance=args.tolerance,
            obstacles=[tuple(o) for o in args.obstacle], max_pulses=args.max_pulses,
            relative=args.relative, timeout=args.server_timeout,
            on_feedback=progress.feedback)
    except CommanderError as err:
        print(f'steer: {err}', file=sys.stderr)
        return EXIT_UNAVAILABLE
    if not accepted:
        print('steer: goal rejected by the gait node', file=sys.stderr)
        return EXIT_FAILED
    target = commander.goal.target
    print(f'steer: goal ({target.x:.3f}, {target.y:.3f}) m, wall frame', flush=True)
    try:
        deadline = time.monotonic() + args.timeout
        while not commander.is_done(0.25) and time.monotonic() < deadline:
            progress.tick()  # a stall's time grows between feedback messages
        progress.close()
        result = commander.result()
        if result is None:
            print(f'steer: timed out after {args.timeout:.1f} s; canceling', file=sys.stderr)
            canceled = commander.cancel()
            if canceled is not None:
                print(f'steer: canceled: {canceled.message}', file=sys.stderr)
            return EXIT_TIMEOUT
    except KeyboardInterrupt:
        print('steer: interrupted; canceling the goal', file=sys.stderr)
        canceled = commander.cancel()
        if canceled is not None:
            print(f'steer: canceled: {canceled.message}', file=sys.stderr)
        return EXIT_INTERRUPTED
    print(f'steer: {describe_result(result)}', flush=True)
    return EXIT_REACHED if result.reached else EXIT_FAILED


def main(args: list[str] | None = None) -> int:
    """Entry point; ``--ros-args ...`` is passed through to rclpy."""
    argv = sys.argv if args is None else args
    options = parse_args(remove_ros_args(argv)[1:])
    # The commander's context has no rclpy SIGINT handler: it survives Ctrl-C, so the goal can
    # be canceled.
    commander = TridentCommander('steer_cli', args=argv)
    code = EXIT_INTERRUPTED
    try:
        code = run(commander, options)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        commander.destroy()
    return code


if __name__ == '__main__':
    sys.exit(main())
