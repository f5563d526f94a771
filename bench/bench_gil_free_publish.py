"""How much another Python thread runs while a publish is inside DDS: rclpy vs GilFreePublisher.

The driver's heartbeat comes from its executor thread while the reader thread publishes
telemetry. rclpy's ``Publisher.publish`` holds the GIL inside ``rcl_publish``, so a write that
waits in Fast DDS stops every thread; ``trident_common_ros.gil_free.GilFreePublisher`` makes
the same call through ctypes with the GIL released. A watcher thread counts loop iterations
while the main thread publishes; a message large enough for DDS to spend milliseconds on it
stands in for a write that waits. Baseline: the watcher's rate while the main thread sleeps
(the GIL free the whole time). Also the per-message cost of both paths for the driver's own
JointState (the 1 kHz path), so the change is seen not to cost CPU.

Oracle (benchcheck.py): a subscriber receives the same JointState from both paths, and the
watcher runs more during a GilFreePublisher publish than during an rclpy one (the ratio fails
only below 1x). The per-message costs are informative.

    python bench/bench_gil_free_publish.py [--mb 20] [--rounds 7] [--small 20000] [--quick]
"""
from __future__ import annotations

import argparse
import math
import os
import pathlib
import statistics
import sys
import threading
import time

import rclpy
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import UInt8MultiArray

from trident_common_ros import qos
from trident_common_ros.gil_free import GilFreePublisher

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from benchcheck import Oracle, add_quick_flag  # noqa: E402


class Watcher:
    """A thread counting loop iterations: its rate is how much of the GIL it gets."""

    def __init__(self) -> None:
        self.count = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run)

    def _run(self) -> None:
        while not self._stop.is_set():
            self.count += 1

    def __enter__(self) -> Watcher:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()

    def rate_during(self, action) -> tuple[float, float]:
        """Return (watcher iterations per ms, duration [ms]) while ``action()`` runs."""
        c0, t0 = self.count, time.perf_counter()
        action()
        dt = time.perf_counter() - t0
        return (self.count - c0) / (dt * 1e3), dt * 1e3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--mb', type=float, default=20.0, help='large message size [MB]')
    parser.add_argument('--rounds', type=int, default=7)
    parser.add_argument('--small', type=int, default=20000, help='JointStates per cost run')
    add_quick_flag(parser, '3 rounds, 2000 JointStates per cost run')
    args = parser.parse_args()
    if args.quick:
        args.rounds, args.small = 3, 2000
    oracle = Oracle('bench_gil_free_publish')
    os.environ.setdefault('ROS_DOMAIN_ID', '97')
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    rclpy.init()
    node = rclpy.create_node('bench_gil_free_publish')
    big = node.create_publisher(UInt8MultiArray, 'bench/big', qos.COMMAND)
    big_free = GilFreePublisher(big)
    data = serialize_message(UInt8MultiArray(data=bytes(int(args.mb * 1e6))))
    rows: dict[str, list[tuple[float, float]]] = {'baseline (sleep)': [], 'rclpy publish': [],
                                                   'GilFreePublisher': []}
    with Watcher() as watcher:
        for _ in range(args.rounds):  # interleaved: the machine's load changes alike for all
            for name, action in (('baseline (sleep)', lambda: time.sleep(0.02)),
                                 ('rclpy publish', lambda: big.publish(data)),
                                 ('GilFreePublisher', lambda: big_free.publish_cdr(data))):
                rows[name].append(watcher.rate_during(action))
    base = statistics.median(r for r, _ in rows['baseline (sleep)'])
    print(f'watcher thread while a {args.mb:g} MB message is published (median of {args.rounds}):')
    rates = {}
    for name, values in rows.items():
        rate = rates[name] = statistics.median(r for r, _ in values)
        took = statistics.median(d for _, d in values)
        print(f'  {name:18s} {rate:8.1f} iterations/ms  ({rate / base:5.2f} x baseline), '
              f'call {took:6.1f} ms')

    joint = node.create_publisher(JointState, 'bench/joint_states', qos.TELEMETRY)
    joint_free = GilFreePublisher(joint)
    cdr = serialize_message(JointState(name=['joint1', 'joint2'], position=[0.1, 0.2],
                                       velocity=[0.3, 0.4], effort=[0.5, 0.6]))
    costs: dict[str, list[float]] = {'rclpy publish(bytes)': [], 'GilFreePublisher': []}
    for _ in range(args.rounds):
        for name, publish in (('rclpy publish(bytes)', joint.publish),
                              ('GilFreePublisher', joint_free.publish_cdr)):
            t0 = time.perf_counter()
            for _ in range(args.small):
                publish(cdr)
            costs[name].append((time.perf_counter() - t0) / args.small * 1e6)
    held = rates['rclpy publish']  # 0 when rclpy held the GIL for the whole call
    oracle.ratio('watcher during GilFreePublisher / during rclpy publish',
                 rates['GilFreePublisher'] / held if held > 0 else math.inf)
    ref = statistics.median(costs['rclpy publish(bytes)'])
    print(f'one pre-serialised JointState, no subscriber (median of {args.rounds} x '
          f'{args.small}):')
    for name, values in costs.items():
        us = statistics.median(values)
        print(f'  {name:22s} {us:6.2f} us  ({us / ref:4.2f} x rclpy)')
    delivered = deliveries(node, joint, joint_free, cdr)
    oracle.check('a subscriber gets the same JointState from both paths',
                 delivered == [cdr, cdr], f'{len(delivered)} of 2 delivered'
                 + ('' if all(d == cdr for d in delivered) else ', bytes differ'))
    node.destroy_node()
    rclpy.shutdown()
    oracle.finish()


def deliveries(node, joint, joint_free, cdr: bytes) -> list[bytes]:
    """Publish ``cdr`` once by rclpy and once by GilFreePublisher; return what arrived."""
    from rclpy.executors import SingleThreadedExecutor

    got: list[bytes] = []
    node.create_subscription(JointState, 'bench/joint_states', got.append, qos.TELEMETRY,
                             raw=True)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    deadline = time.monotonic() + 10.0
    while joint.get_subscription_count() == 0 and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    for publish in (joint.publish, joint_free.publish_cdr):
        n = len(got)
        publish(cdr)
        deadline = time.monotonic() + 5.0
        while len(got) == n and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
    executor.remove_node(node)
    return got


if __name__ == '__main__':
    main()
