"""Trident Climber's URDF, generated from the robot file, and a small URDF reader (pure).

:func:`robot_urdf` writes the description that ``robot_state_publisher`` (apt installs) and this
package's ``state_publisher`` both read: a massless root ``head`` at the head point P1 (x along
link 1, z out of the wall, docs/frames.md#head), the three links, the revolute ``joint1`` and
``joint2`` about z (limits, speed and torque from the robot file, as the firmware enforces), a
``tail`` frame at P4 and the Vicon marker frames ``head1..head4``. The root is massless because
KDL (robot_state_publisher) ignores a root link's inertia.

:func:`parse_urdf` reads a URDF back into plain dataclasses for the kinematics, refusing a
description a model cannot use (a missing or negative mass, a non-positive size) with a
:class:`UrdfError` that names the link or joint.
"""
from __future__ import annotations

from dataclasses import dataclass
import math
import xml.etree.ElementTree as ET

from trident_common import names
from trident_common.robot import Robot

ROBOT_NAME = 'trident'
LINKS = ('link1', 'link2', 'link3')
FRAME_HEAD = names.FRAME_BASE  # root: the head point P1, where the spines are
FRAME_TAIL = 'tail'  # P4, the distal end of link 3
MARKER_FRAMES = names.HEAD_MARKERS
# Display only (not in the model): the links are drawn as flat bars on the wall.
LINK_WIDTH = 0.03  # [m]
LINK_THICKNESS = 0.01  # [m]
MARKER_RADIUS = 0.007  # [m] a 14 mm Vicon marker ball
JOINT_TYPES = ('revolute', 'continuous', 'prismatic', 'fixed')


class UrdfError(ValueError):
    """A URDF the kinematics cannot use; the message names the link or joint."""


def _num(value: float) -> str:
    return repr(float(value))


def _vec(*values: float) -> str:
    return ' '.join(_num(v) for v in values)


def _origin(parent: ET.Element, xyz: tuple[float, float, float],
            rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> None:
    ET.SubElement(parent, 'origin', xyz=_vec(*xyz), rpy=_vec(*rpy))


def _fixed(root: ET.Element, name: str, parent: str, child: str,
           xyz: tuple[float, float, float]) -> None:
    joint = ET.SubElement(root, 'joint', name=name, type='fixed')
    _origin(joint, xyz)
    ET.SubElement(joint, 'parent', link=parent)
    ET.SubElement(joint, 'child', link=child)


def robot_urdf(robot: Robot) -> str:
    """Return the URDF text of ``robot`` (deterministic: same robot file, same text)."""
    link = robot.link
    L = link.length
    root = ET.Element('robot', name=ROBOT_NAME)
    root.append(ET.Comment(
        ' Generated from trident_description/config/robot.yaml by '
        '`python -m trident_description.generate`; do not edit (a test checks it). '))
    for name, rgba in (('link', (0.2, 0.4, 0.8, 1.0)), ('marker', (0.9, 0.9, 0.9, 1.0))):
        material = ET.SubElement(root, 'material', name=name)
        ET.SubElement(material, 'color', rgba=_vec(*rgba))
    ET.SubElement(root, 'link', name=FRAME_HEAD)
    # Planar model: only izz (about the joint axis, k_isf m L^2 / 12) enters the dynamics;
    # iyy = izz keeps the tensor physical (triangle inequality), ixx = 0 for a thin bar.
    inertia = link.inertia
    for name in LINKS:
        element = ET.SubElement(root, 'link', name=name)
        visual = ET.SubElement(element, 'visual')
        _origin(visual, (0.5 * L, 0.0, 0.5 * LINK_THICKNESS))
        geometry = ET.SubElement(visual, 'geometry')
        ET.SubElement(geometry, 'box', size=_vec(L, LINK_WIDTH, LINK_THICKNESS))
        ET.SubElement(visual, 'material', name='link')
        inertial = ET.SubElement(element, 'inertial')
        _origin(inertial, (link.com * L, 0.0, 0.0))
        ET.SubElement(inertial, 'mass', value=_num(link.mass))
        ET.SubElement(inertial, 'inertia', ixx=_num(0.0), ixy=_num(0.0), ixz=_num(0.0),
                      iyy=_num(inertia), iyz=_num(0.0), izz=_num(inertia))
    _fixed(root, f'{FRAME_HEAD}_{LINKS[0]}', FRAME_HEAD, LINKS[0], (0.0, 0.0, 0.0))
    preset = robot.preset()
    effort = preset.stall_torque * robot.supply_voltage / robot.spec_voltage  # [N*m]
    for name, parent, child in zip(names.JOINT_NAMES, LINKS[:-1], LINKS[1:], strict=True):
        joint = ET.SubElement(root, 'joint', name=name, type='revolute')
        _origin(joint, (L, 0.0, 0.0))
        ET.SubElement(joint, 'parent', link=parent)
        ET.SubElement(joint, 'child', link=child)
        ET.SubElement(joint, 'axis', xyz=_vec(0.0, 0.0, 1.0))
        ET.SubElement(joint, 'limit', lower=_num(-robot.joint_limit),
                      upper=_num(robot.joint_limit), effort=_num(effort),
                      velocity=_num(robot.max_joint_speed))
    ET.SubElement(root, 'link', name=FRAME_TAIL)
    _fixed(root, f'{LINKS[-1]}_{FRAME_TAIL}', LINKS[-1], FRAME_TAIL, (L, 0.0, 0.0))
    for name, offset in zip(MARKER_FRAMES, robot.markers.offsets(), strict=True):
        element = ET.SubElement(root, 'link', name=name)
        visual = ET.SubElement(element, 'visual')
        _origin(visual, (0.0, 0.0, 0.0))
        geometry = ET.SubElement(visual, 'geometry')
        ET.SubElement(geometry, 'sphere', radius=_num(MARKER_RADIUS))
        ET.SubElement(visual, 'material', name='marker')
        _fixed(root, f'{FRAME_HEAD}_{name}', FRAME_HEAD, name, offset)
    ET.indent(root)
    return '<?xml version="1.0"?>\n' + ET.tostring(root, encoding='unicode') + '\n'


@dataclass(frozen=True)
class UrdfLink:
    """A link: its mass (None without an inertial) [kg]."""

    name: str
    mass: float | None


@dataclass(frozen=True)
class UrdfJoint:
    """A joint: its origin in the parent link, axis and limits (SI units)."""

    name: str
    type: str
    parent: str
    child: str
    xyz: tuple[float, float, float]  # [m]
    rpy: tuple[float, float, float]  # [rad]
    axis: tuple[float, float, float]  # unit vector in the child frame
    lower: float  # [rad] or [m]; -inf when unlimited
    upper: float

    @property
    def movable(self) -> bool:
        """Whether ``/joint_states`` moves this joint."""
        return self.type != 'fixed'


@dataclass(frozen=True)
class UrdfModel:
    """The kinematic tree of a URDF."""

    name: str
    root: str
    links: dict[str, UrdfLink]
    joints: tuple[UrdfJoint, ...]  # parents before children

    @property
    def movable_joints(self) -> tuple[UrdfJoint, ...]:
        """The joints ``/joint_states`` drives."""
        return tuple(j for j in self.joints if j.movable)

    @property
    def fixed_joints(self) -> tuple[UrdfJoint, ...]:
        """The joints whose transform never changes (``/tf_static``)."""
        return tuple(j for j in self.joints if not j.movable)


def _floats(text: str | None, count: int, what: str, default: str) -> tuple[float, ...]:
    raw = (text if text is not None else default).split()
    try:
        values = tuple(float(v) for v in raw)
    except ValueError:
        raise UrdfError(f'{what} = {text!r}: expected {count} numbers') from None
    if len(values) != count or not all(map(math.isfinite, values)):
        raise UrdfError(f'{what} = {text!r}: expected {count} finite numbers')
    return values


def _mass(link: ET.Element, name: str) -> float | None:
    inertial = link.find('inertial')
    if inertial is None:
        return None
    mass = inertial.find('mass')
    if mass is None or mass.get('value') is None:
        raise UrdfError(f'link {name}: inertial without a mass value')
    (value,) = _floats(mass.get('value'), 1, f'link {name}: mass', '')
    if value < 0.0:
        raise UrdfError(f'link {name}: mass = {value} kg must be >= 0')
    return value


_SIZES = {'box': ('size', 3), 'cylinder': ('radius', 1), 'sphere': ('radius', 1)}


def _check_geometry(link: ET.Element, name: str) -> None:
    for shape in link.iterfind('*/geometry/*'):
        if shape.tag == 'cylinder':
            (length,) = _floats(shape.get('length'), 1, f'link {name}: cylinder length', '')
            if length <= 0.0:
                raise UrdfError(f'link {name}: cylinder length = {length} m must be > 0')
        if shape.tag not in _SIZES:
            continue
        attr, count = _SIZES[shape.tag]
        values = _floats(shape.get(attr), count, f'link {name}: {shape.tag} {attr}', '')
        if min(values) <= 0.0:
            raise UrdfError(f'link {name}: {shape.tag} {attr} = {shape.get(attr)} m must be > 0')


def _joint(element: ET.Element, links: dict[str, UrdfLink]) -> UrdfJoint:
    name = element.get('name') or '?'
    kind = element.get('type', '')
    if kind not in JOINT_TYPES:
        raise UrdfError(f'joint {name}: type {kind!r} not one of {", ".join(JOINT_TYPES)}')
    ends = {}
    for end in ('parent', 'child'):
        tag = element.find(end)
        link = tag.get('link') if tag is not None else None
        if link not in links:
            raise UrdfError(f'joint {name}: {end} link {link!r} is not a link of the robot')
        ends[end] = link
    origin = element.find('origin')
    xyz = _floats(origin.get('xyz') if origin is not None else None, 3,
                  f'joint {name}: origin xyz', '0 0 0')
    rpy = _floats(origin.get('rpy') if origin is not None else None, 3,
                  f'joint {name}: origin rpy', '0 0 0')
    axis_tag = element.find('axis')
    axis = _floats(axis_tag.get('xyz') if axis_tag is not None else None, 3,
                   f'joint {name}: axis', '1 0 0')
    norm = math.sqrt(sum(a * a for a in axis))
    if kind != 'fixed' and norm < 1e-9:
        raise UrdfError(f'joint {name}: axis {axis} has zero length')
    lower, upper = -math.inf, math.inf
    if kind in ('revolute', 'prismatic'):
        limit = element.find('limit')
        if limit is None:
            raise UrdfError(f'joint {name}: a {kind} joint needs a <limit>')
        (lower,) = _floats(limit.get('lower'), 1, f'joint {name}: limit lower', '0')
        (upper,) = _floats(limit.get('upper'), 1, f'joint {name}: limit upper', '0')
        if lower > upper:
            raise UrdfError(f'joint {name}: limit lower {lower} > upper {upper}')
    return UrdfJoint(name, kind, ends['parent'], ends['child'], xyz, rpy,
                     tuple(a / norm for a in axis) if norm else axis, lower, upper)


def parse_urdf(text: str) -> UrdfModel:
    """Return the kinematic tree of URDF ``text``.

    :raises UrdfError: for malformed XML, an inertial without a mass or with a negative one,
        a non-positive geometry size, a joint naming an unknown link, a link with two parents,
        no single root, or a moving link without a mass.
    """
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise UrdfError(f'robot_description is not valid XML: {exc}') from None
    if root.tag != 'robot':
        raise UrdfError(f'robot_description: root element <{root.tag}>, expected <robot>')
    links: dict[str, UrdfLink] = {}
    for element in root.iterfind('link'):
        name = element.get('name')
        if not name:
            raise UrdfError('a <link> without a name')
        if name in links:
            raise UrdfError(f'link {name}: defined twice')
        _check_geometry(element, name)
        links[name] = UrdfLink(name, _mass(element, name))
    if not links:
        raise UrdfError('robot_description has no <link>')
    joints = [_joint(e, links) for e in root.iterfind('joint')]
    parent_of: dict[str, UrdfJoint] = {}
    for joint in joints:
        if joint.child in parent_of:
            raise UrdfError(f'link {joint.child}: child of both {parent_of[joint.child].name} '
                            f'and {joint.name}')
        parent_of[joint.child] = joint
    roots = [n for n in links if n not in parent_of]
    if len(roots) != 1:
        raise UrdfError(f'robot_description needs one root link, found {roots or "none"}')
    ordered: list[UrdfJoint] = []
    frontier = [roots[0]]
    while frontier:
        parent = frontier.pop(0)
        for joint in joints:
            if joint.parent == parent:
                ordered.append(joint)
                frontier.append(joint.child)
    if len(ordered) != len(joints):
        raise UrdfError('robot_description has a kinematic loop')
    for joint in ordered:
        if joint.movable and links[joint.child].mass is None:
            raise UrdfError(f'link {joint.child}: moved by joint {joint.name} but has no mass '
                            '(<inertial><mass value=.../></inertial>)')
    return UrdfModel(root.get('name', ''), roots[0], links, tuple(ordered))
