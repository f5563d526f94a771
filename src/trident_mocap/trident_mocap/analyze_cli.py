"""``ros2 run trident_mocap analyze <nexus.csv | bag directory> [--out DIR] [--wall FILE]``.

The wall (tilt, yaw, origin in the mocap world) is the packaged wall.yaml's, or ``--wall FILE``'s
(what ``calibrate_wall`` writes); ``--wall-tilt-deg``, ``--wall-yaw-deg`` and ``--origin``
override single values.

A Nexus file without bag telemetry gets its motor work from the Devices section's analog
channels: ``--current-channels I1 I2 --current-scale A_PER_V --angle-channels G1 G2``.

Writes jumps.csv (one row per jump, SI units), summary.csv / summary.txt (mean +- std by
direction over valid jumps) and head_path.png / displacement.png.
"""
from __future__ import annotations

import argparse
import math
import pathlib
import sys

from trident_common.robot import RobotFileError, default_robot, load_wall
from trident_mocap.analysis import Capture, analyze, capture_from_nexus, telemetry_from_devices
from trident_mocap.bagio import BagError, read_bag_capture
from trident_mocap.markers import MarkerConfig, MarkerError
from trident_mocap.metrics import MetricsError, MetricsParams
from trident_mocap.nexus import NexusFormatError, read_nexus_file
from trident_mocap.report import format_summary, format_table, write_all

_DEFAULTS = MetricsParams()


def build_parser() -> argparse.ArgumentParser:
    """Return the command-line parser."""
    p = argparse.ArgumentParser(prog='analyze', description=__doc__.split('\n\n')[0],
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument('input', type=pathlib.Path, help='Vicon Nexus CSV export or rosbag2 dir')
    p.add_argument('--out', type=pathlib.Path, default=None,
                   help='output directory (default: <input stem>_analysis next to the input)')
    p.add_argument('--units', choices=('m', 'mm'), default='m',
                   help='marker units of a bag (a Nexus file says its own)')
    p.add_argument('--wall', type=pathlib.Path, default=None, metavar='FILE',
                   help="a wall file (wall.yaml's format, e.g. from calibrate_wall); default: "
                   'the packaged wall.yaml')
    p.add_argument('--wall-tilt-deg', type=float, default=None,
                   help='wall tilt from vertical [deg] (default: the wall file)')
    p.add_argument('--wall-yaw-deg', type=float, default=None,
                   help='wall +x from world +x about world z [deg] (default: the wall file)')
    p.add_argument('--origin', type=float, nargs=3, default=None,
                   metavar=('X', 'Y', 'Z'),
                   help='wall origin in the mocap world frame [m] (default: the wall file)')
    p.add_argument('--head-markers', nargs='+', default=list(MarkerConfig().head_markers),
                   help='marker labels whose centroid is the head point')
    p.add_argument('--heading-markers', nargs=2, default=list(MarkerConfig().heading_markers),
                   metavar=('FRONT', 'BACK'))
    p.add_argument('--max-gap', type=int, default=MarkerConfig().max_gap,
                   help='longest gap interpolated [frames]')
    p.add_argument('--min-markers', type=int, default=MarkerConfig().min_markers,
                   help='head markers needed to fit the head point when some are occluded')
    p.add_argument('--max-gap-frames', type=int, default=_DEFAULTS.max_gap_frames,
                   help='a jump with more gap frames is flagged and left out of the summary')
    p.add_argument('--total-mass', type=float, default=_DEFAULTS.total_mass, help='[kg]')
    p.add_argument('--k-t', type=float, default=_DEFAULTS.k_t, help='torque constant [N*m/A]')
    p.add_argument('--gear-ratio', type=float, default=_DEFAULTS.gear_ratio,
                   help='joint torque = k_t * gear_ratio * current (1: k_t is joint-side)')
    p.add_argument('--current-channels', nargs=2, metavar=('NAME', 'NAME'), default=None,
                   help='Nexus Devices channels of the joint 1, 2 motor currents: the motor '
                   'work when the capture has no bag telemetry (needs --angle-channels)')
    p.add_argument('--current-scale', type=float, default=1.0,
                   help='[A/V] current sensor gain for channels in V (channels in A: unused)')
    p.add_argument('--angle-channels', nargs=2, metavar=('NAME', 'NAME'), default=None,
                   help='Nexus Devices channels of the joint 1, 2 angles (encoder outputs)')
    p.add_argument('--angle-scale', type=float, default=1.0,
                   help='[rad/V] for angle channels in V (channels in rad or deg: unused)')
    p.add_argument('--bin-width', type=float, default=0.01, help='[s]')
    p.add_argument('--align', choices=('auto', 'start', 'liftoff'), default='auto',
                   help='time zero of the binned displacement; auto: the pulse onset (start) '
                   'with joint telemetry, else lift-off (without telemetry the start is the '
                   'previous re-attachment, which varies with the rest time)')
    p.add_argument('--no-telemetry', action='store_true', help='ignore joint/motor topics')
    p.add_argument('--no-plots', action='store_true')
    return p


def load_capture(path: pathlib.Path, config: MarkerConfig, use_telemetry: bool,
                 args: argparse.Namespace | None = None) -> Capture:
    """Load a Nexus CSV file (with its Devices channels if named) or a rosbag2 directory."""
    if path.is_dir():
        return read_bag_capture(path, config, use_telemetry=use_telemetry)
    traj, devices = read_nexus_file(path)
    capture = capture_from_nexus(traj, config, source=str(path))
    channels = None if args is None else args.current_channels
    if channels and use_telemetry:
        if devices is None:
            raise MetricsError(f'{path}: --current-channels given but the file has no Devices '
                               'section')
        if not args.angle_channels:
            raise MetricsError('--current-channels needs --angle-channels: the motor work '
                               'integrates k_t * current * joint speed')
        capture.telemetry = telemetry_from_devices(devices, traj.rate, channels,
                                                   args.current_scale, args.angle_channels,
                                                   args.angle_scale)
        capture.notes.append(f'motor work from Devices channels {channels} and '
                             f'{args.angle_channels}')
    return capture


def main(argv: list[str] | None = None) -> int:
    """Run the analysis; return the exit code (2 on bad input)."""
    args = build_parser().parse_args(argv)
    try:
        wall = default_robot().wall if args.wall is None else load_wall(args.wall)
        alpha = wall.tilt if args.wall_tilt_deg is None else math.radians(args.wall_tilt_deg)
        yaw = wall.yaw if args.wall_yaw_deg is None else math.radians(args.wall_yaw_deg)
        origin = wall.origin if args.origin is None else tuple(args.origin)
        config = MarkerConfig(units=args.units, alpha=alpha, yaw=yaw, origin=origin,
                              head_markers=tuple(args.head_markers),
                              heading_markers=tuple(args.heading_markers),
                              max_gap=args.max_gap, min_markers=args.min_markers)
        params = MetricsParams(total_mass=args.total_mass, k_t=args.k_t,
                               gear_ratio=args.gear_ratio, max_gap_frames=args.max_gap_frames)
        capture = load_capture(args.input, config, not args.no_telemetry, args)
        align = args.align
        if align == 'auto':
            align = 'start' if capture.telemetry is not None else 'liftoff'
        analysis = analyze(capture, params, bin_width=args.bin_width, align=align)
    except (NexusFormatError, MarkerError, MetricsError, BagError, RobotFileError,
            OSError) as exc:
        print(f'analyze: error: {exc}', file=sys.stderr)
        return 2
    out = args.out or args.input.parent / f'{args.input.stem}_analysis'
    files = write_all(analysis, out, plots=not args.no_plots)
    print(format_table(analysis), end='')
    print(format_summary(analysis), end='')
    print('wrote ' + ', '.join(str(f) for f in files))
    return 0


if __name__ == '__main__':
    sys.exit(main())
