"""rclpy start-up for backends that must still publish "motors disabled" on their way out."""
from __future__ import annotations

import signal

import rclpy
from rclpy.signals import SignalHandlerOptions


def _raise_interrupt(_signum: int, _frame: object) -> None:
    raise KeyboardInterrupt


def init_keeping_context(args: list[str] | None = None) -> None:
    """Init rclpy without its signal handlers; SIGINT and SIGTERM raise KeyboardInterrupt.

    rclpy's own handler shuts the context down at once, so a callback in flight or the node's
    ``destroy_node`` can fail to publish (and the process exits 1). With Python handlers the
    context stays valid until ``main`` destroys the node and calls ``rclpy.try_shutdown()``.
    """
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    signal.signal(signal.SIGINT, _raise_interrupt)
    signal.signal(signal.SIGTERM, _raise_interrupt)
