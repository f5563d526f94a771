"""Per-process CPU of the bringups, beside the floor: what receiving the streams alone costs.

Each condition starts the real ``bringup`` CLI (``ros2 run trident_bringup bringup``) as a user
would, waits until it runs, and measures every process of it with psutil's CPU times over a
window: the bringup itself, each node, the recorder. Beside it, in the same window, runs the
*floor*: a separate rclpy process whose node does nothing but receive the streams a naive
consumer would take (``/joint_states``, ``/trident/motor_state``, ``/trident/mocap/markers``,
``/trident/head_pose``) on the stock executor. After the CPU window a probe measures the rate
of every topic (not during it: a probe's subscriptions load the publishers), and the table gives
for each node the messages per second its subscriptions receive, and its wake-ups per second
(voluntary context switches of all its threads, from /proc).

    python bench/bench_bringup_cpu.py                 # every condition, 20 s windows
    python bench/bench_bringup_cpu.py --quick         # idle and steering at rtf 1, 6 s windows
    python bench/bench_bringup_cpu.py --only idle-1 emulator

Budgets (docs/contract.md#what-each-node-receives): the sim bringup idle <= 30 % of one core,
steering <= 45 %; gait_node <= 3 % idle, <= 6 % steering; mocap_node <= 12 %; state_publisher and
visualizer <= 4 % each; ``make demo``'s processes (rtf 2, recording) <= 80 %. CPU shares are
timing figures: printed, never a failed check. The oracle checks what must hold on any machine:
every process of the bringup is up for the whole window, each node receives its streams at the
contract's rates (a node that stopped receiving would look cheap), and the steering condition
sends pulses.
"""
from __future__ import annotations

import argparse
from collections.abc import Sequence
from dataclasses import dataclass, field
import os
import pathlib
import random
import signal
import statistics
import struct
import subprocess
import sys
import textwrap
import threading
import time

import psutil

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from benchcheck import Oracle, add_quick_flag  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]
START_TIMEOUT = 90.0  # [s] for the bringup to report it runs
SETTLE = 3.0  # [s] after that, before the window (discovery, first goal)
FLOOR_TOPICS = ('joint_states', 'trident/motor_state', 'trident/mocap/markers',
                'trident/head_pose')
NODE_PROCESSES = ('sim_node', 'driver_node', 'teensy_emulator', 'gait_node', 'mocap_node',
                  'state_publisher', 'visualizer', 'record')
BUDGETS = {  # [% of one core] issue budgets, shown beside the figures
    'gait_node': (3.0, 6.0), 'mocap_node': (12.0, 12.0), 'state_publisher': (4.0, 4.0),
    'visualizer': (4.0, 4.0)}
TOTAL_BUDGET = {'idle': 30.0, 'steer': 45.0, 'demo': 80.0}


@dataclass(frozen=True)
class Condition:
    """One bringup to measure."""

    key: str
    label: str
    backend: str = 'sim'
    rtf: float = 1.0
    record: bool = False
    steer: bool = False
    kind: str = 'idle'  # idle | steer | demo: which total budget applies
    telemetry_rate: float = 200.0  # [Hz] the backend's


CONDITIONS = [
    Condition('idle-1', 'sim idle, motors disabled, rtf 1'),
    Condition('steer-1', 'sim steering, rtf 1', steer=True, kind='steer'),
    Condition('record-1', 'sim steering and recording, rtf 1', steer=True, record=True,
              kind='steer'),
    Condition('idle-2', 'sim idle, motors disabled, rtf 2', rtf=2.0),
    Condition('steer-2', 'sim steering, rtf 2', rtf=2.0, steer=True, kind='steer'),
    Condition('record-2', 'sim steering and recording, rtf 2 (as make demo)', rtf=2.0,
              steer=True, record=True, kind='demo'),
    Condition('emulator', 'emulator idle, driver_node at 1 kHz', backend='emulator',
              telemetry_rate=1000.0),
]
QUICK = ('idle-1', 'steer-1')

FLOOR_SCRIPT = textwrap.dedent("""
    import sys
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from geometry_msgs.msg import PoseStamped
    from sensor_msgs.msg import JointState
    from trident_common_ros import qos
    from trident_msgs.msg import MarkerSet, MotorState
    rclpy.init()
    node = rclpy.create_node('bench_floor')
    types = {'joint_states': JointState, 'trident/motor_state': MotorState,
             'trident/mocap/markers': MarkerSet, 'trident/head_pose': PoseStamped}
    for topic in sys.argv[1:]:
        node.create_subscription(types[topic], topic, lambda _msg: None, qos.TELEMETRY)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass  # SIGINT, or the context shut down by rclpy's own signal handler
""")


@dataclass
class ProcessFigures:
    """One process over the window."""

    name: str
    cpu: float  # [% of one core]
    wakes: float  # [1/s] voluntary context switches, all threads
    received: float = float('nan')  # [msg/s] by its subscriptions
    topics: list[str] = field(default_factory=list)


@dataclass
class Result:
    """One condition."""

    cond: Condition
    rows: list[ProcessFigures]
    floor: ProcessFigures
    rates: dict[str, float]
    telemetry: float  # [Hz of stamps] of /joint_states
    pulses: int
    problems: list[str]

    @property
    def total(self) -> float:
        """Return the CPU of every process of the bringup [% of one core]."""
        return sum(r.cpu for r in self.rows)


def env() -> dict[str, str]:
    """Return the environment of the bench's processes: its own domain, localhost only."""
    e = dict(os.environ)
    e.setdefault('ROS_DOMAIN_ID', str(random.Random().randrange(101, 200)))
    e.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    return e


def process_name(proc: psutil.Process) -> str:
    """Return which part of the stack ``proc`` is (its executable or the bringup)."""
    try:
        cmd = proc.cmdline()
    except psutil.Error:
        return '?'
    for part in cmd:
        base = os.path.basename(part)
        if base in NODE_PROCESSES:
            return base
    return 'bringup' if any(os.path.basename(p) == 'bringup' for p in cmd) else \
        os.path.basename(cmd[0]) if cmd else '?'


def cpu_and_wakes(procs: dict[str, psutil.Process]) -> dict[str, tuple[float, int]]:
    """Return (CPU seconds, voluntary context switches) of each process, its threads summed."""
    out = {}
    for name, proc in procs.items():
        try:
            t = proc.cpu_times()
            switches = 0
            for task in pathlib.Path(f'/proc/{proc.pid}/task').iterdir():
                for line in (task / 'status').read_text().splitlines():
                    if line.startswith('voluntary_ctxt_switches'):
                        switches += int(line.split()[1])
            out[name] = (t.user + t.system, switches)
        except (psutil.Error, OSError):
            out[name] = (float('nan'), 0)
    return out


class Steerer(threading.Thread):
    """Steer goal after goal (up and sideways in turn) until stopped; count the pulses."""

    def __init__(self) -> None:
        super().__init__(daemon=True)
        self.stop = threading.Event()
        self.pulses = 0
        self.error = ''

    def run(self) -> None:
        from trident_gait.commander import CommanderError, TridentCommander
        commander = TridentCommander('bench_cpu_steer')
        try:
            if not commander.wait_until_ready(30.0) or commander.head(30.0) is None:
                self.error = 'gait_node or the head pose did not appear'
                return
            commander.enable_motors(True)
            side = 1.0
            while not self.stop.is_set():
                hx, hy = commander.head(5.0)
                if not commander.steer_to(hx + 0.12 * side, hy + 0.3, tolerance=0.05):
                    self.error = 'steer goal rejected'
                    return
                while not self.stop.is_set() and not commander.is_done(0.2):
                    pass
                if self.stop.is_set():
                    commander.cancel()
                    break
                self.pulses += commander.result().pulses
                side = -side
        except CommanderError as exc:
            self.error = str(exc)
        finally:
            commander.destroy()


def _stamp(data: bytes) -> float:
    """Return the header stamp [s] of a serialised message that starts with one."""
    sec, nanosec = struct.unpack_from('<iI', data, 4)  # after the 4-byte CDR encapsulation
    return sec + 1e-9 * nanosec


def topic_rates(seconds: float) -> tuple[dict[str, float], dict[str, list[str]], float]:
    """Return each topic's arrival rate [msg/s], each node's topics, and the telemetry rate.

    The arrival rates are what this probe received: under load a lower bound. The telemetry
    rate [Hz of stamps] is the median spacing of ``/joint_states``' stamps: it holds whatever
    the probe's own delays and losses.
    """
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from trident_bringup.msgclass import message_class as get_message

    rclpy.init()
    node = rclpy.create_node('bench_cpu_probe')
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        deadline = time.monotonic() + 3.0
        while time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
        counts: dict[str, int] = {}
        stamps: list[float] = []
        for topic, types in node.get_topic_names_and_types():
            if '/_action/' in topic:
                continue  # hidden: the action's own topics, a few per pulse
            counts[topic] = 0
            qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT)

            def count(msg: bytes, topic: str = topic) -> None:
                counts[topic] += 1
                if topic == '/joint_states':
                    stamps.append(_stamp(msg))
            if topic == '/joint_states':
                qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
            node.create_subscription(get_message(types[0]), topic, count, qos, raw=True)
        for _ in range(10):
            executor.spin_once(timeout_sec=0.05)
        for topic in counts:
            counts[topic] = 0
        stamps.clear()
        t0 = time.monotonic()
        while time.monotonic() - t0 < seconds:
            executor.spin_once(timeout_sec=0.05)
        elapsed = time.monotonic() - t0
        subs: dict[str, list[str]] = {}
        for name, ns in node.get_node_names_and_namespaces():
            if name.startswith('bench_cpu') or name.startswith('_'):
                continue
            topics = [t for t, _ in node.get_subscriber_names_and_types_by_node(name, ns)]
            subs[name] = topics
        # the median spacing of the stamps: a sample the starved probe lost does not count
        gaps = [b - a for a, b in zip(stamps, stamps[1:], strict=False) if b > a]
        telemetry = 1.0 / statistics.median(gaps) if gaps else 0.0
        return {t: c / elapsed for t, c in counts.items()}, subs, telemetry
    finally:
        node.destroy_node()
        rclpy.shutdown()


def run_condition(cond: Condition, window: float) -> Result:
    """Start the bringup of ``cond``, measure it, stop it."""
    e = env()
    args = ['ros2', 'run', 'trident_bringup', 'bringup', '--backend', cond.backend,
            '--real-time-factor', str(cond.rtf), '--telemetry-rate', str(cond.telemetry_rate)]
    if cond.record:
        bag = ROOT / 'out' / 'bench_cpu' / f'{cond.key}-{int(time.time())}'
        bag.parent.mkdir(parents=True, exist_ok=True)
        args += ['--record', '--bag', str(bag)]
    bringup = subprocess.Popen(args, env=e, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                               text=True)
    lines: list[str] = []
    ready = threading.Event()

    def read() -> None:
        for line in bringup.stdout:
            lines.append(line.rstrip())
            if 'bringup: running' in line:
                ready.set()
    threading.Thread(target=read, daemon=True).start()
    floor = steerer = None
    problems: list[str] = []
    try:
        if not ready.wait(START_TIMEOUT):
            raise RuntimeError(f'{cond.key}: the bringup did not come up:\n' +
                               '\n'.join(lines[-20:]))
        os.environ.update({k: e[k] for k in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE')})
        floor = subprocess.Popen([sys.executable, '-c', FLOOR_SCRIPT, *FLOOR_TOPICS], env=e)
        if cond.steer:
            steerer = Steerer()
            steerer.start()
        time.sleep(SETTLE)
        root = psutil.Process(bringup.pid)
        procs = {'bringup': root}
        for child in root.children(recursive=True):
            name = process_name(child)
            if name in NODE_PROCESSES or name == 'bringup':
                procs[name] = child
        procs_floor = {'floor': psutil.Process(floor.pid)}
        before = cpu_and_wakes(procs | procs_floor)
        pulses0 = steerer.pulses if steerer else 0
        t0 = time.monotonic()
        time.sleep(window)
        after = cpu_and_wakes(procs | procs_floor)
        elapsed = time.monotonic() - t0
        if steerer is not None and steerer.error:
            problems.append(f'{cond.key}: steering: {steerer.error}')
        for name, proc in procs.items():
            if not proc.is_running() or proc.status() == psutil.STATUS_ZOMBIE:
                problems.append(f'{cond.key}: {name} exited during the window')

        def figures(name: str) -> ProcessFigures:
            (c0, w0), (c1, w1) = before[name], after[name]
            return ProcessFigures(name, 100.0 * (c1 - c0) / elapsed, (w1 - w0) / elapsed)
        rows = [figures(n) for n in procs]
        floor_row = figures('floor')
        rates, subs, telemetry = topic_rates(min(window, 5.0))
        pulses = (steerer.pulses - pulses0) if steerer else 0
        if steerer is not None:
            steerer.stop.set()
            steerer.join(10.0)
            pulses = max(pulses, steerer.pulses - pulses0)
        node_of = {'record': 'trident_recorder'}
        for row in rows + [floor_row]:
            node = node_of.get(row.name, 'bench_floor' if row.name == 'floor' else row.name)
            row.topics = subs.get(node, [])
            if row.topics:
                row.received = sum(rates.get(t, 0.0) for t in row.topics)
        return Result(cond, rows, floor_row, rates, telemetry, pulses, problems)
    finally:
        if steerer is not None:
            steerer.stop.set()
        if floor is not None:
            floor.terminate()
            try:
                floor.wait(10)
            except subprocess.TimeoutExpired:
                floor.kill()
        bringup.send_signal(signal.SIGINT)
        try:
            bringup.wait(30)
        except subprocess.TimeoutExpired:
            bringup.kill()


def print_result(res: Result) -> None:
    """Print one condition's table."""
    kind = 0 if res.cond.kind == 'idle' else 1
    print(f'\n### {res.cond.label}' + (f' ({res.pulses} pulses in the window)'
                                        if res.cond.steer else ''))
    print('| process | CPU, % of one core | budget | msg/s received | wakes/s |')
    print('|---|---|---|---|---|')
    for r in sorted(res.rows, key=lambda r: -r.cpu):
        budget = BUDGETS.get(r.name)
        b = f'<= {budget[kind]:.0f}' if budget and res.cond.backend == 'sim' else ''
        print(f'| {r.name} | {r.cpu:.1f} | {b} | {r.received:.0f} | {r.wakes:.0f} |')
    total_budget = TOTAL_BUDGET.get(res.cond.kind) if res.cond.backend == 'sim' else None
    print(f'| **sum** | **{res.total:.1f}** | '
          + (f'<= {total_budget:.0f}' if total_budget else '') + ' | | |')
    f = res.floor
    print(f'| floor: no-op subscriber to {", ".join(FLOOR_TOPICS)} | {f.cpu:.1f} | | '
          f'{f.received:.0f} | {f.wakes:.0f} |')
    print(f'sum / floor: {res.total / f.cpu:.2f}x' if f.cpu > 0 else '')


def check(oracle: Oracle, res: Result) -> None:
    """The checks that hold on any machine (CPU shares are only printed)."""
    c = res.cond
    oracle.check(f'{c.key} up', not res.problems, '; '.join(res.problems) or
                 'every process ran the whole window')
    rates = {t.lstrip('/'): r for t, r in res.rates.items()}
    want = c.telemetry_rate
    oracle.check(f'{c.key} telemetry rate', abs(res.telemetry - want) <= 0.05 * want,
                 f'/joint_states {res.telemetry:.0f} Hz by its stamps (contract: {want:.0f})')
    batch = rates.get('trident/telemetry_batch', 0.0)
    # arrivals under load are a lower bound: a batch rate near the sample rate is what fails
    oracle.check(f'{c.key} batches', 0.0 < batch <= 60.0,
                 f'/trident/telemetry_batch {batch:.1f} msg/s received (about 20 expected, '
                 f'one per 50 ms, not one per sample)')
    if c.steer:
        oracle.at_least(f'{c.key} pulses', res.pulses, 1, 'pulses sent in the window')


def main(argv: Sequence[str] | None = None) -> int:
    """Run the conditions, print a table each, check the oracle."""
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    add_quick_flag(p, f'{", ".join(QUICK)} only, 6 s windows')
    p.add_argument('--window', type=float, default=20.0, help='measurement window [s]')
    p.add_argument('--only', nargs='*', default=None, metavar='KEY',
                   help='conditions: ' + ', '.join(c.key for c in CONDITIONS))
    ns = p.parse_args(argv)
    keys = ns.only if ns.only is not None else QUICK if ns.quick else [c.key for c in CONDITIONS]
    unknown = set(keys) - {c.key for c in CONDITIONS}
    if unknown:
        p.error(f'unknown condition(s): {", ".join(sorted(unknown))}')
    window = 6.0 if ns.quick else ns.window
    oracle = Oracle('bench_bringup_cpu')
    results = []
    for cond in CONDITIONS:
        if cond.key not in keys:
            continue
        res = run_condition(cond, window)
        print_result(res)
        check(oracle, res)
        results.append(res)
    if len(results) > 1:
        print('\nsums, % of one core: ' + ', '.join(f'{r.cond.key} {r.total:.1f}'
                                                    for r in results)
              + f'; floor median {statistics.median(r.floor.cpu for r in results):.1f}')
    oracle.finish()
    return 0


if __name__ == '__main__':
    sys.exit(main())
