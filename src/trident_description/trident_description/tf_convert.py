"""Core transforms <-> ``geometry_msgs/TransformStamped`` and ``tf2_msgs/TFMessage``."""
from __future__ import annotations

from collections.abc import Sequence
import re

from builtin_interfaces.msg import Time
from geometry_msgs.msg import TransformStamped
from tf2_msgs.msg import TFMessage

from trident_description.frames import FrameTransform

# tf2 frame ids: no leading '/', segments of letters, digits and '_' (REP 105 style).
_PREFIX = re.compile(r'([A-Za-z_][A-Za-z0-9_]*/)*')


class FramePrefixError(ValueError):
    """A ``frame_prefix`` that would make invalid frame ids."""


def check_frame_prefix(prefix: str) -> str:
    """Return ``prefix`` if it is '' or ``name/`` segments (e.g. ``'r1/'``).

    :raises FramePrefixError: naming the rule it breaks.
    """
    if _PREFIX.fullmatch(prefix) is None:
        raise FramePrefixError(
            f'frame_prefix {prefix!r}: must be empty or segments of letters, digits and _ '
            "(not starting with a digit) each ending in '/', e.g. 'r1/'; tf2 frame ids take no "
            "leading '/'")
    return prefix


def fill(msg: TransformStamped, frame: FrameTransform, stamp: Time) -> TransformStamped:
    """Write ``frame`` and ``stamp`` into ``msg`` (reused: building messages costs)."""
    msg.header.stamp = stamp
    msg.header.frame_id = frame.parent
    msg.child_frame_id = frame.child
    t, r = msg.transform.translation, msg.transform.rotation
    t.x, t.y, t.z = frame.transform.translation
    r.x, r.y, r.z, r.w = frame.transform.rotation
    return msg


def tf_message(frames: Sequence[FrameTransform], stamp: Time) -> TFMessage:
    """Return a TFMessage of ``frames``, all at ``stamp``."""
    return TFMessage(transforms=[fill(TransformStamped(), f, stamp) for f in frames])
