"""``ros2 run trident_gait set_gait vertical --pulses 10``: call /trident/set_gait.

Angles and rates are given in degrees on the command line only and sent in SI units.
Exit codes: 0 accepted, 1 rejected (the reason is printed), 2 no gait node.
"""
from __future__ import annotations

import argparse
from collections.abc import Sequence
import math
import sys

from rclpy.executors import ExternalShutdownException
from rclpy.utilities import remove_ros_args

from trident_gait.commander import CommanderError, TridentCommander
from trident_gait.regimes import Regime
from trident_msgs.srv import SetGait


def parse_args(argv: Sequence[str]) -> argparse.Namespace:
    """Parse the command line (ROS arguments already removed)."""
    parser = argparse.ArgumentParser(prog='set_gait', description='Start or stop a Trident gait.')
    parser.add_argument('regime', choices=[r.label for r in Regime],
                        help='gait regime; stop ends the gait after the current pulse')
    parser.add_argument('--pulses', type=int, default=0, help='pulses to run (0 = until stop)')
    parser.add_argument('--gamma-max-deg', type=float, default=0.0,
                        help='peak joint angle [deg] (0 = regime default)')
    parser.add_argument('--omega-c-deg', type=float, default=0.0,
                        help='signed compression rate [deg/s] (0 = regime default)')
    parser.add_argument('--omega-e-deg', type=float, default=0.0,
                        help='extension rate [deg/s] (0 = node parameter)')
    parser.add_argument('--rest-time', type=float, default=0.0,
                        help='rest after extension [s] (0 = fit the pulse rate)')
    parser.add_argument('--timeout', type=float, default=10.0, help='wait for the gait node [s]')
    args = parser.parse_args(list(argv))
    if args.pulses < 0:
        parser.error('--pulses must be >= 0')
    return args


def make_request(args: argparse.Namespace) -> SetGait.Request:
    """Convert the CLI options (degrees) to a SI ``SetGait`` request."""
    return SetGait.Request(regime=int(Regime[args.regime.upper()]),
                           gamma_max=math.radians(args.gamma_max_deg),
                           omega_c=math.radians(args.omega_c_deg),
                           omega_e=math.radians(args.omega_e_deg),
                           rest_time=args.rest_time, pulses=args.pulses)


def main(args: list[str] | None = None) -> int:
    """Entry point; ``--ros-args ...`` is passed through to rclpy."""
    argv = sys.argv if args is None else args
    options = parse_args(remove_ros_args(argv)[1:])
    commander = TridentCommander('set_gait_cli', args=argv)
    code = 130
    try:
        req = make_request(options)
        res = commander.set_gait(Regime(req.regime), req.pulses, req.gamma_max, req.omega_c,
                                 req.omega_e, req.rest_time, timeout=options.timeout)
        if not res.accepted:
            print(f'set_gait: rejected: {res.message}', file=sys.stderr)
            return 1
        print(f'set_gait: {res.message}')
        p = res.effective_pulse
        if options.regime != Regime.STOP.label:
            print(f'set_gait: first pulse gamma_max {p.gamma_max:.4f} rad, omega_c '
                  f'{p.omega_c:+.3f} rad/s, omega_e {p.omega_e:.3f} rad/s, rest '
                  f'{p.rest_time:.3f} s')
        code = 0
    except CommanderError as err:
        print(f'set_gait: {err}', file=sys.stderr)
        code = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        commander.destroy()
    return code


if __name__ == '__main__':
    sys.exit(main())
