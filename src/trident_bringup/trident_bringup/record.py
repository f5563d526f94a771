"""``record``: record Trident topics into a rosbag2 bag (MCAP), or recover a killed recording."""
from __future__ import annotations

import argparse
import sys

import rclpy
from rclpy.executors import ExternalShutdownException

from trident_bringup.bagwriter import SplitPolicy
from trident_bringup.recorder_node import RecorderNode
from trident_bringup.recording import RecordError, RecordSession, TopicFilter, default_bag_name
from trident_bringup.recover import RecoverError, recover_bag
from trident_common_ros.shutdown import init_keeping_context


def build_parser() -> argparse.ArgumentParser:
    """Return the command-line parser of ``record``."""
    parser = argparse.ArgumentParser(
        prog='record', description='Record /trident/*, /joint_states and /diagnostics (default), '
        'every topic (--all) or the given topics into a rosbag2 bag (MCAP, metadata v9).')
    parser.add_argument('topics', nargs='*', metavar='TOPIC',
                        help='topics to record (shell-style globs allowed, e.g. "/trident/*")')
    parser.add_argument('-o', '--output', metavar='DIR',
                        help='bag folder to create (default: rosbag2_<date>-<time>)')
    parser.add_argument('-a', '--all', action='store_true', help='record every (non-hidden) topic')
    parser.add_argument('-b', '--max-bag-size', type=int, default=0, metavar='BYTES',
                        help='start a new file when the current one reaches this size')
    parser.add_argument('-d', '--max-bag-duration', type=float, default=0.0, metavar='S',
                        help='start a new file after this many seconds of messages')
    parser.add_argument('--recover', metavar='DIR',
                        help='rewrite the bag in DIR after a crash (kill -9, power loss): keeps '
                        'every complete chunk, rewrites the files and metadata.yaml, then exits')
    return parser


def _report_written(count: int) -> None:
    # Printed when the stream pauses, so a user (or a test) sees that everything sent so far
    # is on disk; a steady stream prints nothing.
    print(f'written {count} messages', flush=True)


def main(args: list[str] | None = None) -> int:
    """Run the recorder until Ctrl-C / SIGTERM, then close the bag."""
    argv = rclpy.utilities.remove_ros_args(sys.argv if args is None else ['record', *args])
    options = build_parser().parse_args(argv[1:])
    if options.recover:
        try:
            report = recover_bag(options.recover)
        except RecoverError as exc:
            print(f'record --recover: {exc}', file=sys.stderr)
            return 1
        print(f'recovered {report.messages} messages into {options.recover} '
              f'({len(report.files)} file(s); truncated: {", ".join(report.truncated) or "none"})')
        return 0
    if options.all and options.topics:
        print('record: give either --all or TOPIC names, not both', file=sys.stderr)
        return 2
    try:
        session = RecordSession(options.output or default_bag_name(),
                                SplitPolicy(options.max_bag_size, options.max_bag_duration),
                                on_idle=_report_written)
    except RecordError as exc:
        print(f'record: {exc}', file=sys.stderr)
        return 1
    print(f'recording to {session.path}', flush=True)
    try:
        init_keeping_context(args)
        node = RecorderNode(session, TopicFilter(tuple(options.topics), options.all))
    except KeyboardInterrupt:  # Ctrl-C while starting: still close the bag properly
        node = None
    if node is not None:
        try:
            rclpy.spin(node)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        finally:
            node.destroy_node()
            rclpy.try_shutdown()
    try:
        session.close()
    except RecordError as exc:
        print(f'record: {exc}; recover with: record --recover {session.path}', file=sys.stderr)
        return 1
    print(f'bag closed: {session.path} ({session.written} messages)', flush=True)
    return 0
