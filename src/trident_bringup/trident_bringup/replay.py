"""``replay``: republish a rosbag2 bag (MCAP or sqlite3) with its original timing."""
from __future__ import annotations

import argparse
import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException

from trident_bringup.playback import BagSource, PlaybackError
from trident_bringup.replay_node import ReplayNode
from trident_common import names
from trident_common_ros.shutdown import init_keeping_context

LINGER = 0.5  # [s] after the last message, so reliable subscribers get it before we leave


def build_parser() -> argparse.ArgumentParser:
    """Return the command-line parser of ``replay``."""
    parser = argparse.ArgumentParser(
        prog='replay', description='Republish a rosbag2 bag (MCAP or sqlite3) with its original '
        'timing scaled by --rate, optionally publishing /clock.')
    parser.add_argument('bag', help='bag folder (the one holding metadata.yaml)')
    parser.add_argument('-r', '--rate', type=float, default=1.0,
                        help='playback speed factor (2 = twice as fast)')
    parser.add_argument('--topics', nargs='+', default=(), metavar='TOPIC',
                        help='replay only these topics')
    parser.add_argument('-l', '--loop', action='store_true', help='start again at the end')
    parser.add_argument('--clock', action='store_true',
                        help='publish /clock with the bag time (for use_sim_time nodes)')
    parser.add_argument('--delay', type=float, default=0.5, metavar='S',
                        help='wait this long before the first message (subscribers match)')
    parser.add_argument('--wait-for', nargs='+', default=(), metavar='TOPIC',
                        help='start only once these topics have a subscriber')
    return parser


def main(args: list[str] | None = None) -> int:
    """Replay until the bag ends (or forever with --loop, until Ctrl-C / SIGTERM)."""
    argv = rclpy.utilities.remove_ros_args(sys.argv if args is None else ['replay', *args])
    options = build_parser().parse_args(argv[1:])
    # a bag holds absolute names; a relative one (joint_states) means the root namespace's
    options.topics = [names.absolute(n) for n in options.topics]
    options.wait_for = [names.absolute(n) for n in options.wait_for]
    if not options.rate > 0.0:
        print(f'replay: --rate {options.rate} must be > 0', file=sys.stderr)
        return 2
    try:
        source = BagSource(options.bag, options.topics)
    except PlaybackError as exc:
        print(f'replay: {exc}', file=sys.stderr)
        return 1
    print(f'replaying {options.bag}: ' + ', '.join(f'{t.name} ({t.count})' for t in source.topics),
          flush=True)
    init_keeping_context(args)
    node = ReplayNode(source, rate=options.rate, loop=options.loop, clock=options.clock,
                      start_delay=options.delay, wait_for=options.wait_for)
    try:
        while not node.done.is_set():
            rclpy.spin_once(node, timeout_sec=0.1)
        end = time.monotonic() + LINGER
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.05)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.stop()
        print(f'replayed {node.published} messages', flush=True)
        node.destroy_node()
        rclpy.try_shutdown()
        source.close()
    return 0
