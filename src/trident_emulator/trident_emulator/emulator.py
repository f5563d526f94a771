"""``teensy_emulator``: the firmware on a pseudo-terminal, in real time, with fault injection.

Creates a pty (printing ``PTY <path>``; with ``--link`` also a stable symlink to it, printing
``LINK <path>``) or attaches to an existing tty, then runs the firmware's C++ core
(:class:`~trident_emulator.board.Board`, the code the Teensy runs) at 1 kHz against the
trident_sim plant. It speaks only the serial protocol; with ``--mocap`` it also stands in for
the Vicon bridge and publishes the plant's head markers (:mod:`~trident_emulator.emulator_vicon`,
the only part that uses rclpy). Hardware faults (a reversed encoder or motor, a current offset,
a low battery, a driver fault, a joint held by hand) are set by flags at start or, with
``--control``, changed while it runs (:mod:`~trident_emulator.control`).

The firmware clock is wall time: ticks that a starved process missed are caught up (each with
its own due time), and host bytes are fed before every tick, as the board's loop() does.
"""
from __future__ import annotations

import argparse
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
import os
import random
import select
import signal
import sys
import time
import tty

from trident_common import names
from trident_common.lifetime import stop_with_parent
from trident_driver.framing import Deframer, cobs_decode, cobs_encode, decode_frame
from trident_driver.messages import MESSAGES, PROTOCOL_VERSION, MsgType, decode
from trident_emulator.board import TICK, Board
from trident_emulator.control import CommandError, ControlServer, FaultControl
from trident_emulator.core import CoreLoadError, FirmwareCore
from trident_sim.params import ParamError, load_params
from trident_sim.plant import HybridPlant

TickObserver = Callable[[HybridPlant, float], None]  # (plant, tick due on time.monotonic())

MAX_BACKLOG = 64 * 1024  # [bytes] unsent output kept when the host does not read; then dropped
OVERRUN = 0.1  # [s] behind real time beyond which the loop skips ahead instead of catching up


class EmulatorError(RuntimeError):
    """The emulator cannot create or attach to its terminal."""


@dataclass
class Faults:
    """Fault-injection settings; rates are probabilities, times in seconds."""

    drop_rate: float = 0.0  # per output byte
    corrupt_rate: float = 0.0  # per frame: CRC damaged
    truncate_rate: float = 0.0  # per frame: cut short, then a delimiter
    garbage_every: float = 0.0  # insert random bytes this often (0 = never)
    garbage_bytes: int = 64
    chunk_size: int = 0  # BLE-style fragmentation: write at most this many bytes ...
    chunk_interval: float = 0.001  # ... this often
    stall_at: float = -1.0  # after the first session opened (-1 = never)
    stall_for: float = 1.0
    disconnect_at: float = -1.0  # after the first session opened (-1 = never)
    disconnect_for: float = 0.5
    repeat_every: float = 0.0  # repeat stall/disconnect with this period (0 = once)
    drop_acks: tuple[str, ...] = ()  # drop the first ACK of each listed command (repeats count)
    burst_max: float = 0.0  # hold output for a random 0..burst_max s between writes (USB/BLE)


class Terminal:
    """The emulator's end of the serial line: a pty master it created, or an attached tty."""

    def __init__(self, link: str = '', attach: str = '') -> None:
        self.link = link
        self.attach = attach
        self.fd = -1
        self._slave = -1
        self.path = ''

    def open(self) -> None:
        """Create the pty (or open the attached device) and print where it is."""
        if self.attach:
            try:
                self.fd = os.open(self.attach, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
            except OSError as err:
                raise EmulatorError(f'cannot attach to {self.attach}: {err}') from None
            tty.setraw(self.fd)
            self.path = self.attach
        else:
            self.fd, self._slave = os.openpty()
            # Raw slave: no echo or newline translation mangling the binary frames; keeping it
            # open means the master never sees EIO while the host closes and reopens the port.
            tty.setraw(self._slave)
            os.set_blocking(self.fd, False)
            self.path = os.ttyname(self._slave)
        print(f'PTY {self.path}', flush=True)
        if self.link:
            tmp = f'{self.link}.tmp{os.getpid()}'
            os.symlink(self.path, tmp)
            os.replace(tmp, self.link)
            print(f'LINK {self.link}', flush=True)

    def close(self) -> None:
        """Close the terminal and remove the link (the port vanishes for the host)."""
        if self.link and os.path.islink(self.link):
            os.unlink(self.link)
        for fd in (self.fd, self._slave):
            if fd >= 0:
                os.close(fd)
        self.fd = self._slave = -1


class Emulator:
    """Real-time loop: read host bytes, tick the firmware at 1 kHz, write with faults."""

    def __init__(self, board: Board, terminal: Terminal, faults: Faults,
                 seed: int = 0, verbose: bool = False,
                 observer: TickObserver | None = None,
                 control: ControlServer | None = None) -> None:
        self.board = board
        self.control = control
        self.fault_control = FaultControl(board.faults, faults, self.request_disconnect)
        self._inbound = b''  # read from the host, not yet taken by the firmware's rx ring
        self.observer = observer
        self.verbose = verbose
        self.terminal = terminal
        self.faults = faults
        self.rng = random.Random(seed)
        self.deframer = Deframer()
        self.backlog = bytearray()
        self.dropped_frames = 0
        self.overruns = 0
        self.running = True
        self._session_t0: float | None = None
        self._start = time.monotonic()  # [s] firmware clock zero (boot)
        self._next_garbage = 0.0
        self._next_chunk = 0.0
        self._stall_until = 0.0
        self._hold_until = 0.0  # batched delivery (burst_max): nothing written before this
        self._due = {'stall': faults.stall_at, 'disconnect': faults.disconnect_at}  # [s]
        self._disconnect_now: float | None = None  # [s] requested unplug time
        self._ack_drops = Counter(MsgType[name] for name in faults.drop_acks)

    def request_disconnect(self, duration: float | None = None) -> None:
        """Disconnect at the next loop turn for ``duration`` s (SIGUSR1: --disconnect-for)."""
        self._disconnect_now = self.faults.disconnect_for if duration is None else duration

    def run(self, duration: float = 0.0) -> None:
        """Run until stopped (or for ``duration`` seconds when > 0)."""
        start = next_tick = self._start = time.monotonic()
        while self.running and not (duration and time.monotonic() - start > duration):
            now = time.monotonic()
            self._scheduled_faults(now)
            stalled = now < self._stall_until
            held = now < self._hold_until
            want_write = bool(self.backlog) and not stalled and not held
            timeout = max(0.0, next_tick - now)
            if held:
                timeout = min(timeout, self._hold_until - now)
            if want_write and self.faults.chunk_size:
                timeout = min(timeout, max(0.0, self._next_chunk - now))
            # Host bytes are only looked at in a tick (the firmware reads its rx ring there).
            readable, _, _ = select.select([self.control] if self.control else [],
                                           [self.terminal.fd] if want_write else [], [], timeout)
            if readable:
                self.control.serve(self.fault_control.apply)  # between two ticks
            now = time.monotonic()
            if now - next_tick > OVERRUN:
                # Skip the missed ticks whole: the firmware clock stays on its 1 ms grid (a
                # jump of n ms, as when a board misses ticks), never a fraction of a tick.
                self.overruns += 1
                next_tick += (now - next_tick) // TICK * TICK
            while now >= next_tick and self.running:
                if not stalled:
                    self._feed()
                self._tick(next_tick, start)
                self._queue(self.board.take_frames(), now)
                next_tick += TICK
            if self.board.session and self._session_t0 is None:
                self._session_t0 = now
            if not stalled and now >= self._hold_until:
                self._write(now)

    def _tick(self, due: float, start: float) -> None:
        """One firmware tick whose clock reads the wall time it was due at."""
        self.board.tick(round((due - start) * 1e6))
        if self.observer is not None:
            self.observer(self.board.plant, due)

    def _feed(self) -> None:
        """Give the firmware what its rx ring takes; the pty holds the rest (flow control)."""
        if not self._inbound:
            try:
                self._inbound = os.read(self.terminal.fd, 4096)
            except BlockingIOError:
                return
            except OSError as err:  # attached device gone
                print(f'read failed: {err}', file=sys.stderr, flush=True)
                self.running = False
                return
        taken = self.board.core.feed(self._inbound)
        if self.verbose:
            for packet in self.deframer.feed(self._inbound[:taken]):
                if packet.msg_type != MsgType.HEARTBEAT:
                    name = MsgType(packet.msg_type).name if packet.msg_type in MESSAGES else '?'
                    print(f'rx {name} seq {packet.seq}', file=sys.stderr, flush=True)
        self._inbound = self._inbound[taken:]

    def _queue(self, frames: list[bytes], now: float) -> None:
        f = self.faults
        for frame in frames:
            if len(frame) == 1:  # a bare delimiter (after boot or a reopen): nothing to damage
                self.backlog += frame
                continue
            if self._ack_drops and self._drop_ack(frame):
                continue
            if f.corrupt_rate and self.rng.random() < f.corrupt_rate:
                raw = bytearray(cobs_decode(frame[:-1]))
                raw[-1] ^= 0x5A
                frame = cobs_encode(bytes(raw)) + b'\x00'
            if f.truncate_rate and self.rng.random() < f.truncate_rate:
                frame = frame[:self.rng.randrange(1, len(frame) - 1)] + b'\x00'
            if f.drop_rate:
                frame = bytes(b for b in frame if self.rng.random() >= f.drop_rate)
            if len(self.backlog) + len(frame) > MAX_BACKLOG:
                self.dropped_frames += 1
                continue
            self.backlog += frame
        if f.garbage_every and now >= self._next_garbage:
            self._next_garbage = now + f.garbage_every
            self.backlog += self.rng.randbytes(f.garbage_bytes)

    def _drop_ack(self, frame: bytes) -> bool:
        packet = decode_frame(frame)
        if packet.msg_type != MsgType.ACK:
            return False
        ack = decode(packet)
        acked = MsgType(ack.acked_type)
        if self._ack_drops[acked] <= 0:
            return False
        self._ack_drops[acked] -= 1
        if not self._ack_drops[acked]:
            del self._ack_drops[acked]  # none left: stop decoding every frame
        print(f'dropped the ACK of {acked.name} seq {ack.acked_seq}', file=sys.stderr, flush=True)
        return True

    def _write(self, now: float) -> None:
        if not self.backlog:
            return
        size = len(self.backlog)
        if self.faults.chunk_size:
            if now < self._next_chunk:
                return
            size = min(size, self.faults.chunk_size)
            self._next_chunk = now + self.faults.chunk_interval
        try:
            written = os.write(self.terminal.fd, self.backlog[:size])
        except BlockingIOError:
            return
        except OSError as err:
            print(f'write failed: {err}', file=sys.stderr, flush=True)
            self.running = False
            return
        del self.backlog[:written]
        if self.faults.burst_max:
            self._hold_until = now + self.rng.uniform(0.0, self.faults.burst_max)

    def _scheduled_faults(self, now: float) -> None:
        f = self.faults
        if self._disconnect_now is not None:
            duration, self._disconnect_now = self._disconnect_now, None
            self._disconnect(duration)
        if self._session_t0 is None:
            return
        elapsed = now - self._session_t0
        for kind, at in list(self._due.items()):
            if at < 0.0 or elapsed < at:
                continue
            self._due[kind] = at + f.repeat_every if f.repeat_every else -1.0
            if kind == 'stall':
                print(f'stall for {f.stall_for} s', file=sys.stderr, flush=True)
                self._stall_until = now + f.stall_for
            else:
                self._disconnect(f.disconnect_for)

    def _disconnect(self, duration: float) -> None:
        """Vanish for ``duration`` s (port and link gone, firmware keeps running), reappear."""
        print(f'disconnect for {duration} s', file=sys.stderr, flush=True)
        self.terminal.close()
        self.backlog.clear()
        self.deframer.reset()
        self._inbound = b''
        now = next_tick = time.monotonic()
        end = now + duration
        while now < end and self.running:
            while now >= next_tick:
                self._tick(next_tick, self._start)
                self.board.drop_output()
                next_tick += TICK
            time.sleep(max(0.0, next_tick - time.monotonic()))
            now = time.monotonic()
        self.terminal.open()
        self.board.core.port_opened()  # its next tick sends the leading delimiter


def build_parser() -> argparse.ArgumentParser:
    """Return the command-line parser of ``teensy_emulator``."""
    p = argparse.ArgumentParser(prog='teensy_emulator', description=__doc__.split('\n')[0])
    p.add_argument('--link', default='', help='create a symlink at this path to the pty')
    p.add_argument('--attach', default='', help='attach to this existing tty instead')
    p.add_argument('--motor', default=None,
                   help='motor preset of the robot file (default: the installed motor)')
    p.add_argument('--protocol-version', type=int, default=PROTOCOL_VERSION,
                   help='protocol version to report (to test a mismatch)')
    p.add_argument('--firmware-build', type=int, default=1)
    p.add_argument('--duration', type=float, default=0.0, help='[s] stop after, 0 = never')
    p.add_argument('--seed', type=int, default=0)
    p.add_argument('--verbose', action='store_true', help='print host commands to stderr')
    p.add_argument('--mocap', action='store_true',
                   help='also publish the head markers at 100 Hz as the Vicon bridge would '
                   '(ROS_DOMAIN_ID from the environment)')
    p.add_argument('--namespace', default='',
                   help='ROS namespace of the robot for --mocap (e.g. r1: markers on '
                   '/r1/trident/mocap/markers)')
    g = p.add_argument_group('fault injection')
    g.add_argument('--drop-rate', type=float, default=0.0, help='probability per byte')
    g.add_argument('--corrupt-rate', type=float, default=0.0, help='bad CRC, per frame')
    g.add_argument('--truncate-rate', type=float, default=0.0, help='cut short, per frame')
    g.add_argument('--garbage-every', type=float, default=0.0, help='[s] random-byte bursts')
    g.add_argument('--garbage-bytes', type=int, default=64)
    g.add_argument('--ble', action='store_true', help='fragment into 20-byte chunks')
    g.add_argument('--chunk-size', type=int, default=0, help='fragment size [bytes]')
    g.add_argument('--chunk-interval', type=float, default=0.001, help='[s] between chunks')
    g.add_argument('--stall-at', type=float, default=-1.0,
                   help='[s] after the first session: stop reading and writing')
    g.add_argument('--stall-for', type=float, default=1.0, help='[s]')
    g.add_argument('--disconnect-at', type=float, default=-1.0,
                   help='[s] after the first session: pty and link vanish (also SIGUSR1)')
    g.add_argument('--disconnect-for', type=float, default=0.5, help='[s]')
    g.add_argument('--repeat-every', type=float, default=0.0, help='[s] repeat stall/disconnect')
    g.add_argument('--drop-ack', action='append', default=[], metavar='COMMAND',
                   choices=[t.name for t in MsgType if t < MsgType.TELEMETRY],
                   help="drop the firmware's next ACK of this command (repeat to drop more)")
    g.add_argument('--burst-max', type=float, default=0.0,
                   help='[s] deliver output in bursts: hold it a random 0..BURST_MAX s')
    h = p.add_argument_group('hardware faults (also by --control, see trident_emulator.control)')
    h.add_argument('--control', default='', metavar='PATH',
                   help='listen for fault commands on a Unix socket at PATH')
    h.add_argument('--reverse-encoder', action='append', default=[], choices=['1', '2'],
                   metavar='J', help="joint J's encoder A/B swapped")
    h.add_argument('--reverse-motor', action='append', default=[], choices=['1', '2'],
                   metavar='J', help="joint J's motor leads swapped")
    h.add_argument('--current-offset', action='append', default=[], metavar='J=AMPS',
                   help="joint J's current sensor off by AMPS [A]")
    h.add_argument('--battery-voltage', type=float, default=None, metavar='VOLTS',
                   help='[V] battery voltage (default: the robot file supply)')
    h.add_argument('--driver-fault', action='store_true', help="a driver's nFAULT held low")
    h.add_argument('--hold-joint', action='append', default=[], metavar='J=DEG',
                   help='a hand holds joint J at DEG degrees (beyond 90: past its stop)')
    return p


def fault_commands(opts: argparse.Namespace) -> list[str]:
    """Return the control commands that the hardware-fault flags of ``opts`` stand for."""
    cmds = [f'reverse-encoder {j}' for j in opts.reverse_encoder]
    cmds += [f'reverse-motor {j}' for j in opts.reverse_motor]
    cmds += ['current-offset ' + ' '.join(x.split('=', 1)) for x in opts.current_offset]
    cmds += ['hold-joint ' + ' '.join(x.split('=', 1)) for x in opts.hold_joint]
    if opts.battery_voltage is not None:
        cmds.append(f'battery-voltage {opts.battery_voltage}')
    if opts.driver_fault:
        cmds.append('driver-fault on')
    return cmds


def main(args: list[str] | None = None) -> int:
    """Run the emulator until Ctrl-C / SIGTERM."""
    opts = build_parser().parse_args(args)
    try:
        namespace = names.check_namespace(opts.namespace)
    except names.NamespaceError as err:
        print(f'teensy_emulator: {err}', file=sys.stderr)
        return 2
    try:
        params = load_params(motor=opts.motor)
    except ParamError as err:
        print(f'teensy_emulator: {err}', file=sys.stderr)
        return 2
    try:
        core = FirmwareCore()
    except CoreLoadError as err:
        print(f'teensy_emulator: {err}', file=sys.stderr)
        return 2
    core.set_identity(opts.protocol_version, opts.firmware_build)
    board = Board(params, core)
    chunk = opts.chunk_size or (20 if opts.ble else 0)  # BLE UART MTU payload [bytes]
    faults = Faults(opts.drop_rate, opts.corrupt_rate, opts.truncate_rate, opts.garbage_every,
                    opts.garbage_bytes, chunk, opts.chunk_interval, opts.stall_at,
                    opts.stall_for, opts.disconnect_at, opts.disconnect_for, opts.repeat_every,
                    tuple(opts.drop_ack), opts.burst_max)
    fault_control = FaultControl(board.faults, faults, lambda _s: None)
    try:  # the board's faults are there from its first tick
        for cmd in fault_commands(opts):
            print(f'fault: {fault_control.apply(cmd)[3:]}', file=sys.stderr, flush=True)
    except CommandError as err:
        print(f'teensy_emulator: {err}', file=sys.stderr)
        return 2
    vicon = None
    if opts.mocap:  # before the pty appears, so a ready link means the markers are flowing
        from trident_emulator.emulator_vicon import ViconStandIn  # rclpy only when asked
        vicon = ViconStandIn(namespace=namespace)
        print(f'MOCAP {vicon.topic}', flush=True)
    # Also before the pty: once the link is there, the control socket is too.
    try:
        control = ControlServer(opts.control) if opts.control else None
    except OSError as err:  # e.g. a path longer than a Unix socket takes (107 bytes)
        print(f'teensy_emulator: cannot listen on --control {opts.control}: {err}',
              file=sys.stderr)
        if vicon is not None:
            vicon.close()
        return 2
    if control is not None:
        print(f'CONTROL {control.path}', flush=True)
    terminal = Terminal(opts.link, opts.attach)
    try:
        terminal.open()
    except EmulatorError as err:
        print(f'teensy_emulator: {err}', file=sys.stderr)
        if vicon is not None:
            vicon.close()
        if control is not None:
            control.close()
        return 2
    emulator = Emulator(board, terminal, faults, opts.seed, opts.verbose,
                        vicon.on_tick if vicon else None, control)

    def stop(_sig: int, _frame: object) -> None:
        emulator.running = False

    signal.signal(signal.SIGTERM, stop)
    stop_with_parent(signal.SIGTERM)  # a stopped launch leaves no emulator behind
    signal.signal(signal.SIGUSR1, lambda _s, _f: emulator.request_disconnect())
    try:
        emulator.run(opts.duration)
    except KeyboardInterrupt:
        pass
    finally:
        terminal.close()
        if control is not None:
            control.close()
        if vicon is not None:
            vicon.close()
    return 0


if __name__ == '__main__':
    sys.exit(main())
