"""Shared command-line plumbing of the studies: robot flags and degree conversions."""
from __future__ import annotations

import argparse
import math

from trident_sim.params import MOTOR_PRESETS, RobotParams, load_params

DEG = math.pi / 180.0  # [rad/deg]; degrees exist only at the command line and in plots


def add_robot_flags(parser: argparse.ArgumentParser) -> None:
    """Add --params, --motor, --kp, --kd, --slip and --no-drag."""
    parser.add_argument('--params', default=None,
                        help='robot-file overlay merged onto trident_description robot.yaml')
    parser.add_argument('--motor', default='75:1', choices=sorted(MOTOR_PRESETS),
                        help='motor preset (default 75:1)')
    parser.add_argument('--kp', type=float, default=None, help='PD gain [N*m/rad]')
    parser.add_argument('--kd', type=float, default=None, help='PD gain [N*m*s/rad]')
    parser.add_argument('--no-drag', action='store_true', help='switch the wall drag off')
    parser.add_argument('--rtol', type=float, default=1e-6,
                        help='integration relative tolerance (default 1e-6)')
    parser.add_argument('--atol', type=float, default=1e-9,
                        help='integration absolute tolerance (default 1e-9)')


def robot_params(args: argparse.Namespace, **extra: float) -> RobotParams:
    """Build :class:`RobotParams` from the robot flags (ParamError names a bad value)."""
    overrides = {k: v for k, v in (('kp', args.kp), ('kd', args.kd)) if v is not None}
    overrides.update(extra)
    return load_params(args.params, args.motor, **overrides)


def degree_range(lo: float, hi: float, step: float) -> list[float]:
    """Return lo, lo+step, ... <= hi (inclusive, robust to rounding), in the given unit."""
    if step <= 0 or hi < lo:
        raise ValueError(f'bad range {lo}..{hi} step {step}: need step > 0 and hi >= lo')
    n = int(math.floor((hi - lo) / step + 1e-9)) + 1
    return [lo + k * step for k in range(n)]
