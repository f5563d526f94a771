"""The one start-up and shutdown pattern of the Trident nodes (SIGINT and SIGTERM alike)."""
from __future__ import annotations

from collections.abc import Callable
import pathlib
import signal
import sys
import threading

import rclpy
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from trident_common.lifetime import stop_with_parent
from trident_common_ros.parameters import ParameterError


def _raise_interrupt(_signum: int, _frame: object) -> None:
    raise KeyboardInterrupt


def init_keeping_context(args: list[str] | None = None) -> None:
    """Init rclpy without its signal handlers; SIGINT and SIGTERM raise KeyboardInterrupt.

    rclpy's own handler shuts the context down at once, so a callback in flight or the node's
    ``destroy_node`` can fail to publish, and ``rclpy.spin`` can fail with "context is not
    valid" while it builds its next wait set (exit 1 with a traceback). With Python handlers the
    context stays valid until ``main`` destroys the node and calls ``rclpy.try_shutdown()``.
    The process also gets SIGTERM when its parent exits (a launch stopped by SIGTERM or
    SIGKILL), so it shuts down the same way instead of running on orphaned.
    """
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    signal.signal(signal.SIGINT, _raise_interrupt)
    signal.signal(signal.SIGTERM, _raise_interrupt)
    stop_with_parent(signal.SIGTERM)


SIGNAL_POLL = 0.1  # [s]


def spin_node(make_node: Callable[[], Node], args: list[str] | None = None,
              executor: Callable[[], Executor] = SingleThreadedExecutor,
              before_destroy: Callable[[Node, Executor], None] | None = None) -> int:
    """Build the node, spin it until SIGINT or SIGTERM, destroy it, shut rclpy down; return 0.

    The node is built inside the guarded block, so a signal during construction also ends
    without a traceback; ``destroy_node`` runs with the context still valid (see
    :func:`init_keeping_context`). A :class:`ParameterError` from the node's constructor is
    printed as one line and the return value is 2.

    :param executor: makes the executor (a node with only plain callbacks, such as mocap_node,
        is cheaper on ``rclpy.experimental.EventsExecutor``)
    :param before_destroy: called after the signal with the node and its executor, to finish
        what is in flight (gait_node ends its goals and delivers their results); it must be
        bounded in time
    """
    init_keeping_context(args)
    # From here a signal only asks to stop: raised inside a callback (or inside rclpy taking a
    # message) a KeyboardInterrupt can leave it half done, or come out as a RuntimeError.
    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda _signum, _frame: stop.set())
    node = None
    spinner = executor()
    try:
        node = make_node()
        spinner.add_node(node)
        # spin_once with a timeout, not spin(): the events executor's spin() stays in C++ and
        # would never return to look at the flag; this way a signal is seen within 0.1 s.
        while not stop.is_set() and rclpy.ok(context=node.context):
            spinner.spin_once(timeout_sec=SIGNAL_POLL)
        if before_destroy is not None:
            before_destroy(node, spinner)
    except ExternalShutdownException:
        pass
    except ParameterError as err:  # a bad start-up value: one line, no traceback
        print(f'{pathlib.Path(sys.argv[0]).name}: {err}', file=sys.stderr, flush=True)
        return 2
    finally:
        spinner.shutdown(timeout_sec=0.0)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
