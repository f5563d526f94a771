"""1 kHz telemetry through a pty: lost frames, write->JointState latency, driver CPU.

A writer process plays the firmware (answers HELLO with VERSION, then writes TELEMETRY at
--rate with count1 = frame index) on a real pty. Two readers are measured in the same run:

* baseline: a plain process reading the pty with pyserial + the Deframer (no ROS);
* driver: the real ``driver_node`` process, with a subscriber node in this process receiving
  /joint_states over DDS; the frame index is recovered from position[0].

Latency is from just before the writer's os.write to the reader's receipt (CLOCK_MONOTONIC is
shared by all processes). CPU is the reader process's user+system time over the window.
Targets (issue 4): 0 lost frames, p99 < 5 ms, driver CPU < 25 % of one core.

    python bench/bench_driver_telemetry.py [--seconds 60] [--rate 1000]
"""
from __future__ import annotations

import argparse
import math
import multiprocessing as mp
import os
import pathlib
import random
import signal
import struct
import subprocess
import sys
import tempfile
import time
import tty

import psutil

ROOT = pathlib.Path(__file__).resolve().parents[1]
POSITION0 = 52  # byte offset of JointState.position[0] (4-byte CDR header + 48), 2 joints
WARMUP = 2.0  # [s] after the first JointState, before the measured window opens


def writer(fd: int, rate: float, seconds: float, wait_hello: bool, conn) -> None:
    """Play the firmware: VERSION on HELLO, then TELEMETRY frames; send back write times."""
    import select

    from trident_driver.framing import Deframer
    from trident_driver.messages import Hello, Telemetry, Version, encode

    deframer = Deframer()
    os.set_blocking(fd, False)

    seq = 0

    def drain() -> bool:
        # Answer every HELLO, as the firmware does, so a re-handshake cannot end the run.
        nonlocal seq
        hello = False
        while select.select([fd], [], [], 0)[0]:
            try:
                data = os.read(fd, 4096)
            except BlockingIOError:
                break
            for packet in deframer.feed(data):
                if packet.msg_type == Hello.TYPE:
                    hello = True
                    os.write(fd, encode(Version(), seq))
                    seq = (seq + 1) & 0xFFFF
        return hello

    if wait_hello:
        os.write(fd, b'\x00')
        while not drain():
            time.sleep(0.001)
    n = int(rate * seconds)
    times = [0] * n
    period = 1.0 / rate
    start = time.monotonic() + 0.05
    for i in range(n):
        deadline = start + i * period
        delay = deadline - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        frame = encode(Telemetry(fw_time_us=(i * 1000) & 0xFFFFFFFF, count1=i, count2=-i,
                                 bus_voltage=11.0, flags=0x10), seq)
        seq = (seq + 1) & 0xFFFF
        times[i] = time.monotonic_ns()
        view = memoryview(frame)
        while view:  # non-blocking: a full pty buffer takes part of a frame, or none
            try:
                view = view[os.write(fd, view):]
            except BlockingIOError:
                select.select([], [fd], [], 0.1)
        if i % 50 == 0:
            drain()
    conn.send(times)
    conn.close()


def raw_reader(path: str, seconds: float, conn) -> None:
    """Baseline: pyserial + Deframer + decode, no ROS; send back (index, receive time)."""
    import serial

    from trident_driver.framing import Deframer
    from trident_driver.messages import Telemetry, decode

    port = serial.Serial(path, timeout=0.05)
    deframer = Deframer()
    got = []
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        data = port.read(port.in_waiting or 1)
        if not data:
            continue
        now = time.monotonic_ns()
        for packet in deframer.feed(data):
            message = decode(packet)
            if isinstance(message, Telemetry):
                got.append((message.count1, now))
    port.close()
    conn.send(got)
    conn.close()


def percentile(values: list[float], q: float) -> float:
    """Return the q-th percentile (nearest rank) of ``values``."""
    if not values:
        return math.nan
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, max(0, math.ceil(q / 100.0 * len(ordered)) - 1))]


def summarise(name: str, times: list[int], got: list[tuple[int, int]], window: tuple[int, int],
              cpu: float) -> dict[str, float]:
    """Return and print lost frames, latency percentiles and CPU for one reader."""
    lo, hi = window
    sent = set(range(lo, hi))
    received = {i: t for i, t in got if lo <= i < hi}
    latency = [(t - times[i]) / 1e6 for i, t in received.items()]
    out = {'frames': len(sent), 'lost': len(sent - set(received)),
           'p50': percentile(latency, 50), 'p99': percentile(latency, 99),
           'max': max(latency) if latency else math.nan, 'cpu': cpu}
    print(f'{name:>9}: {out["frames"]:6d} frames, lost {out["lost"]:5d}, latency p50 '
          f'{out["p50"]:6.3f} ms, p99 {out["p99"]:6.3f} ms, max {out["max"]:7.3f} ms, '
          f'CPU {out["cpu"]:5.1f} % of a core')
    return out


def cpu_percent(proc: psutil.Process, t0: float, c0: float) -> float:
    """Return the CPU use of ``proc`` since (wall t0, cpu c0) in % of one core."""
    c = proc.cpu_times()
    return 100.0 * (c.user + c.system - c0) / (time.monotonic() - t0)


def run_baseline(link: str, master: int, rate: float, seconds: float) -> dict[str, float]:
    """Measure the raw pyserial reader."""
    rx_parent, rx_child = mp.Pipe(duplex=False)
    tx_parent, tx_child = mp.Pipe(duplex=False)
    reader = mp.Process(target=raw_reader, args=(link, seconds + 1.0, rx_child))
    reader.start()
    time.sleep(0.5)
    proc = psutil.Process(reader.pid)
    c = proc.cpu_times()
    t0, c0 = time.monotonic(), c.user + c.system
    w = mp.Process(target=writer, args=(master, rate, seconds, False, tx_child))
    w.start()
    times = tx_parent.recv()
    cpu = cpu_percent(proc, t0, c0)
    got = rx_parent.recv()
    w.join()
    reader.join()
    return summarise('baseline', times, got, (int(rate * 0.2), len(times)), cpu)


def run_driver(link: str, master: int, rate: float, seconds: float,
               priority: int = 0) -> dict[str, float]:
    """Measure driver_node + a DDS subscriber."""
    from diagnostic_msgs.msg import DiagnosticArray
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState

    from trident_common import names
    from trident_common_ros import qos
    from trident_driver.messages import Version

    # the driver converts with the VERSION value, which travels as binary32
    scale = struct.unpack('<f', struct.pack('<f', Version().counts_per_rev))[0]
    exe = ROOT / 'install' / 'trident_driver' / 'lib' / 'trident_driver' / 'driver_node'
    driver = subprocess.Popen([sys.executable, str(exe), '--ros-args', '-p', f'port:={link}',
                               '-p', f'telemetry_rate:={rate}', '-p',
                               f'reader_priority:={priority}', '-p', 'link_timeout:=2.0',
                               '--log-level', 'warn'],
                              start_new_session=True)
    rclpy.init()
    node = rclpy.create_node('bench_telemetry')
    got: list[tuple[int, int]] = []
    stamped: list[tuple[int, int]] = []
    wall_offset = time.time_ns() - time.monotonic_ns()  # system clock -> CLOCK_MONOTONIC

    def on_joint(raw: bytes) -> None:
        # raw=True skips deserialisation so the subscriber keeps up at 1 kHz; position[0] sits
        # at a fixed CDR offset for the 2-joint message (checked against rclpy on the first).
        now = time.monotonic_ns()
        if not got:
            assert deserialize_message(raw, JointState).position[0] == \
                struct.unpack_from('<d', raw, POSITION0)[0]
        position = struct.unpack_from('<d', raw, POSITION0)[0]
        index = round(position * scale / (2.0 * math.pi))
        got.append((index, now))
        sec, nanosec = struct.unpack_from('<iI', raw, 4)  # header.stamp: the driver's receipt
        stamped.append((index, sec * 1_000_000_000 + nanosec - wall_offset))

    node.create_subscription(JointState, names.JOINT_STATES, on_joint, qos.TELEMETRY, raw=True)
    link: dict[str, str] = {}
    node.create_subscription(
        DiagnosticArray, names.DIAGNOSTICS,
        lambda m: link.update({kv.key: kv.value for s in m.status for kv in s.values}),
        qos.DIAGNOSTICS)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    if priority > 0:  # the subscriber (this thread) gets the same real-time class
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    tx_parent, tx_child = mp.Pipe(duplex=False)
    total = seconds + WARMUP + 3.0  # discovery and handshake happen inside the stream
    w = mp.Process(target=writer, args=(master, rate, total, True, tx_child))
    w.start()
    proc = psutil.Process(driver.pid)
    window_start = first = None
    window_end = 0
    threads: list[tuple[str, float]] = []
    subscriber_cpu = math.nan
    cpu = math.nan
    t0 = c0 = 0.0
    deadline = time.monotonic() + total + 20.0
    try:
        while time.monotonic() < deadline and w.is_alive():
            executor.spin_once(timeout_sec=0.05)
            if got and first is None:
                first = time.monotonic()
            if first is not None and window_start is None and time.monotonic() > first + WARMUP:
                window_start = got[-1][0] + 1
                c = proc.cpu_times()
                t0, c0 = time.monotonic(), c.user + c.system
                me0 = time.process_time()
                threads0 = dict(thread_cpu(driver.pid))
                window_end = window_start + int(rate * seconds)
            if (window_start is not None and math.isnan(cpu)
                    and (got[-1][0] >= window_end or time.monotonic() > t0 + seconds)):
                cpu = cpu_percent(proc, t0, c0)
                span = time.monotonic() - t0
                subscriber_cpu = 100.0 * (time.process_time() - me0) / span
                threads = sorted(((name, 100.0 * (sec - threads0.get(name, 0.0)) / span)
                                  for name, sec in thread_cpu(driver.pid)), key=lambda x: -x[1])
        times = tx_parent.recv()
        end = time.monotonic() + 0.5
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
    finally:
        w.join()
        driver.send_signal(signal.SIGINT)
        driver.wait(10)
        node.destroy_node()
        rclpy.try_shutdown()
    if window_start is None:
        print('driver: no JointState received', file=sys.stderr)
        sys.exit(1)
    if math.isnan(cpu):
        cpu = cpu_percent(proc, t0, c0) if proc.is_running() else math.nan
    result = summarise('driver', times, got, (window_start, window_end), cpu)
    gap = max(b - a for a, b in zip(times[window_start:window_end - 1],
                                    times[window_start + 1:window_end], strict=True)) / 1e6
    # A writer (firmware stand-in) starved for longer than link_timeout is a real link loss
    # for the driver, and the frames during the re-handshake are not published.
    print(f'   writer: longest gap between two frames {gap:.1f} ms (driver link_timeout 2 s)')
    # Split: write -> the driver's stamp (pty, reader thread) vs. stamp -> subscriber (DDS).
    summarise('  stamped', times, stamped, (window_start, window_end), cpu)
    # Frames the driver itself missed (pty/deframer) vs. frames lost between DDS endpoints.
    print('   driver link diagnostics: ' + ', '.join(
        f'{k} {link.get(k, "?")}' for k in ('sequence_gaps', 'crc_errors', 'cobs_errors',
                                            'length_errors', 'reader_scheduling')))
    print('   driver threads (% of a core): ' + ', '.join(
        f'{name} {pct:.1f}' for name, pct in threads[:5]))
    print(f'   subscriber (this process, rclpy executor): {subscriber_cpu:.1f} % of a core')
    return result


def thread_cpu(pid: int) -> list[tuple[str, float]]:
    """Return (thread name + id, user+system seconds) of ``pid``'s threads, busiest first."""
    tick = os.sysconf('SC_CLK_TCK')
    out = []
    for task in pathlib.Path(f'/proc/{pid}/task').iterdir():
        try:
            name = (task / 'comm').read_text().strip()
            fields = (task / 'stat').read_text().rsplit(')', 1)[1].split()
        except OSError:
            continue
        out.append((f'{name}/{task.name}', (int(fields[11]) + int(fields[12])) / tick))
    return sorted(out, key=lambda x: -x[1])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--seconds', type=float, default=60.0, help='measured window [s]')
    parser.add_argument('--rate', type=float, default=1000.0, help='telemetry rate [Hz]')
    parser.add_argument('--baseline-seconds', type=float, default=10.0)
    parser.add_argument('--reader-priority', type=int, default=0,
                        help='SCHED_FIFO priority for the driver reader thread (its '
                        'reader_priority) and this subscriber, 0 = normal scheduling')
    args = parser.parse_args()
    os.environ.setdefault('ROS_DOMAIN_ID', str(random.randrange(101, 200)))
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    master, slave = os.openpty()
    tty.setraw(slave)  # keep the slave open: readers come and go without EIO on the master
    with tempfile.TemporaryDirectory() as tmp:
        link = os.path.join(tmp, 'teensy')
        os.symlink(os.ttyname(slave), link)
        print(f'telemetry {args.rate:.0f} Hz through {os.ttyname(slave)}; window '
              f'{args.seconds:.0f} s (baseline {min(args.baseline_seconds, args.seconds):.0f} s)')
        base = run_baseline(link, master, args.rate, min(args.baseline_seconds, args.seconds))
        drv = run_driver(link, master, args.rate, args.seconds, args.reader_priority)
    print(f'driver/baseline: p50 x{drv["p50"] / base["p50"]:.1f}, '
          f'p99 x{drv["p99"] / base["p99"]:.1f}, CPU x{drv["cpu"] / max(base["cpu"], 1e-9):.1f}')
    ok = drv['lost'] == 0 and drv['p99'] < 5.0 and drv['cpu'] < 25.0
    print(f'targets (0 lost, p99 < 5 ms, CPU < 25 %): {"met" if ok else "NOT met"}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
