"""The udev rule names the Teensy's USB ids and gives /dev/trident, every robot default's port."""
from __future__ import annotations

import pathlib
import re

import yaml

from trident_common import names

PACKAGE = pathlib.Path(__file__).resolve().parents[1]
RULE = PACKAGE / 'udev' / '49-trident.rules'
# PJRC's Teensyduino USB types with a CDC serial port (cores' usb_desc.h): Serial, Serial +
# Keyboard + Mouse + Joystick, Serial + MIDI, Serial + MIDI + Audio, Dual and Triple Serial,
# All of the above
TEENSY_VENDOR = '16c0'
TEENSY_SERIAL_PRODUCTS = {'0483', '0487', '0489', '048a', '048b', '048c', '0476'}
_PAIR = re.compile(r'\s*([A-Z_]+(?:\{[^}]+\})?)\s*(==|!=|\+=|:=|=)\s*"([^"]*)"\s*(?:,|$)')


def parse_rule(line: str) -> dict[tuple[str, str], str]:
    """Return ``{(key, operator): value}`` of one udev rule line; AssertionError if malformed."""
    pairs, pos = {}, 0
    while pos < len(line):
        m = _PAIR.match(line, pos)
        assert m, f'malformed udev rule at column {pos}: {line[pos:pos + 40]!r}'
        pairs[(m.group(1), m.group(2))] = m.group(3)
        pos = m.end()
    return pairs


def rules() -> list[dict[tuple[str, str], str]]:
    lines = [ln for ln in RULE.read_text().splitlines() if ln.strip() and not ln.startswith('#')]
    return [parse_rule(ln) for ln in lines]


def test_the_rule_gives_the_teensy_serial_ports_dev_trident_for_dialout_without_modemmanager():
    (rule,) = rules()
    assert rule[('SUBSYSTEM', '==')] == 'tty' and rule[('KERNEL', '==')] == 'ttyACM*'
    assert rule[('ATTRS{idVendor}', '==')] == TEENSY_VENDOR
    assert set(rule[('ATTRS{idProduct}', '==')].split('|')) == TEENSY_SERIAL_PRODUCTS
    assert rule[('ATTRS{bInterfaceNumber}', '==')] == '00'  # the first of a Dual Serial
    assert '/dev/' + rule[('SYMLINK', '+=')] == names.ROBOT_PORT == '/dev/trident'
    assert rule[('GROUP', '=')] == 'dialout' and rule[('MODE', '=')] == '0660'
    assert rule[('ENV{ID_MM_DEVICE_IGNORE}', '=')] == '1'


def test_the_rule_is_installed_with_the_package():
    setup = (PACKAGE / 'setup.py').read_text()
    assert "(os.path.join('share', package_name, 'udev'), glob('udev/*.rules'))" in setup


def test_the_driver_config_defaults_to_dev_trident():
    config = yaml.safe_load((PACKAGE / 'config' / 'driver.yaml').read_text())
    assert config['driver_node']['ros__parameters']['port'] == '/dev/trident'

