"""``MarkerSet`` messages from simulated Vicon frames, shared by sim_node and the emulator."""
from __future__ import annotations

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point

from trident_common import names
from trident_msgs.msg import MarkerSet
from trident_sim.markers import MarkerFrame


class MarkerSetBuilder:
    """Fills one reused message: building rclpy messages costs more than publishing them."""

    def __init__(self) -> None:
        self.msg = MarkerSet(names=list(names.HEAD_MARKERS),
                             positions=[Point() for _ in names.HEAD_MARKERS])
        self.msg.header.frame_id = names.FRAME_WORLD

    def build(self, frame: MarkerFrame, stamp: Time) -> MarkerSet:
        """Return the message for ``frame`` stamped ``stamp`` (valid until the next call)."""
        msg = self.msg
        msg.frame_number = frame.frame_number & 0xFFFFFFFF
        for point, (x, y, z) in zip(msg.positions, frame.positions, strict=True):
            point.x, point.y, point.z = x, y, z
        msg.occluded = frame.occluded
        msg.header.stamp = stamp
        return msg
