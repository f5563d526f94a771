"""The robot file: sources on every value, validation, overlays, and the firmware header."""
from __future__ import annotations

import math
import pathlib
import subprocess
import sys

import pytest
import yaml

from trident_common import firmware_header
from trident_common.pulse import JOINT_LIMIT, PulseLimits
from trident_common.robot import (
    SCHEMA,
    RobotFileError,
    default_robot,
    load_robot,
    robot_file_path,
    wall_file_path,
)

ROOT = pathlib.Path(__file__).resolve().parents[3]


def leaves(tree: dict, prefix: str = ''):
    for key, node in tree.items():
        if isinstance(node, dict) and 'value' not in node:
            yield from leaves(node, f'{prefix}{key}.')
        else:
            yield f'{prefix}{key}', node


def raw(path: pathlib.Path) -> dict:
    return yaml.safe_load(path.read_text())


@pytest.mark.parametrize('path', [robot_file_path(), wall_file_path()], ids=['robot', 'wall'])
def test_every_value_in_the_robot_files_has_a_unit_and_a_non_empty_source(path):
    found = list(leaves(raw(path)))
    assert len(found) >= 3
    for name, leaf in found:
        assert isinstance(leaf, dict), f'{name}: a bare value, no source'
        assert set(leaf) == {'value', 'unit', 'source'}, name
        assert isinstance(leaf['source'], str) and len(leaf['source'].strip()) > 5, name
        assert isinstance(leaf['unit'], str) and leaf['unit'], name


def test_the_packaged_files_cover_the_schema_and_the_paper_values():
    r = default_robot()
    assert {k for k in SCHEMA if '*' not in k} <= set(r.sources)
    assert (r.link.length, r.link.mass, r.total_mass) == (0.182, 0.054, pytest.approx(0.162))
    assert r.motor_names == ('50:1', '75:1', '100:1')
    assert r.counts_per_joint_rev == pytest.approx(909.72)
    assert r.torque_constant == pytest.approx(0.127 / 1.6)
    assert r.preset().no_load_speed == pytest.approx(410 * 2 * math.pi / 60)
    assert r.max_joint_speed == pytest.approx(410 * 2 * math.pi / 60 * 11 / 6)
    assert r.wall.tilt == pytest.approx(math.radians(20))
    assert r.watchdog_timeout == 0.25
    assert r.source('link.mass').startswith('paper')


def test_the_pulse_limits_come_from_the_robot_file():
    r = default_robot()
    assert PulseLimits().omega_max == r.max_joint_speed
    assert JOINT_LIMIT == r.joint_limit


def test_a_partial_overlay_changes_only_what_it_names(tmp_path):
    overlay = tmp_path / 'calibrated.yaml'
    overlay.write_text('link:\n  mass: {value: 0.058, source: "scale, 2026-12-01"}\n'
                       'drag:\n  vertical: 0.5\n'
                       'motor:\n  installed: {value: "100:1"}\n')
    r = load_robot([overlay])
    base = default_robot()
    assert (r.link.mass, r.drag.vertical, r.motor) == (0.058, 0.5, '100:1')
    assert (r.link.length, r.drag.lateral) == (base.link.length, base.drag.lateral)
    assert r.source('link.mass') == 'scale, 2026-12-01'
    assert r.source('drag.vertical') == f'overlay {overlay}'
    assert r.counts_per_joint_rev == pytest.approx(12 * 100.37)
    assert r.files[-1] == str(overlay)


def test_overlays_apply_in_order_and_may_be_mappings():
    r = load_robot([{'control': {'kp': 2.0}}, {'control': {'kp': 3.0, 'kd': 0.2}}])
    assert (r.kp, r.kd) == (3.0, 0.2)


@pytest.mark.parametrize('overlay,match', [
    ({'link': {'mass': -0.054}}, r'^link\.mass = -0\.054 kg: must be > 0 \(overlay mapping\)'),
    ({'link': {'mass': 0}}, r'^link\.mass = 0 kg: must be > 0'),
    ({'link': {'length': 0.0}}, r'^link\.length = 0\.0 m: must be > 0'),
    ({'link': {'length': -1}}, r'^link\.length = -1 m: must be > 0'),
    ({'link': {'mass': 'heavy'}}, r"^link\.mass = 'heavy': must be a number"),
    ({'link': {'mass': float('nan')}}, r'^link\.mass = nan: must be a finite number'),
    ({'link': {'mass': {'value': 0.05, 'unit': 'g'}}}, r"^link\.mass: unit 'g', expected 'kg'"),
    ({'link': {'mass': {'value': 0.05, 'source': ' '}}}, r'^link\.mass: no source'),
    ({'link': {'masss': 0.05}}, r"^unknown field 'link\.masss'"),
    ({'wall': {'origin': [0.0, 1.0]}}, r'^wall\.origin = \[0\.0, 1\.0\] m: needs 3 numbers'),
    ({'motor': {'installed': '30:1'}}, r"^motor\.installed = '30:1': not one of the presets"),
])
def test_bad_values_are_refused_naming_the_field_and_file(overlay, match):
    with pytest.raises(RobotFileError, match=match):
        load_robot([overlay])


def test_a_missing_mass_is_refused_naming_the_field(tmp_path):
    tree = raw(robot_file_path())
    del tree['link']['mass']
    robot = tmp_path / 'robot.yaml'
    robot.write_text(yaml.safe_dump(tree))
    with pytest.raises(RobotFileError, match=rf'^link\.mass: missing \({robot}'):
        load_robot(robot_file=robot)
    tree = raw(robot_file_path())
    del tree['motor']['presets']['50:1']['stall_torque']
    robot.write_text(yaml.safe_dump(tree))
    with pytest.raises(RobotFileError, match=r'^motor\.presets\.50:1\.stall_torque: missing'):
        load_robot(robot_file=robot)


def test_an_unreadable_or_malformed_file_is_named(tmp_path):
    with pytest.raises(RobotFileError, match='cannot read robot file .*absent.yaml'):
        load_robot([tmp_path / 'absent.yaml'])
    bad = tmp_path / 'bad.yaml'
    bad.write_text('link: [1, 2\n')
    with pytest.raises(RobotFileError, match='bad.yaml is not valid YAML'):
        load_robot([bad])
    bad.write_text('- 1\n')
    with pytest.raises(RobotFileError, match='expected a mapping at the top level'):
        load_robot([bad])


def test_the_loader_imports_neither_rclpy_nor_messages():
    code = ('import sys, trident_common.robot, trident_common.pulse, trident_common.frames; '
            'print(sorted(m for m in sys.modules if m.startswith(("rclpy", "trident_msgs"))))')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == '[]'


def test_the_firmware_header_is_generated_from_the_robot_file():
    committed = (ROOT / firmware_header.HEADER).read_text()
    assert committed == firmware_header.render(default_robot()), \
        'robot_params.h is out of date: run python -m trident_common.firmware_header'
    assert 'constexpr float kCountsPerRev = 909.72f;' in committed
    assert 'constexpr uint16_t kWatchdogMs = 250;' in committed


def test_the_firmware_header_check_fails_on_a_stale_header(tmp_path):
    header = tmp_path / firmware_header.HEADER
    header.parent.mkdir(parents=True)
    header.write_text(firmware_header.render(default_robot()).replace('909.72f', '910.0f'))
    assert firmware_header.main(['--root', str(tmp_path), '--check']) == 1
    assert firmware_header.main(['--root', str(tmp_path)]) == 0
    assert firmware_header.main(['--root', str(tmp_path), '--check']) == 0


def test_no_firmware_source_repeats_a_robot_constant():
    core = ROOT / 'firmware' / 'trident_teensy' / 'src' / 'core'
    for path in core.glob('*.[ch]*'):
        if path.name == 'robot_params.h':
            continue
        text = path.read_text()
        for literal in ('909.72', '0.127f', '410.0f', '0.054', 'watchdog_ms = 250'):
            assert literal not in text, f'{path.name} repeats {literal}'
