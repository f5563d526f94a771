"""Write ``urdf/trident.urdf`` from the robot file (pure; run after editing robot.yaml).

``python -m trident_description.generate`` rewrites the committed URDF that
robot_state_publisher users load (it is installed to ``share/trident_description/urdf``);
``--check`` only compares and exits 1 when it is out of date (a test does the same). The nodes
of this package build the same text from the robot file at start-up, with any overlay.
"""
from __future__ import annotations

import argparse
import pathlib
import sys

from trident_common.robot import RobotFileError, default_robot
from trident_description.urdf import robot_urdf

URDF_FILE = pathlib.Path(__file__).resolve().parents[1] / 'urdf' / 'trident.urdf'


def main(args: list[str] | None = None) -> int:
    """Write (or with ``--check`` compare) the committed URDF; return the exit code."""
    parser = argparse.ArgumentParser(prog='python -m trident_description.generate',
                                     description=__doc__.split('\n\n')[0])
    parser.add_argument('--check', action='store_true',
                        help='only compare; exit 1 when the file is out of date')
    parser.add_argument('--output', type=pathlib.Path, default=URDF_FILE,
                        help=f'where to write (default {URDF_FILE.name} in the source tree)')
    ns = parser.parse_args(args)
    try:
        text = robot_urdf(default_robot())
    except RobotFileError as exc:
        print(f'generate: {exc}', file=sys.stderr)
        return 2
    current = ns.output.read_text() if ns.output.is_file() else ''
    if ns.check:
        if current != text:
            print(f'{ns.output} is out of date: run python -m trident_description.generate',
                  file=sys.stderr)
            return 1
        return 0
    if current != text:
        ns.output.write_text(text)
        print(f'wrote {ns.output}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
