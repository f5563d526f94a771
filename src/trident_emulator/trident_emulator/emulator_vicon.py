"""The emulator's stand-in for the Vicon bridge: the plant's head markers on ROS.

On the robot a Vicon bridge publishes ``MarkerSet`` on ``trident/mocap/markers``. Behind the
emulator nothing but the emulator sees the plant, so ``teensy_emulator --mocap`` publishes its
head markers at 100 Hz, stamped with the system clock like the driver's telemetry. The names are
relative: with ``--namespace r1`` the node is ``/r1/teensy_emulator_vicon`` and the markers go
on ``/r1/trident/mocap/markers``, where that robot's ``mocap_node`` reads them. They stay in the
shared ``world`` frame, as the sim's and a real Vicon's do (docs/frames.md). Only this module of
the emulator imports rclpy.
"""
from __future__ import annotations

import time

import rclpy
from rclpy.signals import SignalHandlerOptions

from trident_common import names
from trident_common_ros import qos
from trident_common_ros.convert import stamp_from_seconds
from trident_msgs.msg import MarkerSet
from trident_sim.marker_msg import MarkerSetBuilder
from trident_sim.markers import MARKER_RATE, MarkerConfig, MarkerSource
from trident_sim.plant import HybridPlant

NODE_NAME = 'teensy_emulator_vicon'


class ViconStandIn:
    """Captures the plant's head markers every 10 ms of emulator time and publishes them."""

    def __init__(self, config: MarkerConfig = MarkerConfig(), tick: float = 1e-3,
                 namespace: str = '/') -> None:
        # The emulator keeps its own SIGINT/SIGTERM handling (it must close the pty link).
        self._context = rclpy.Context()
        rclpy.init(args=[], context=self._context,
                   signal_handler_options=SignalHandlerOptions.NO)
        self._node = rclpy.create_node(NODE_NAME, context=self._context,
                                       namespace=names.check_namespace(namespace))
        self._pub = self._node.create_publisher(MarkerSet, names.MOCAP_MARKERS, qos.TELEMETRY)
        self._source = MarkerSource(config)
        self._builder = MarkerSetBuilder()
        self._ticks_per_frame = round(1.0 / (MARKER_RATE * tick))
        self._ticks = 0
        self._wall_offset = time.time() - time.monotonic()  # [s] monotonic -> system clock

    @property
    def topic(self) -> str:
        """The absolute marker topic (in the node's namespace)."""
        return self._pub.topic_name

    def on_tick(self, plant: HybridPlant, due: float) -> None:
        """Call once per firmware tick; ``due`` is the tick's time on ``time.monotonic()``."""
        self._ticks += 1
        if self._ticks % self._ticks_per_frame:
            return
        t = due + self._wall_offset
        self._source.capture(t, plant.head_point(), plant.theta1())
        for frame in self._source.due(t):
            self._pub.publish(self._builder.build(frame, stamp_from_seconds(frame.t)))

    def close(self) -> None:
        """Destroy the node and shut its context down."""
        self._node.destroy_node()
        self._context.try_shutdown()
