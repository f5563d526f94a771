"""Write the firmware's ``robot_params.h`` from the robot file (pure; run after editing it).

``python -m trident_common.firmware_header`` rewrites
``firmware/trident_teensy/src/core/robot_params.h``; ``--check`` only compares and exits 1 when
the committed header is out of date (a test does the same). The header carries the values of
the installed motor; the firmware's own choices (loop period, bus undervoltage) stay in params.h.
"""
from __future__ import annotations

import argparse
import pathlib
import sys

from trident_common.robot import Robot, RobotFileError, default_robot

HEADER = pathlib.Path('firmware') / 'trident_teensy' / 'src' / 'core' / 'robot_params.h'


def _float(value: float) -> str:
    """Return a C++ float literal that round-trips ``value`` at single precision."""
    text = f'{value:.9g}'
    if not any(c in text for c in '.en'):
        text += '.0'
    return text + 'f'


def render(robot: Robot) -> str:
    """Return the header text for ``robot`` (its installed motor)."""
    preset = robot.preset()
    motor = f'motor.presets.{preset.name}'
    rows = [
        ('kStallTorque', _float(preset.stall_torque), 'N*m', f'{motor}.stall_torque'),
        ('kNoLoadSpeed', _float(preset.no_load_speed), 'rad/s', f'{motor}.no_load_speed'),
        ('kStallCurrent', _float(preset.stall_current), 'A', f'{motor}.stall_current'),
        ('kTorqueConstant', _float(preset.torque_constant), 'N*m/A',
         'stall torque / stall current'),
        ('kSpecVoltage', _float(robot.spec_voltage), 'V', 'motor.spec_voltage'),
        ('kSupplyVoltage', _float(robot.supply_voltage), 'V', 'supply.voltage'),
        ('kSupplyCutoffVoltage', _float(robot.supply_cutoff_voltage), 'V',
         'supply.cutoff_voltage'),
        ('kKp', _float(robot.kp), 'N*m/rad', 'control.kp'),
        ('kKd', _float(robot.kd), 'N*m*s/rad', 'control.kd'),
        ('kJointLimit', _float(robot.joint_limit), 'rad', 'joint.limit'),
        ('kJointTripMargin', _float(robot.joint_trip_margin), 'rad', 'joint.trip_margin'),
        ('kCountsPerRev', _float(robot.counts_per_joint_rev), 'counts/rev',
         f'encoder.counts_per_motor_rev x {motor}.gear_ratio'),
        # for the host program's plant, not the board
        ('kLinkLength', _float(robot.link.length), 'm', 'link.length'),
        ('kLinkMass', _float(robot.link.mass), 'kg', 'link.mass'),
        ('kInertiaScale', _float(robot.link.inertia_scale), '-', 'link.inertia_scale'),
        ('kDragVertical', _float(robot.drag.vertical), 'N', 'drag.vertical'),
    ]
    lines = [
        '// Generated from trident_description/config/robot.yaml by',
        '// `python -m trident_common.firmware_header`; do not edit (a test checks it).',
        f'// Installed motor: {preset.name}. Sources of each value: the robot file.',
        '#pragma once',
        '',
        '#include <cstdint>',
        '',
        'namespace trident {',
        'namespace robot {',
        '',
    ]
    for name, literal, unit, field in rows:
        lines.append(f'constexpr float {name} = {literal};  // [{unit}] {field}')
    watchdog_ms = round(robot.watchdog_timeout * 1e3)
    lines += [
        f'constexpr uint16_t kWatchdogMs = {watchdog_ms};  // [ms] control.watchdog_timeout',
        '',
        '}  // namespace robot',
        '}  // namespace trident',
        '',
    ]
    return '\n'.join(lines)


def main(argv: list[str] | None = None) -> int:
    """Write (or ``--check``) the header under the repository root ``--root``."""
    parser = argparse.ArgumentParser(prog='firmware_header', description=__doc__.split('\n')[0])
    parser.add_argument('--root', type=pathlib.Path, default=pathlib.Path.cwd(),
                        help='repository root (default: the current directory)')
    parser.add_argument('--check', action='store_true',
                        help='compare only; exit 1 when the header is out of date')
    args = parser.parse_args(argv)
    try:
        text = render(default_robot())
    except RobotFileError as err:
        print(f'firmware_header: {err}', file=sys.stderr)
        return 1
    path = args.root / HEADER
    if args.check:
        current = path.read_text() if path.is_file() else ''
        if current != text:
            print(f'firmware_header: {path} is out of date; run python -m '
                  'trident_common.firmware_header', file=sys.stderr)
            return 1
        return 0
    path.write_text(text)
    print(f'wrote {path}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
