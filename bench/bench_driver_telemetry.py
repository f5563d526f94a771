"""1 kHz telemetry through a pty: lost frames, bytes-out->JointState latency, driver CPU.

A writer process plays the firmware on a pty it owns: it answers HELLO with VERSION, then writes
TELEMETRY at --rate (count1 = frame index, fw_time_us = the frame's deadline), paced by absolute
deadlines: when it wakes late it writes the overdue frames at twice the rate until it is on
schedule again (not at once: see writer()). It logs, per frame, the
deadline and the time right after os.write returned (the bytes are in the pty). Three readers
are measured in the same run, one after the other:

* baseline: a plain process reading the pty with pyserial + the Deframer (no ROS);
* publish floor: a process publishing the driver's two pre-serialised messages per frame
  (JointState + MotorState) at --rate with rclpy, to the same subscriber (DDS, no serial);
* driver: the real ``driver_node`` process, with a subscriber node in this process receiving
  /joint_states over DDS; the frame index is recovered from position[0].

Latency is from the end of the frame's write (publish for the floor) to the subscriber's
receipt: a writer that wakes late, which a firmware would not, delays the frame's write, not
its latency. The writer's lateness (end of write - deadline) is reported on its own, and so is
the latency from just *before* the write (an upper bound, which charges a write preempted
midway). CLOCK_MONOTONIC is shared by all processes. CPU is the reader process's user+system
time over the window. Targets (issue 15): 0 lost frames, p99 < 5 ms, driver CPU < 25 % of a core.

Oracle (benchcheck.py): the driver loses no frame of its window (and the window is not empty).
Latency and CPU are timing figures: printed against their targets, they never fail a run.

    python bench/bench_driver_telemetry.py [--seconds 60] [--rate 1000] [--read-interval 0]
    python bench/bench_driver_telemetry.py --quick   # window 10 s, baseline and floor 3 s
"""
from __future__ import annotations

import argparse
from array import array
import math
import multiprocessing as mp
import os
import pathlib
import random
import select
import signal
import struct
import subprocess
import sys
import tempfile
import time
import tty

import psutil

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from benchcheck import Oracle, add_quick_flag  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]
POSITION0 = 52  # byte offset of JointState.position[0] (4-byte CDR header + 48), 2 joints
WARMUP = 2.0  # [s] after the first JointState, before the measured window opens
SLOW_WRITE = 1e6  # [ns] a write that took longer than this was preempted inside it
# Children are spawned, not forked: the parent runs DDS threads once rclpy is up.
CTX = mp.get_context('spawn')


class WriterLog:
    """Per-frame times of one writer run [ns, CLOCK_MONOTONIC]."""

    def __init__(self, deadline: array, before: array, after: array) -> None:
        self.deadline = deadline  # when the frame was due (its firmware sample time)
        self.before = before  # just before its os.write
        self.after = after  # right after the last os.write of the frame returned


def writer(link: str, rate: float, seconds: float, wait_hello: bool, conn) -> None:
    """Play the firmware on a pty of its own at ``link``; send back a :class:`WriterLog`.

    The firmware runs on its own microcontroller, beside the host's load: this stand-in takes
    SCHED_FIFO 10 where it may (else nice -10, else normal; reported), and its frames are
    encoded before the stream starts, so the loop is a sleep and a write.
    """
    from trident_driver.framing import Deframer
    from trident_driver.messages import Hello, Telemetry, Version, encode

    scheduling = 'normal'
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(10))
        scheduling = 'SCHED_FIFO 10'
    except OSError:
        try:
            os.nice(-10)
            scheduling = 'nice -10'
        except OSError:
            pass
    n = int(rate * seconds)
    frames = [encode(Telemetry(fw_time_us=round(i * 1e6 / rate) & 0xFFFFFFFF, count1=i,
                               count2=-i, bus_voltage=11.0, flags=0x10), (i + 1) & 0xFFFF)
              for i in range(n)]
    master, slave = os.openpty()
    tty.setraw(slave)  # the slave stays open: readers come and go without EIO on the master
    os.symlink(os.ttyname(slave), link)
    os.set_blocking(master, False)
    deframer = Deframer()
    seq = 0  # VERSION replies; the stream's frames carry 1, 2, ... (a VERSION mid-stream is rare)

    def drain(timeout: float = 0.0) -> bool:
        # Answer every HELLO, as the firmware does, so a re-handshake cannot end the run.
        nonlocal seq
        hello = False
        while select.select([master], [], [], timeout)[0]:
            timeout = 0.0
            try:
                data = os.read(master, 4096)
            except BlockingIOError:
                break
            for packet in deframer.feed(data):
                if packet.msg_type == Hello.TYPE:
                    hello = True
                    os.write(master, encode(Version(), seq))
                    seq = (seq + 1) & 0xFFFF
        return hello

    conn.send(scheduling)
    if wait_hello:
        os.write(master, b'\x00')
        while not drain(0.1):
            pass
    else:
        conn.recv()  # go
    period_ns = round(1e9 / rate)
    deadline, before, after = (array('q', bytes(8 * n)) for _ in range(3))
    start = time.monotonic_ns() + 50_000_000
    last = 0
    for i in range(n):
        due = start + round(i * 1e9 / rate)
        frame = memoryview(frames[i])
        # Late (this process was descheduled): the overdue frames go out at twice the rate
        # until it is back on schedule, not all at once. A burst of a second's frames would
        # bury the reader under a backlog that is the writer's doing (a firmware's tx ring
        # holds 140 ms); at 2x the reader has the same slack as on schedule.
        delay = max(due, last + period_ns // 2) - time.monotonic_ns()
        if delay > 0:
            time.sleep(delay * 1e-9)
        before[i] = time.monotonic_ns()
        while frame:  # non-blocking: a full pty buffer takes part of a frame, or none
            try:
                frame = frame[os.write(master, frame):]
            except BlockingIOError:
                select.select([], [master], [], 0.1)
        after[i] = last = time.monotonic_ns()
        deadline[i] = due
        if i % 50 == 0:
            drain()
    conn.send((deadline.tobytes(), before.tobytes(), after.tobytes()))
    conn.recv()  # close: the reader is done
    os.unlink(link)
    os.close(master)
    os.close(slave)


class Writer:
    """A :func:`writer` process and its pipe."""

    def __init__(self, link: str, rate: float, seconds: float, wait_hello: bool) -> None:
        self.conn, child = CTX.Pipe()
        self.proc = CTX.Process(target=writer, args=(link, rate, seconds, wait_hello, child))
        self.proc.start()
        self.scheduling = self.conn.recv()

    def go(self) -> None:
        """Start writing (a writer that does not wait for HELLO)."""
        self.conn.send('go')

    def finished(self) -> bool:
        """Return True once the writer has sent its log."""
        return self.conn.poll()

    def log(self) -> WriterLog:
        """Wait for the writer's log (the pty stays open until :meth:`close`)."""
        deadline, before, after = (array('q', b) for b in self.conn.recv())
        return WriterLog(deadline, before, after)

    def close(self) -> None:
        """Let the writer close its pty and end."""
        if self.proc.is_alive():
            self.conn.send('close')
            self.proc.join(10.0)
        if self.proc.is_alive():
            self.proc.terminate()


def raw_reader(path: str, seconds: float, conn) -> None:
    """Baseline: pyserial + Deframer + decode, no ROS; send back (index, receive time)."""
    import serial

    from trident_driver.framing import Deframer
    from trident_driver.messages import Telemetry, decode

    port = serial.Serial(path, timeout=0.05)
    deframer = Deframer()
    got = []
    conn.send('open')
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


def floor_publisher(rate: float, seconds: float, domain: str, conn) -> None:
    """Publish the driver's two pre-serialised messages per frame; send back publish times.

    The same work the driver's reader thread does per frame after decoding it, with nothing
    before it: what rclpy publishing costs and how long DDS takes to the subscriber.
    """
    os.environ['ROS_DOMAIN_ID'] = domain
    import rclpy
    from sensor_msgs.msg import JointState

    from trident_common import cdr, names
    from trident_common_ros import qos
    from trident_driver.messages import Version
    from trident_msgs.msg import MotorState

    rclpy.init()
    node = rclpy.create_node('bench_publish_floor')
    joint_pub = node.create_publisher(JointState, names.JOINT_STATES, qos.TELEMETRY)
    motor_pub = node.create_publisher(MotorState, names.MOTOR_STATE, qos.TELEMETRY)
    encoder = cdr.JointStateEncoder(names.JOINT_NAMES)
    scale = 2.0 * math.pi / struct.unpack('<f', struct.pack('<f', Version().counts_per_rev))[0]
    conn.send('ready')
    end = time.monotonic() + 30.0
    while joint_pub.get_subscription_count() < 1 and time.monotonic() < end:
        time.sleep(0.01)
    time.sleep(0.5)  # let the subscription's reader settle
    n = int(rate * seconds)
    period_ns = round(1e9 / rate)
    before = array('q', bytes(8 * n))
    start = time.monotonic_ns() + 10_000_000
    c0 = time.process_time()
    t0 = time.monotonic()
    for i in range(n):
        delay = start + i * period_ns - time.monotonic_ns()
        if delay > 0:
            time.sleep(delay * 1e-9)
        sec, nanosec = divmod(time.time_ns(), 1_000_000_000)
        before[i] = time.monotonic_ns()
        joint_pub.publish(encoder.encode(sec, nanosec, (i * scale, -i * scale), (0.0, 0.0),
                                         (0.0, 0.0)))
        motor_pub.publish(cdr.motor_state(sec, nanosec, (0.0, 0.0), (0.0, 0.0), (0.0, 0.0),
                                          11.0, True, False))
    cpu = 100.0 * (time.process_time() - c0) / (time.monotonic() - t0)
    conn.send((before.tobytes(), cpu))
    conn.recv()  # the subscriber has what it will get
    node.destroy_node()
    rclpy.try_shutdown()


def percentile(values: list[float], q: float) -> float:
    """Return the q-th percentile (nearest rank) of ``values``."""
    if not values:
        return math.nan
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, max(0, math.ceil(q / 100.0 * len(ordered)) - 1))]


def summarise(name: str, sent: array, got: list[tuple[int, int]], window: tuple[int, int],
              cpu: float) -> dict[str, float]:
    """Return and print lost frames, latency percentiles [ms] and CPU for one reader.

    :param sent: per frame index, the time [ns] latency is measured from.
    """
    lo, hi = window
    received = {i: t for i, t in got if lo <= i < hi}
    latency = [(t - sent[i]) / 1e6 for i, t in received.items()]
    out = {'frames': hi - lo, 'lost': hi - lo - len(received),
           'p50': percentile(latency, 50), 'p99': percentile(latency, 99),
           'max': max(latency) if latency else math.nan, 'cpu': cpu}
    print(f'{name:>14}: {out["frames"]:6d} frames, lost {out["lost"]:5d}, latency p50 '
          f'{out["p50"]:6.3f} ms, p99 {out["p99"]:6.3f} ms, max {out["max"]:7.3f} ms, '
          f'CPU {out["cpu"]:5.1f} % of a core')
    return out


def report_writer(log: WriterLog, window: tuple[int, int], scheduling: str) -> None:
    """Print the writer's own lateness and preempted writes over ``window``."""
    lo, hi = window
    late = [(log.after[i] - log.deadline[i]) / 1e6 for i in range(lo, hi)]
    slow = sum(log.after[i] - log.before[i] > SLOW_WRITE for i in range(lo, hi))
    gap = max((log.after[i + 1] - log.after[i] for i in range(lo, hi - 1)), default=0) / 1e6
    print(f'{"writer":>14}: lateness (end of write - deadline) p50 {percentile(late, 50):.3f} '
          f'ms, p99 {percentile(late, 99):.3f} ms, max {max(late):.1f} ms; longest gap between '
          f'two writes {gap:.1f} ms; {slow} writes took > {SLOW_WRITE / 1e6:.0f} ms; {scheduling}')


def cpu_percent(proc: psutil.Process, t0: float, c0: float) -> float:
    """Return the CPU use of ``proc`` since (wall t0, cpu c0) in % of one core."""
    c = proc.cpu_times()
    return 100.0 * (c.user + c.system - c0) / (time.monotonic() - t0)


def run_baseline(tmp: str, rate: float, seconds: float) -> dict[str, float]:
    """Measure the raw pyserial reader."""
    link = os.path.join(tmp, 'baseline')
    w = Writer(link, rate, seconds, wait_hello=False)
    rx_parent, rx_child = CTX.Pipe(duplex=False)
    reader = CTX.Process(target=raw_reader, args=(link, seconds + 2.0, rx_child))
    reader.start()
    assert rx_parent.recv() == 'open'
    proc = psutil.Process(reader.pid)
    c = proc.cpu_times()
    t0, c0 = time.monotonic(), c.user + c.system
    w.go()
    log = w.log()
    cpu = cpu_percent(proc, t0, c0)
    got = rx_parent.recv()
    reader.join()
    w.close()
    window = (int(rate * 0.2), len(log.after))
    out = summarise('baseline', log.after, got, window, cpu)
    report_writer(log, window, w.scheduling)
    return out


class Subscriber:
    """The measuring node in this process: /joint_states (raw CDR) and /diagnostics."""

    def __init__(self, scale: float, events: bool) -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.experimental import EventsExecutor
        from sensor_msgs.msg import JointState

        from trident_common import names
        from trident_common_ros import qos

        self.scale = scale
        self.got: list[tuple[int, int]] = []  # (frame index, receive time [ns])
        self.stamped: list[tuple[int, int]] = []  # (frame index, header.stamp as monotonic)
        self.diagnostics: dict[str, str] = {}
        self.node = rclpy.create_node('bench_telemetry')
        self.node.create_subscription(JointState, names.JOINT_STATES, self._on_joint,
                                      qos.TELEMETRY, raw=True)
        self.node.create_subscription(
            DiagnosticArray, names.DIAGNOSTICS,
            self._on_diagnostics, qos.DIAGNOSTICS)
        self.handling: list[tuple[float, float, int]] = []  # (time, read->published, batch)
        # The events executor costs a fraction of the single-threaded one per message: at
        # 1 kHz on a loaded machine the latter falls behind and the queue (keep-last 1000)
        # turns into up to a second of latency that is the subscriber's, not the driver's.
        self.executor = EventsExecutor() if events else SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self._wall_offset = time.time_ns() - time.monotonic_ns()  # system -> CLOCK_MONOTONIC
        self._checked = False

    def _on_diagnostics(self, msg) -> None:
        self.diagnostics.update({kv.key: kv.value for s in msg.status for kv in s.values})
        if 'read_to_published_max' in self.diagnostics:
            self.handling.append((time.monotonic(),
                                  float(self.diagnostics['read_to_published_max']),
                                  int(self.diagnostics['read_batch_max'])))

    def _on_joint(self, raw: bytes) -> None:
        # raw=True skips deserialisation so the subscriber keeps up at 1 kHz; position[0] sits
        # at a fixed CDR offset for the 2-joint message (checked against rclpy on the first).
        now = time.monotonic_ns()
        position = struct.unpack_from('<d', raw, POSITION0)[0]
        if not self._checked:
            from rclpy.serialization import deserialize_message
            from sensor_msgs.msg import JointState
            assert deserialize_message(raw, JointState).position[0] == position
            self._checked = True
        index = round(position * self.scale / (2.0 * math.pi))
        self.got.append((index, now))
        sec, nanosec = struct.unpack_from('<iI', raw, 4)
        self.stamped.append((index, sec * 1_000_000_000 + nanosec - self._wall_offset))

    def reset(self) -> None:
        """Forget what was received."""
        self.got.clear()
        self.stamped.clear()
        self.handling.clear()

    def spin_for(self, seconds: float) -> None:
        """Spin the executor for ``seconds``."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.05)


def run_floor(sub: Subscriber, rate: float, seconds: float) -> dict[str, float]:
    """Measure rclpy publish -> subscriber for the driver's messages, no serial."""
    sub.reset()
    conn, child = CTX.Pipe()
    total = seconds + WARMUP
    proc = CTX.Process(target=floor_publisher,
                       args=(rate, total, os.environ['ROS_DOMAIN_ID'], child))
    proc.start()
    assert conn.recv() == 'ready'
    while not conn.poll():
        sub.executor.spin_once(timeout_sec=0.05)
    raw, cpu = conn.recv()
    sub.spin_for(0.5)
    conn.send('done')
    proc.join(10.0)
    before = array('q', raw)
    return summarise('publish floor', before, list(sub.got), (int(rate * WARMUP), len(before)),
                     cpu)


def run_driver(sub: Subscriber, tmp: str, rate: float, seconds: float,
               priority: int = 0, read_interval: float | None = None) -> dict[str, float]:
    """Measure driver_node + the DDS subscriber."""
    sub.reset()
    link = os.path.join(tmp, 'teensy')
    total = seconds + WARMUP + 3.0  # discovery and handshake happen inside the stream
    w = Writer(link, rate, total, wait_hello=True)
    exe = ROOT / 'install' / 'trident_driver' / 'lib' / 'trident_driver' / 'driver_node'
    driver = subprocess.Popen([sys.executable, str(exe), '--ros-args', '-p', f'port:={link}',
                               '-p', f'telemetry_rate:={rate}', '-p',
                               f'reader_priority:={priority}', '-p', 'link_timeout:=2.0',
                               *([] if read_interval is None
                                 else ['-p', f'read_interval:={read_interval!r}']),
                               '--log-level', 'warn'],
                              start_new_session=True)
    if priority > 0:  # the subscriber (this thread) gets the same real-time class
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    proc = psutil.Process(driver.pid)
    got = sub.got
    window_start = first = None
    window_end = 0
    threads: list[tuple[str, float]] = []
    subscriber_cpu = cpu = math.nan
    t0 = c0 = me0 = 0.0
    load: list[float] = []
    deadline = time.monotonic() + total + 30.0
    try:
        while time.monotonic() < deadline and not w.finished():
            sub.executor.spin_once(timeout_sec=0.05)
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
                load = list(os.getloadavg())
        log = w.log()
        sub.spin_for(0.5)
    finally:
        driver.send_signal(signal.SIGINT)
        driver.wait(10)
        w.close()
    if window_start is None:
        print('driver: no JointState received', file=sys.stderr)
        sys.exit(1)
    if math.isnan(cpu):
        cpu = cpu_percent(proc, t0, c0) if proc.is_running() else math.nan
    window = (window_start, min(window_end, len(log.after)))
    result = summarise('driver', log.after, got, window, cpu)
    summarise('  from before', log.before, got, window, cpu)
    report_writer(log, window, w.scheduling)
    # The stamps are the firmware's sample times (fw_time_us) in the host clock: stamp -
    # deadline is the clock fit's estimate of the smallest transport delay, whatever the
    # writer's lateness or the reader's scheduling.
    error = sorted((t - log.deadline[i]) / 1e6 for i, t in sub.stamped
                   if window[0] <= i < window[1])
    if error:
        print(f'{"stamp":>14}: header.stamp - firmware sample time p1 {percentile(error, 1):.3f}'
              f' ms, p50 {percentile(error, 50):.3f} ms, p99 {percentile(error, 99):.3f} ms')
    # The driver's own share: read of the port -> its telemetry published (1 s maxima).
    inside = [(h, b) for t, h, b in sub.handling if t0 + 1.0 <= t <= t0 + seconds]
    if inside:
        print(f'{"driver inside":>14}: read -> published, max per second: median '
              f'{1e3 * percentile([h for h, _ in inside], 50):.3f} ms, worst '
              f'{1e3 * max(h for h, _ in inside):.3f} ms; packets per read, max per second: '
              f'median {percentile([b for _, b in inside], 50)}, worst '
              f'{max(b for _, b in inside)}')
    d = sub.diagnostics
    print('   driver link diagnostics: ' + ', '.join(
        f'{k} {d.get(k, "?")}' for k in ('sequence_gaps', 'crc_errors', 'cobs_errors',
                                         'length_errors', 'handler_errors', 'reader_scheduling',
                                         'clock_jitter', 'heartbeat_max_gap')))
    print('   driver threads (% of a core): ' + ', '.join(
        f'{name} {pct:.1f}' for name, pct in threads[:5]))
    print(f'   subscriber (this process, rclpy executor): {subscriber_cpu:.1f} % of a core')
    print('   load average during the window (1, 5, 15 min): '
          + ' '.join(f'{x:.2f}' for x in load))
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
    parser.add_argument('--baseline-seconds', type=float, default=10.0,
                        help='window of the pyserial baseline and of the publish floor [s]')
    parser.add_argument('--reader-priority', type=int, default=0,
                        help='SCHED_FIFO priority for the driver reader thread (its '
                        'reader_priority) and this subscriber, 0 = normal scheduling')
    parser.add_argument('--subscriber', choices=('events', 'single'), default='events',
                        help='executor of the measuring subscriber (rclpy EventsExecutor or '
                        'SingleThreadedExecutor)')
    parser.add_argument('--read-interval', type=float, default=None,
                        help="the driver's read_interval [s] (default: its default; 0 reads "
                        'each frame as it arrives)')
    add_quick_flag(parser, 'window 10 s, baseline and publish floor 3 s')
    args = parser.parse_args()
    if args.quick:
        args.seconds, args.baseline_seconds = 10.0, 3.0
    oracle = Oracle('bench_driver_telemetry')
    os.environ.setdefault('ROS_DOMAIN_ID', str(random.randrange(101, 200)))
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    short = min(args.baseline_seconds, args.seconds)
    interval = ('default' if args.read_interval is None
                else f'{args.read_interval * 1e3:g} ms')
    print(f'telemetry {args.rate:.0f} Hz; window {args.seconds:.0f} s (baseline and publish '
          f'floor {short:.0f} s); subscriber on the {args.subscriber} executor; driver '
          f'read_interval {interval}; load average {os.getloadavg()[0]:.2f} at the start')
    import rclpy

    from trident_driver.messages import Version

    # the driver converts with the VERSION value, which travels as binary32
    scale = struct.unpack('<f', struct.pack('<f', Version().counts_per_rev))[0]
    with tempfile.TemporaryDirectory() as tmp:
        base = run_baseline(tmp, args.rate, short)
        rclpy.init()
        try:
            sub = Subscriber(scale, args.subscriber == 'events')
            floor = run_floor(sub, args.rate, short)
            drv = run_driver(sub, tmp, args.rate, args.seconds, args.reader_priority,
                             args.read_interval)
            sub.node.destroy_node()
        finally:
            rclpy.try_shutdown()
    for name, ref in (('baseline', base), ('publish floor', floor)):
        print(f'driver/{name}: p50 x{drv["p50"] / ref["p50"]:.1f}, '
              f'p99 x{drv["p99"] / ref["p99"]:.1f}, CPU x{drv["cpu"] / max(ref["cpu"], 1e-9):.1f}')
    ok = drv['lost'] == 0 and drv['p99'] < 5.0 and drv['cpu'] < 25.0
    print(f'targets (0 lost, p99 < 5 ms, CPU < 25 %): {"met" if ok else "NOT met"} (p99 and '
          'CPU are informative)')
    oracle.at_least('the driver window holds frames', drv['frames'], 1, 'frames')
    oracle.within('driver lost frames', drv['lost'], 0, f'of {drv["frames"]}')
    oracle.finish()
    return 0


if __name__ == '__main__':
    sys.exit(main())
