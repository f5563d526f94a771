"""``demo``: climb to a goal around an obstacle on the simulated robot, record it, analyse it.

Every step is one of the project's own tools, printed as the command a user would type:
bringup (sim backend + mocap + gait + recorder), enable the motors, ``steer --goal ...
--obstacle ...``, stop (motors off first), ``analyze BAG``, then the demo's plots and summary.
"""
from __future__ import annotations

import argparse
import datetime
import math
import pathlib
import shlex
import subprocess
import sys
import time

from trident_bringup.backend_check import BackendBusy, HostClaim, PeerCheck
from trident_bringup.bringup_cli import RECORDER_WAIT, disable_motors, start_checked, watch_peers
from trident_bringup.demo_report import plot_jumps, plot_path, read_digest, summary_text
from trident_bringup.description import (
    Backend,
    BringupOptions,
    DescriptionError,
    describe,
    published_topics,
    with_backend_token,
)
from trident_bringup.launcher import Bringup, LaunchError, executable_path
from trident_bringup.motors import MotorCommandError, set_motors
from trident_bringup.readiness import wait_for_subscriber
from trident_gait.commander import CommanderError, TridentCommander, describe_result
from trident_gait.progress import Progress

GOAL = (0.0, 0.40)  # [m] wall frame: 40 cm straight up ...
OBSTACLE = (-0.06, 0.12, 0.06, 0.22)  # [m] ... with a 12 cm x 10 cm block in the way
TOLERANCE = 0.05  # [m], gait_node's default
REAL_TIME_FACTOR = 2.0  # sim seconds per wall second: keeps the demo well under 2 minutes
STEER_TIMEOUT = 80.0  # [s] wall


def build_parser() -> argparse.ArgumentParser:
    """Return the command-line parser of ``demo``."""
    p = argparse.ArgumentParser(prog='demo', description=__doc__.split('\n\n')[0])
    p.add_argument('--out', type=pathlib.Path, default=None,
                   help='output folder (default out/demo-<timestamp>)')
    p.add_argument('--goal', nargs=2, type=float, default=GOAL, metavar=('X', 'Y'),
                   help='goal [m], wall frame')
    p.add_argument('--obstacle', nargs=4, type=float, action='append', default=None,
                   metavar=('X0', 'Y0', 'X1', 'Y1'), help='obstacle [m], wall frame; repeatable')
    p.add_argument('--no-obstacle', action='store_true', help='climb straight to the goal')
    p.add_argument('--tolerance', type=float, default=TOLERANCE, help='goal tolerance [m]')
    p.add_argument('--real-time-factor', type=float, default=REAL_TIME_FACTOR,
                   help='sim speed (sim seconds per wall second)')
    p.add_argument('--timeout', type=float, default=STEER_TIMEOUT, help='steer timeout [s]')
    return p


def say(text: str) -> None:
    """Print a demo step."""
    print(text, flush=True)


def run_tool(package: str, executable: str, args: list[str], log: pathlib.Path) -> tuple[
        int, list[str]]:
    """Run a project tool, echoing and logging its output; return (exit code, lines)."""
    say(f'$ ros2 run {package} {executable} {shlex.join(args)}')
    cmd = [sys.executable, str(executable_path(package, executable)), *args]
    lines: list[str] = []
    with log.open('w') as out, subprocess.Popen(cmd, stdout=subprocess.PIPE,
                                                stderr=subprocess.STDOUT, text=True) as proc:
        for line in proc.stdout:
            print('  ' + line, end='', flush=True)
            out.write(line)
            lines.append(line.rstrip('\n'))
    return proc.returncode, lines


def pulse_steps(feedback: list) -> list[tuple[tuple[float, float], ...]]:
    """Return (start, measured end, planned end) [m] of each measured pulse from feedback.

    The measured end is the head pose the feedback carries when the pulse's jump has just been
    measured; the start is that minus the measured step, the planned end the start plus the step
    the planner predicted for the pulse (NaN when it gave none).
    """
    steps, seen = [], 0
    for fb in feedback:
        if fb.pulses_measured <= seen or not math.isfinite(fb.last_dx):
            continue
        seen = fb.pulses_measured
        p = fb.head_pose.pose.position
        start = (p.x - fb.last_dx, p.y - fb.last_dy)
        steps.append((start, (p.x, p.y), (start[0] + fb.planned_dx, start[1] + fb.planned_dy)))
    return steps


def steer(ns: argparse.Namespace, obstacles: list, log: pathlib.Path,
          feedback: list | None = None) -> tuple[int, list[str]]:
    """Steer with the library the ``steer`` CLI is built on; read the result from the action."""
    steer_args = ['--goal', f'{ns.goal[0]:g}', f'{ns.goal[1]:g}', '--tolerance',
                  f'{ns.tolerance:g}', '--timeout', f'{ns.timeout:g}']
    for o in obstacles:
        steer_args += ['--obstacle', *(f'{v:g}' for v in o)]
    say(f'$ ros2 run trident_gait steer {shlex.join(steer_args)}')
    lines: list[str] = []

    def echo(line: str) -> None:
        print('  ' + line, flush=True)
        lines.append(line)

    commander = TridentCommander('trident_demo')
    progress = Progress(echo, None, time.monotonic)  # one line per pulse, stalls

    def on_feedback(fb: object) -> None:
        progress.feedback(fb)
        if feedback is not None:
            feedback.append(fb)

    try:
        if not commander.wait_until_ready(30.0) or not commander.steer_to(
                ns.goal[0], ns.goal[1], tolerance=ns.tolerance,
                obstacles=[tuple(o) for o in obstacles], timeout=30.0,
                on_feedback=on_feedback):
            echo('steer: the gait node did not take the goal')
            return 2, lines
        result = commander.wait(ns.timeout)
        progress.close()
        if result is None:
            canceled = commander.cancel()
            echo(f'steer: timed out after {ns.timeout:g} s'
                 + (f'; canceled: {canceled.message}' if canceled is not None else ''))
            return 3, lines
        echo(f'steer: {describe_result(result)}')
        return (0 if result.reached else 1), lines
    except CommanderError as err:
        echo(f'steer: {err}')
        return 2, lines
    finally:
        commander.destroy()
        log.write_text('\n'.join(lines) + '\n')


def main(args: list[str] | None = None) -> int:
    """Run the demo; return 0 when the goal was reached and everything was written."""
    ns = build_parser().parse_args(sys.argv[1:] if args is None else args)
    started = time.monotonic()
    out = ns.out or pathlib.Path('out') / datetime.datetime.now().strftime('demo-%Y%m%d-%H%M%S')
    obstacles = [] if ns.no_obstacle else (ns.obstacle or [OBSTACLE])
    bag = out / 'bag'
    out.mkdir(parents=True, exist_ok=True)
    options = BringupOptions(backend=Backend.SIM, record=True, bag=str(bag),
                             real_time_factor=ns.real_time_factor)
    try:
        specs = describe(options)
    except DescriptionError as exc:
        print(f'demo: {exc}', file=sys.stderr)
        return 2
    claim = HostClaim()  # held until the demo ends
    try:
        claim.acquire()
    except BackendBusy as exc:
        print(f'demo: {exc}', file=sys.stderr)
        return 1
    say(f'== 1. bringup (logs in {out / "logs"})')
    say(f'$ ros2 run trident_bringup bringup --backend sim --record --bag {bag} '
        f'--real-time-factor {ns.real_time_factor:g}')
    peers = PeerCheck()  # first: its discovery window starts before any process
    bringup = Bringup(with_backend_token(specs, peers.token), log_dir=out / 'logs',
                      disable_motors=disable_motors,
                      report=lambda text: say('  ' + text))
    steer_code, steer_lines = 1, []
    feedback: list = []
    try:
        start_checked(bringup, peers)  # returns once no other backend serves trident/enable
        missing = wait_for_subscriber('trident_recorder', published_topics(options),
                                      RECORDER_WAIT)
        say(f'  warning: the recorder is not yet on {", ".join(missing)}' if missing
            else '  recorder subscribed to every topic of the node set')
        watch_peers(peers, bringup, lambda text: say('  ' + text))  # one appeared meanwhile?
        say('== 2. enable the motors')
        say("$ ros2 service call /trident/enable std_srvs/srv/SetBool '{data: true}'")
        say('  ' + set_motors(True, timeout=30.0))
        say('== 3. steer to the goal around the obstacle')
        steer_code, steer_lines = steer(ns, obstacles, out / 'steer.log', feedback)
        watch_peers(peers, bringup, lambda text: say('  ' + text))
    except BackendBusy as exc:  # our nodes are already stopped, without a disable
        print(f'demo: {exc}', file=sys.stderr)
        return 1
    except (LaunchError, MotorCommandError) as exc:
        print(f'demo: {exc}', file=sys.stderr)
    except KeyboardInterrupt:
        print('demo: interrupted', file=sys.stderr)
    finally:
        say('== 4. stop: motors off first, then the nodes, the recorder last')
        bringup.stop()
        peers.close()
    if not (bag / 'metadata.yaml').is_file():
        print(f'demo: no complete bag in {bag}; try: ros2 run trident_bringup record '
              f'--recover {bag}', file=sys.stderr)
        return 1
    say('== 5. analyse the bag')
    analyze_code, _ = run_tool('trident_mocap', 'analyze', [str(bag), '--out',
                                                            str(out / 'analysis')],
                               out / 'analyze.log')
    say('== 6. plots and summary')
    digest = read_digest(bag)
    plot_path(digest, ns.goal, obstacles, ns.tolerance, out / 'head_path.png',
              pulse_steps(feedback))
    plot_jumps(digest, out / 'jumps.png')
    result = steer_lines[-1] if steer_lines else 'steer produced no result'
    summary = summary_text(digest, goal=ns.goal, obstacles=obstacles, steer_line=result,
                           steer_code=steer_code, wall_time=time.monotonic() - started,
                           real_time_factor=ns.real_time_factor)
    (out / 'summary.md').write_text(summary)
    say(summary)
    say(f'wrote {out}: bag/, head_path.png, jumps.png, summary.md, analysis/, logs/')
    return 0 if steer_code == 0 and analyze_code == 0 else 1
