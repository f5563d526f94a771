"""The robot description a node serves: URDF text and its parsed tree (pure)."""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from trident_common.robot import RobotFileError, load_robot
from trident_description.urdf import UrdfError, UrdfModel, parse_urdf, robot_urdf


class DescriptionError(ValueError):
    """The robot file, an overlay or a given URDF is unusable; the message says which field."""


@dataclass(frozen=True)
class Description:
    """A URDF and its kinematic tree."""

    urdf: str
    model: UrdfModel
    source: str  # where the text came from, for the log


def load_description(urdf: str = '', overlays: Sequence[str] = ()) -> Description:
    """Return the given URDF text checked, else the URDF generated from the robot file.

    :param urdf: a URDF (robot_state_publisher's ``robot_description`` parameter); empty
        generates it from ``robot.yaml`` with ``overlays`` applied.
    :raises DescriptionError: for a robot-file field or URDF element a model cannot use.
    """
    if urdf.strip():
        text, source = urdf, 'the robot_description parameter'
    else:
        try:
            robot = load_robot(list(overlays))
        except RobotFileError as exc:
            raise DescriptionError(str(exc)) from None
        text, source = robot_urdf(robot), ', '.join(robot.files)
    try:
        return Description(text, parse_urdf(text), source)
    except UrdfError as exc:
        raise DescriptionError(f'{exc} ({source})') from None
