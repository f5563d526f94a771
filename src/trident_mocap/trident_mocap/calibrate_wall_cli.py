"""``ros2 run trident_mocap calibrate_wall [--nexus FILE] [--out FILE]``: the wall from Vicon.

Records the wall markers (an origin, one along +x, one along +y, optionally more with
``--plane-markers``) from the live MarkerSet topic for ``--duration`` seconds, or reads them
from a Nexus CSV capture, fits the wall frame (:mod:`trident_mocap.wall_calibration`), prints
the tilt, yaw, origin and residuals, and writes the world -> wall transform as a wall file
(wall.yaml's format) for mocap_node's ``wall_file``, analyze's ``--wall`` and the static TF.
Exit 0 on success, 2 when the markers are refused or cannot be read (nothing is written).
"""
from __future__ import annotations

import argparse
import math
import pathlib
import sys

import numpy as np
import yaml

from trident_common import names
from trident_common.nexus import NexusFormatError, read_nexus
from trident_common.robot import RobotFileError, load_wall
from trident_mocap.markers import MarkerError, clean_positions, to_metres
from trident_mocap.wall_calibration import (
    DEFAULT_ORIGIN,
    DEFAULT_X,
    DEFAULT_Y,
    CalibrationConfig,
    WallCalibrationError,
    calibrate,
    format_report,
    format_wall_file,
)


def build_parser() -> argparse.ArgumentParser:
    """Return the command-line parser."""
    p = argparse.ArgumentParser(prog='calibrate_wall', description=__doc__.split('\n\n')[0],
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument('--nexus', type=pathlib.Path, default=None, metavar='FILE',
                   help='read a Nexus CSV capture instead of the live topic')
    p.add_argument('--topic', default=names.MOCAP_MARKERS,
                   help='live trident_msgs/MarkerSet topic (positions in m)')
    p.add_argument('--duration', type=float, default=2.0,
                   help='[s] of live markers to average, from the first frame')
    p.add_argument('--timeout', type=float, default=5.0,
                   help='[s] to wait for the first live frame')
    p.add_argument('--out', type=pathlib.Path, default=pathlib.Path('wall_calibration.yaml'),
                   help='wall file to write')
    p.add_argument('--origin-marker', default=DEFAULT_ORIGIN, help='label of the origin marker')
    p.add_argument('--x-marker', default=DEFAULT_X,
                   help='label of the marker along wall +x (right of the origin, level)')
    p.add_argument('--y-marker', default=DEFAULT_Y,
                   help='label of the marker along wall +y (above the origin, up the wall)')
    p.add_argument('--plane-markers', nargs='*', default=[], metavar='NAME',
                   help="further markers on the wall surface (a wand's): plane fit only")
    p.add_argument('--marker-height', type=float, default=0.0,
                   help='[m] marker centres above the wall surface')
    p.add_argument('--min-separation', type=float, default=CalibrationConfig.min_separation,
                   help='[m] least distance between two markers')
    p.add_argument('--max-residual-mm', type=float,
                   default=1e3 * CalibrationConfig.max_residual,
                   help='[mm] largest distance of a marker from the fitted plane')
    p.add_argument('--max-axis-angle-deg', type=float,
                   default=math.degrees(CalibrationConfig.max_axis_angle),
                   help='[deg] largest angle of the x / y marker off wall +x / +y')
    p.add_argument('--max-jitter-mm', type=float, default=1e3 * CalibrationConfig.max_jitter,
                   help='[mm] largest RMS scatter of a marker over the capture')
    return p


def config_from_args(args: argparse.Namespace) -> CalibrationConfig:
    """Return the calibration configuration of the parsed flags (SI units)."""
    return CalibrationConfig(origin_marker=args.origin_marker, x_marker=args.x_marker,
                             y_marker=args.y_marker, plane_markers=tuple(args.plane_markers),
                             marker_height=args.marker_height,
                             min_separation=args.min_separation,
                             max_residual=1e-3 * args.max_residual_mm,
                             max_axis_angle=math.radians(args.max_axis_angle_deg),
                             max_jitter=1e-3 * args.max_jitter_mm)


def read_capture(path: pathlib.Path) -> tuple[list[str], np.ndarray]:
    """Return the marker labels and (N, M, 3) positions [m] of a Nexus CSV capture.

    :raises NexusFormatError: on a malformed file.
    :raises OSError: if it cannot be read.
    """
    traj = read_nexus(path)
    return list(traj.markers), to_metres(clean_positions(traj.positions), traj.units)


def main(argv: list[str] | None = None) -> int:
    """Calibrate the wall; return the exit code (2 on refused markers or unreadable input)."""
    args = build_parser().parse_args(argv)
    try:
        config = config_from_args(args)
        if args.nexus is not None:
            labels, positions = read_capture(args.nexus)
            source = f'Nexus capture {args.nexus.name}'
        else:
            from trident_mocap.wall_capture import CaptureError, record_markers
            try:
                labels, raw = record_markers(args.topic, args.duration, args.timeout)
            except CaptureError as exc:
                raise WallCalibrationError(str(exc)) from None
            positions = clean_positions(raw)  # (0, 0, 0): an occluded marker, as Vicon sends
            source = f'{len(positions)} frames of {names.absolute(args.topic)}'
        cal = calibrate(labels, positions, config)
        text = format_wall_file(cal, source)
        load_wall(yaml.safe_load(text))  # through the robot-file checks before it is written
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text)
    except (WallCalibrationError, NexusFormatError, MarkerError, RobotFileError,
            OSError) as exc:
        print(f'calibrate_wall: error: {exc}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print('calibrate_wall: interrupted, nothing written', file=sys.stderr)
        return 130
    print(format_report(cal), end='')
    print(f'wrote {args.out}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
