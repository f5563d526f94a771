"""The ``main`` of this package's nodes: refuse bad configuration at start-up, spin, shut down."""
from __future__ import annotations

from collections.abc import Callable

from rclpy.experimental import EventsExecutor
from rclpy.node import Node

from trident_common_ros.parameters import ParameterError
from trident_common_ros.shutdown import spin_node


def run(factory: Callable[[], Node], refused: tuple[type[Exception], ...],
        args: list[str] | None = None) -> int:
    """Spin the node with the project's one shutdown pattern; a ``refused`` error exits 2.

    A ``refused`` error from the constructor (a bad robot file, frame prefix) is printed as one
    line naming the problem, as a wrong-typed parameter is. These nodes have only plain
    callbacks (subscriptions, a timer, the parameter services), so they spin on the events
    executor: SingleThreadedExecutor spent three quarters of their CPU rebuilding its wait set
    (py-spy, the sim bringup at real_time_factor 2), which on a loaded laptop starved the rest.
    """
    def make() -> Node:
        try:
            return factory()
        except refused as exc:
            raise ParameterError(f'refusing to start: {exc}') from None
    return spin_node(make, args, executor=EventsExecutor)
