"""The ``main`` of this package's nodes: refuse bad configuration at start-up, spin, shut down."""
from __future__ import annotations

from collections.abc import Callable

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

REFUSED_EXIT = 2  # exit code of a node that refused its configuration


def run(factory: Callable[[], Node], name: str, refused: tuple[type[Exception], ...],
        args: list[str] | None = None) -> None:
    """Create the node (a ``refused`` error is logged, exit 2) and spin it until Ctrl-C."""
    rclpy.init(args=args)
    try:
        node = factory()
    except refused as exc:
        rclpy.logging.get_logger(name).fatal(f'refusing to start: {exc}')
        rclpy.try_shutdown()
        raise SystemExit(REFUSED_EXIT) from None
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
