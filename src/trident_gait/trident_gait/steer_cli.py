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

from geometry_msgs.msg import Point, PoseStamped
import rclpy
from rclpy.action import ActionClient
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import remove_ros_args

from trident_common import names, qos
from trident_gait.regimes import Regime
from trident_msgs.action import Steer
from trident_msgs.msg import Obstacle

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


def make_goal(args: argparse.Namespace, origin: tuple[float, float] = (0.0, 0.0)) -> Steer.Goal:
    """Build the action goal; ``origin`` is added for ``--relative``."""
    x, y = args.goal[0] + origin[0], args.goal[1] + origin[1]
    return Steer.Goal(target=Point(x=x, y=y, z=0.0), tolerance=args.tolerance,
                      max_pulses=args.max_pulses,
                      obstacles=[Obstacle(x_min=o[0], y_min=o[1], x_max=o[2], y_max=o[3])
                                 for o in args.obstacle])


def progress_line(fb: Steer.Feedback) -> str:
    """Return one line of live progress."""
    try:
        regime = Regime(fb.regime).label
    except ValueError:
        regime = str(fb.regime)
    rise = f'{fb.last_rise * 1000:+.1f} mm' if math.isfinite(fb.last_rise) else '-'
    return (f'distance {fb.distance_remaining:.3f} m | {regime} | pulses {fb.pulses_sent} | '
            f'last rise {rise} | plan {fb.segment or "-"}')


class SteerClient:
    """Sends one goal and follows it, on its own node and executor."""

    def __init__(self, node: Node) -> None:
        self.node = node
        self.executor = SingleThreadedExecutor(context=node.context)
        self.executor.add_node(node)
        self.client = ActionClient(node, Steer, names.STEER)
        self.pose: PoseStamped | None = None
        node.create_subscription(PoseStamped, names.HEAD_POSE, self._on_pose, qos.TELEMETRY)

    def _on_pose(self, msg: PoseStamped) -> None:
        self.pose = msg

    def spin_until(self, done: object, timeout: float) -> bool:
        """Spin until ``done()`` or ``timeout`` seconds; return ``done()``."""
        end = time.monotonic() + timeout
        while not done() and time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.05)
        return bool(done())

    def run(self, args: argparse.Namespace) -> int:
        """Send the goal and print progress; return the exit code."""
        if not self.spin_until(self.client.server_is_ready, args.server_timeout):
            steer = self.node.resolve_service_name(names.STEER)
            print(f'steer: no action server on {steer} (is gait_node running?)',
                  file=sys.stderr)
            return EXIT_UNAVAILABLE
        origin = (0.0, 0.0)
        if args.relative:
            if not self.spin_until(lambda: self.pose is not None, 5.0):
                topic = self.node.resolve_topic_name(names.HEAD_POSE)
                print(f'steer: --relative needs a head pose on {topic}; none received',
                      file=sys.stderr)
                return EXIT_UNAVAILABLE
            origin = (self.pose.pose.position.x, self.pose.pose.position.y)
        goal = make_goal(args, origin)
        print(f'steer: goal ({goal.target.x:.3f}, {goal.target.y:.3f}) m, wall frame', flush=True)
        sent = self.client.send_goal_async(
            goal, feedback_callback=lambda m: print(progress_line(m.feedback), flush=True))
        handle = None
        try:
            if not self.spin_until(sent.done, args.server_timeout):
                print('steer: the gait node did not answer the goal', file=sys.stderr)
                return EXIT_UNAVAILABLE
            handle = sent.result()
            if not handle.accepted:
                print('steer: goal rejected by the gait node', file=sys.stderr)
                return EXIT_FAILED
            result = handle.get_result_async()
            if not self.spin_until(result.done, args.timeout):
                print(f'steer: timed out after {args.timeout:.1f} s; canceling', file=sys.stderr)
                self.cancel(handle)
                return EXIT_TIMEOUT
        except KeyboardInterrupt:
            print('steer: interrupted; canceling the goal', file=sys.stderr)
            if handle is not None:
                self.cancel(handle)
            return EXIT_INTERRUPTED
        res = result.result().result
        status = 'reached' if res.reached else 'NOT reached'
        print(f'steer: {status}: {res.message} (final ({res.final_position.x:.3f}, '
              f'{res.final_position.y:.3f}) m, error {res.error:.3f} m, {res.pulses} pulses, '
              f'{res.elapsed:.1f} s)', flush=True)
        return EXIT_REACHED if res.reached else EXIT_FAILED

    def cancel(self, handle: object) -> None:
        """Cancel the goal and wait (briefly) for the node to confirm and finish."""
        future = handle.cancel_goal_async()
        self.spin_until(future.done, 5.0)
        result = handle.get_result_async()
        if self.spin_until(result.done, 10.0):
            print(f'steer: canceled: {result.result().result.message}', file=sys.stderr)


def main(args: list[str] | None = None) -> int:
    """Entry point; ``--ros-args ...`` is passed through to rclpy."""
    argv = sys.argv if args is None else args
    options = parse_args(remove_ros_args(argv)[1:])
    # Without rclpy's SIGINT handler the context survives Ctrl-C, so the goal can be canceled.
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('steer_cli')
    code = EXIT_INTERRUPTED
    try:
        code = SteerClient(node).run(options)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == '__main__':
    sys.exit(main())
