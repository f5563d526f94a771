"""The ``main`` of this package's nodes: refuse bad configuration at start-up, spin, shut down."""
from __future__ import annotations

from collections.abc import Callable

from rclpy.node import Node

from trident_common_ros.parameters import ParameterError
from trident_common_ros.shutdown import spin_node


def run(factory: Callable[[], Node], refused: tuple[type[Exception], ...],
        args: list[str] | None = None) -> int:
    """Spin the node with the project's one shutdown pattern; a ``refused`` error exits 2.

    A ``refused`` error from the constructor (a bad robot file, frame prefix) is printed as one
    line naming the problem, as a wrong-typed parameter is.
    """
    def make() -> Node:
        try:
            return factory()
        except refused as exc:
            raise ParameterError(f'refusing to start: {exc}') from None
    return spin_node(make, args)
