"""The URDF from the robot file: contents, the committed copy, refusals, independent kinematics."""
from __future__ import annotations

import math
import pathlib
import subprocess
import sys

import numpy as np
import pytest
from pytransform3d.urdf import UrdfTransformManager

from trident_common.robot import default_robot
from trident_description.description import DescriptionError, load_description
from trident_description.generate import URDF_FILE
from trident_description.kinematics import link_poses
from trident_description.urdf import parse_urdf, robot_urdf

ROBOT = default_robot()
TEXT = robot_urdf(ROBOT)


def test_committed_urdf_is_current():
    assert URDF_FILE.read_text() == TEXT, 'run python -m trident_description.generate'
    done = subprocess.run([sys.executable, '-m', 'trident_description.generate', '--check'],
                          capture_output=True, text=True,
                          cwd=pathlib.Path(__file__).resolve().parents[1])
    assert done.returncode == 0, done.stderr


def test_links_joints_limits_and_inertia_come_from_the_robot_file():
    model = parse_urdf(TEXT)
    assert model.root == 'head'
    assert [j.name for j in model.movable_joints] == ['joint1', 'joint2']
    for name in ('link1', 'link2', 'link3'):
        assert model.links[name].mass == ROBOT.link.mass
    for joint in model.movable_joints:
        assert (joint.lower, joint.upper) == (-ROBOT.joint_limit, ROBOT.joint_limit)
        assert joint.xyz == (ROBOT.link.length, 0.0, 0.0) and joint.axis == (0.0, 0.0, 1.0)
    izz = ROBOT.link.inertia_scale * ROBOT.link.mass * ROBOT.link.length ** 2 / 12
    assert f'izz="{izz!r}"' in TEXT
    assert {'head1', 'head2', 'head3', 'head4', 'tail'} <= set(model.links)


def test_independent_parser_agrees_with_our_kinematics():
    tm = UrdfTransformManager()
    tm.load_urdf(TEXT)
    model = parse_urdf(TEXT)
    rng = np.random.default_rng(3)
    for q1, q2 in rng.uniform(-ROBOT.joint_limit, ROBOT.joint_limit, size=(20, 2)):
        tm.set_joint('joint1', q1)
        tm.set_joint('joint2', q2)
        ours = link_poses(model, {'joint1': q1, 'joint2': q2})
        for frame in ('link2', 'link3', 'tail', 'head1', 'head3'):
            theirs = tm.get_transform(frame, 'head')
            np.testing.assert_allclose(ours[frame].apply((0.0, 0.0, 0.0)), theirs[:3, 3],
                                       atol=1e-12)
            np.testing.assert_allclose(ours[frame].apply((1.0, 0.0, 0.0)),
                                       theirs[:3, :3] @ [1.0, 0.0, 0.0] + theirs[:3, 3],
                                       atol=1e-12)


@pytest.mark.parametrize(('overlay', 'field'), [
    ({'link': {'mass': -0.054}}, 'link.mass'),
    ({'link': {'mass': 0.0}}, 'link.mass'),
    ({'link': {'length': 0.0}}, 'link.length'),
    ({'link': {'length': -0.1}}, 'link.length'),
])
def test_robot_file_with_a_non_physical_link_is_refused_naming_the_field(overlay, field):
    with pytest.raises(DescriptionError, match=field):
        load_description(overlays=[overlay])


def test_robot_file_without_a_mass_is_refused_naming_the_field(tmp_path):
    text = pathlib.Path(ROBOT.files[0]).read_text()
    start = text.index('  mass:')
    end = text.index('  com:')
    robot = tmp_path / 'robot.yaml'
    robot.write_text(text[:start] + text[end:])
    from trident_common.robot import RobotFileError, load_robot
    with pytest.raises(RobotFileError, match='link.mass: missing'):
        load_robot(robot_file=robot)


def _edit(old: str, new: str) -> str:
    assert old in TEXT
    return TEXT.replace(old, new, 1)


@pytest.mark.parametrize(('text', 'match'), [
    (_edit(f'<mass value="{ROBOT.link.mass!r}" />', '<mass value="-0.054" />'),
     'link link1: mass = -0.054 kg must be >= 0'),
    (_edit(f'<mass value="{ROBOT.link.mass!r}" />', ''), 'link link1: inertial without a mass'),
    (_edit(f'<mass value="{ROBOT.link.mass!r}" />', '<mass value="heavy" />'),
     'link link1: mass'),
    (_edit('<box size="0.182 0.03 0.01" />', '<box size="0.0 0.03 0.01" />'),
     'link link1: box size'),
    (_edit('<link name="link2">', '<link name="linkX">'), "joint joint1: child link 'link2'"),
    ('<robot name="x"><link name="a"/>', 'not valid XML'),
])
def test_bad_urdf_is_refused_naming_the_link_or_joint(text, match):
    with pytest.raises(DescriptionError, match=match):
        load_description(text)


def test_moving_link_without_an_inertial_is_refused():
    start = TEXT.index('<inertial>', TEXT.index('<link name="link3">'))
    end = TEXT.index('</inertial>', start) + len('</inertial>')
    with pytest.raises(DescriptionError, match='link link3: moved by joint joint2 but has no '
                       'mass'):
        load_description(TEXT[:start] + TEXT[end:])


def test_overlay_changes_the_generated_urdf():
    desc = load_description(overlays=[{'link': {'length': 0.2}}])
    joint = {j.name: j for j in desc.model.joints}['joint2']
    assert joint.xyz[0] == pytest.approx(0.2)
    assert math.isclose(link_poses(desc.model, {})['tail'].translation[0], 0.6)
