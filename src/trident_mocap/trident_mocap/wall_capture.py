"""Record the live MarkerSet topic for the wall calibration (the thin rclpy layer under it)."""
from __future__ import annotations

import time

import numpy as np
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from trident_common_ros import qos
from trident_mocap.samples import MarkerSample, SampleError, marker_sample, stack_markers
from trident_msgs.msg import MarkerSet


class CaptureError(RuntimeError):
    """No usable marker frames arrived."""


class MarkerRecorder(Node):
    """Keep every MarkerSet frame that arrives (the wall markers stand still: a few seconds)."""

    def __init__(self, topic: str, **kwargs: object) -> None:
        super().__init__('calibrate_wall', **kwargs)
        self.samples: list[MarkerSample] = []
        self.rejected = 0
        self.topic = self.resolve_topic_name(topic)
        self.create_subscription(MarkerSet, topic, self._on_markers, qos.MEASUREMENT)

    def _on_markers(self, msg: MarkerSet) -> None:
        try:
            self.samples.append(marker_sample(msg))
        except SampleError as exc:
            self.rejected += 1
            self.get_logger().warning(f'MarkerSet rejected: {exc}', throttle_duration_sec=5.0)


def record_markers(topic: str, duration: float, timeout: float,
                   context: Context | None = None
                   ) -> tuple[list[str], np.ndarray]:
    """Return the labels and (N, M, 3) positions [m] of ``duration`` s of ``topic``.

    The time runs from the first frame received; frames are ordered by frame number.

    :raises CaptureError: if no frame arrives within ``timeout`` s.
    """
    own = context is None
    if own:
        context = Context()
        rclpy.init(context=context)
    node = MarkerRecorder(topic, context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        start = time.monotonic()
        first: float | None = None
        while context.ok():
            now = time.monotonic()
            if first is None and node.samples:
                first = now
            if first is None and now - start > timeout:
                raise CaptureError(f'no MarkerSet on {node.topic} in {timeout:g} s: is the '
                                   'Vicon bridge running, and on this ROS domain?')
            if first is not None and now - first >= duration:
                break
            executor.spin_once(timeout_sec=0.1)
    finally:
        executor.shutdown()
        node.destroy_node()
        if own:
            rclpy.try_shutdown(context=context)
    samples = sorted(node.samples, key=lambda s: s.frame)
    if not samples:
        raise CaptureError(f'no usable MarkerSet on {node.topic} ({node.rejected} rejected)')
    _, _, positions, labels = stack_markers(samples)
    return labels, positions
