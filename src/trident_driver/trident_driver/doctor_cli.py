"""``ros2 run trident_driver doctor [--port PORT]``: check a Trident board before its first run.

The command line around :mod:`trident_driver.doctor`: finds the board (or takes ``--port``),
runs the checks, prints one line per check and writes the report file. Exit status 0 when no
check failed, 1 when one did, 2 when the doctor could not run (no port, bad arguments).
"""
from __future__ import annotations

import argparse
import pathlib
import sys
import time

from trident_driver.doctor import (
    DoctorError,
    EmulatorHand,
    PromptHand,
    candidate_ports,
    find_port,
    report_text,
    run_checks,
)

MOTOR_WARNING = ('--motors drives each motor briefly (a 15 deg pulse for 0.3 s). Lift the '
                 'robot off the wall, keep hands clear. Type yes to go on: ')


def build_parser() -> argparse.ArgumentParser:
    """Return the command-line parser of ``doctor``."""
    p = argparse.ArgumentParser(prog='doctor', description=__doc__.split('\n')[0])
    p.add_argument('--port', default='',
                   help='serial port of the board (default: the one port with Teensy USB ids)')
    p.add_argument('--list', action='store_true', help='list the candidate ports and exit')
    p.add_argument('--report', default='',
                   help='report file (default: trident_doctor_<date>-<time>.txt here)')
    p.add_argument('--min-build', type=int, default=0,
                   help='oldest acceptable firmware build (YYYYMMDD), 0 = any')
    p.add_argument('--no-hand', action='store_true',
                   help='skip the steps that move the joints by hand')
    p.add_argument('--emulator-hand', default='', metavar='CONTROL',
                   help="the emulator's control socket moves the joints instead of a person")
    p.add_argument('--motors', action='store_true',
                   help='also nudge each motor (asks for a confirmation)')
    p.add_argument('--yes', action='store_true', help='confirm --motors without asking')
    return p


def main(args: list[str] | None = None) -> int:
    """Run the doctor; return the exit status."""
    opts = build_parser().parse_args(args)
    if opts.list:
        for port in candidate_ports():
            print(port)
        return 0
    try:
        port = find_port(opts.port)
    except DoctorError as err:
        print(f'doctor: {err}', file=sys.stderr)
        return 2
    if opts.motors and not opts.yes:
        if input(MOTOR_WARNING).strip().lower() != 'yes':
            print('doctor: --motors not confirmed; stopping', file=sys.stderr)
            return 2
    hand = None
    if opts.emulator_hand:
        hand = EmulatorHand(opts.emulator_hand)
    elif not opts.no_hand:
        hand = PromptHand()
    print(f'doctor: checking the board on {port}', flush=True)
    try:
        doctor = run_checks(port, min_build=opts.min_build, hand=hand, motors=opts.motors,
                            echo=lambda line: print(line, flush=True))
    except (DoctorError, EOFError) as err:
        print(f'doctor: {err}', file=sys.stderr)
        return 2
    report = pathlib.Path(opts.report or time.strftime('trident_doctor_%Y%m%d-%H%M%S.txt'))
    report.write_text(report_text(doctor, port))
    verdict = ('FAILED: ' + ', '.join(doctor.faults())) if doctor.failed else 'all checks passed'
    print(f'doctor: {verdict}; report in {report}', flush=True)
    return 1 if doctor.failed else 0


if __name__ == '__main__':
    sys.exit(main())
