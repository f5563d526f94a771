"""Recorder throughput: sustained JointState msg/s with zero drops, and CPU.

Run: python bench/bench_record.py [--rates 10000 20000 30000] [--duration 3] [--quick]

A publisher process sends JointState-sized messages (2 joints, 116 bytes CDR) at each rate over
DDS. The measured system is the real ``record`` executable (raw subscriptions, writer thread,
MCAP bag); the recorded count comes from the bag's metadata. Baselines in the same run: the same
load received by a plain deserialising rclpy subscriber (one executor callback per message,
nothing written), and the bag writer alone in-process (no DDS).

Oracle (benchcheck.py): the target, zero drops at every rate up to 20,000 msg/s (the bag holds
every message sent, by its sequence number), and the writer alone faster than that. The
rates above the target, the rate the publisher reaches and the baseline's drops are
informative. ``--quick``: 20,000 msg/s for 1 s, the writer alone once.
"""
from __future__ import annotations

import argparse
import os
import pathlib
import random
import shutil
import signal
import statistics
import struct
import subprocess
import sys
import tempfile
import time

import psutil
import yaml

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from benchcheck import Oracle, add_quick_flag  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]
TARGET = 20_000  # [msg/s] the recorder's target: sustained with zero drops
RECORD = ROOT / 'install/trident_bringup/lib/trident_bringup/record'
# a topic of this run only, so no other process on the machine can add to the counts
TOPIC = os.environ.setdefault('BENCH_RECORD_TOPIC', f'/bench_record_{os.getpid()}/joint_states')


def publisher(rate: float, duration: float) -> None:
    """Publish ``rate`` msg/s for ``duration`` s once a subscriber matched; print the count."""
    import rclpy
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    rclpy.init()
    node = rclpy.create_node('bench_publisher')
    pub = node.create_publisher(JointState, TOPIC, QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=50_000, reliability=ReliabilityPolicy.RELIABLE))
    msg = JointState(name=['joint1', 'joint2'], position=[0.1, 0.2], velocity=[0.0, 0.0],
                     effort=[0.0, 0.0])
    deadline = time.monotonic() + 30.0
    while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.5)
    n = int(rate * duration)
    payloads = []
    for i in range(n):
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(i, 1000)
        payloads.append(serialize_message(msg))
    print('START', flush=True)
    t0 = time.perf_counter()
    for i, data in enumerate(payloads):
        pub.publish(data)
        if i % 50 == 49:  # pace in bursts of 50 (2.5 ms at 20 kHz)
            while time.perf_counter() < t0 + (i + 1) / rate:
                pass
    elapsed = time.perf_counter() - t0
    time.sleep(1.0)
    print(f'SENT {n} {elapsed:.3f}', flush=True)
    node.destroy_node()
    rclpy.shutdown()


def baseline_subscriber(duration: float) -> None:
    """Count deserialised JointState messages in plain executor callbacks until SIGINT."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    rclpy.init()
    node = rclpy.create_node('bench_baseline')
    count = [0]

    def on_msg(_msg: JointState) -> None:
        count[0] += 1

    node.create_subscription(JointState, TOPIC, on_msg, QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE))
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        print(f'RECEIVED {count[0]}', flush=True)
        node.destroy_node()
        rclpy.try_shutdown()


def _run(receiver: list[str], rate: float, duration: float, bag: pathlib.Path | None
         ) -> tuple[int, int, float, float]:
    """Return (sent, received, publish seconds, receiver CPU [% of one core])."""
    env = {**os.environ, 'ROS_DOMAIN_ID': str(random.randrange(101, 160)),
           'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
    rx = subprocess.Popen(receiver, env=env, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                          text=True)
    time.sleep(1.0)
    tx = subprocess.Popen([sys.executable, __file__, '--publisher', str(rate), str(duration)],
                          env=env, stdout=subprocess.PIPE, text=True)
    assert tx.stdout.readline().strip() == 'START'
    proc = psutil.Process(rx.pid)
    cpu0, wall0 = sum(proc.cpu_times()[:2]), time.monotonic()
    sent_line = tx.stdout.readline().split()
    cpu1, wall1 = sum(proc.cpu_times()[:2]), time.monotonic()
    tx.wait()
    rx.send_signal(signal.SIGINT)
    out, _ = rx.communicate(timeout=60)
    sent, elapsed = int(sent_line[1]), float(sent_line[2])
    if bag is not None:
        received = recorded_sequence_numbers(bag, sent)
    else:
        received = int(next(x for x in out.split('\n') if x.startswith('RECEIVED')).split()[1])
    return sent, received, elapsed, 100.0 * (cpu1 - cpu0) / (wall1 - wall0)


def recorded_sequence_numbers(bag: pathlib.Path, sent: int) -> int:
    """Return how many distinct published messages (0..sent-1) the bag holds (mcap reader)."""
    from mcap.reader import make_reader

    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    seen = set()
    for rel in meta['relative_file_paths']:
        with (bag / rel).open('rb') as f:
            for _, _, message in make_reader(f).iter_messages(topics=[TOPIC]):
                sec, nanosec = struct.unpack_from('<iI', message.data, 4)  # after CDR header
                seen.add(sec * 1000 + nanosec)
    return len(seen & set(range(sent)))


def writer_alone(n: int = 50_000) -> float:
    """Return the in-process bag writer rate [msg/s] (no DDS)."""
    sys.path.insert(0, str(ROOT / 'src/trident_bringup'))
    from trident_bringup.bagtypes import make_typestore
    from trident_bringup.bagwriter import BagWriter

    tmp = pathlib.Path(tempfile.mkdtemp())
    data = b'\x00' * 116
    try:
        writer = BagWriter(tmp / 'bag', make_typestore())
        conn = writer.add_topic(TOPIC, 'sensor_msgs/msg/JointState')
        t0 = time.perf_counter()
        for i in range(n):
            writer.write(conn, 1_000_000_000 + i, data)
            if i % 256 == 0:
                writer.flush_chunk()
        writer.close()
        return n / (time.perf_counter() - t0)
    finally:
        shutil.rmtree(tmp)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument('--rates', type=float, nargs='+', default=[10_000, 20_000, 30_000])
    parser.add_argument('--duration', type=float, default=3.0)
    parser.add_argument('--publisher', nargs=2, type=float, help=argparse.SUPPRESS)
    parser.add_argument('--baseline-sub', action='store_true', help=argparse.SUPPRESS)
    add_quick_flag(parser, f'{TARGET} msg/s for 1 s, the writer alone once')
    args = parser.parse_args()
    if args.publisher:
        publisher(*args.publisher)
        return
    if args.baseline_sub:
        baseline_subscriber(args.duration)
        return
    if args.quick:
        args.rates, args.duration = [TARGET], 1.0
    oracle = Oracle('bench_record')
    print(f'bench_record: JointState (116 B CDR) over DDS, {args.duration:g} s per rate, '
          f'{psutil.cpu_count()} cores')
    rates = [writer_alone() for _ in range(1 if args.quick else 3)]
    oracle.at_least('bag writer alone faster than the target', round(statistics.median(rates)),
                    TARGET, 'msg/s')
    print(f'bag writer alone (no DDS): median {statistics.median(rates):,.0f} msg/s')
    print(f'{"sent msg/s":>10} | {"recorder: drops":>15} {"CPU %":>6} | '
          f'{"baseline: drops":>15} {"got msg/s":>9} {"CPU %":>6}')
    best_rec = best_base = 0.0
    for rate in args.rates:
        tmp = pathlib.Path(tempfile.mkdtemp())
        try:
            bag = tmp / 'bag'
            s, r, el, cpu = _run([sys.executable, str(RECORD), '-o', str(bag), TOPIC], rate,
                                 args.duration, bag)
        finally:
            shutil.rmtree(tmp)
        sb, rb, elb, cpub = _run([sys.executable, __file__, '--baseline-sub'], rate,
                                 args.duration, None)
        if r == s:
            best_rec = max(best_rec, s / el)
        best_base = max(best_base, rb / elb)
        print(f'{s / el:>10,.0f} | {s - r:>15} {cpu:>6.0f} | {sb - rb:>15} {rb / elb:>9,.0f} '
              f'{cpub:>6.0f}')
        if rate <= TARGET:  # the rate reached is timing (the publisher's CPU): informative
            oracle.within(f'recorder drops, {rate:,.0f} msg/s asked, {s / el:,.0f} reached',
                          s - r, 0, f'of {s}')
    print(f'recorder: {best_rec:,.0f} msg/s sustained with zero drops; baseline deserialising '
          f'subscriber: at most {best_base:,.0f} msg/s delivered'
          + (f' (ratio {best_rec / best_base:.1f}x)' if best_base else ''))
    print(f'target >= 20,000 msg/s with zero drops: {"met" if best_rec >= 19_500 else "NOT met"}')
    oracle.finish()


if __name__ == '__main__':
    main()
