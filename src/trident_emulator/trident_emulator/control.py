"""Fault injection while the emulator runs: a one-line command language and a small socket.

``teensy_emulator --control PATH`` listens on a Unix stream socket; each connection sends one
command line and reads one reply line (``ok ...`` or ``error: ...``). The same commands are
what the fault flags of the command line apply at start. :func:`send` is the client
(the doctor's "move the joint by hand" step uses it against the emulator). Commands:

- ``reverse-encoder J [on|off]``, ``reverse-motor J [on|off]``: swapped A/B or motor leads;
- ``current-offset J AMPS``: a current sensor reading off by AMPS [A] (0 = zeroed);
- ``battery-voltage VOLTS|off``: the battery's open-circuit voltage [V];
- ``driver-fault on|off``: a motor driver holding nFAULT low;
- ``hold-joint J DEG`` / ``release J``: a hand holds joint J at DEG degrees (beyond the joint
  limit it pushes the joint past its stop);
- ``drop-rate P``, ``corrupt-rate P``: lost output bytes (per byte), damaged CRCs (per frame);
- ``unplug SECONDS``: the USB cable pulled for that long, then plugged back in;
- ``clear``: every fault above off; ``status``: the faults present.

Pure apart from the socket; the emulator applies commands between two ticks.
"""
from __future__ import annotations

from collections.abc import Callable
import math
import os
import socket

from trident_emulator.board import BoardFaults

CONNECT_TIMEOUT = 2.0  # [s] for a reply from the emulator


class CommandError(ValueError):
    """A control command that is unknown or has a bad argument."""


def _joint(text: str) -> int:
    if text not in ('1', '2'):
        raise CommandError(f'joint must be 1 or 2, not {text!r}')
    return int(text) - 1


def _number(text: str, what: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise CommandError(f'{what} must be a number, not {text!r}') from None
    if not math.isfinite(value):
        raise CommandError(f'{what} must be finite, not {text}')
    return value


def _on(args: list[str]) -> bool:
    word = args[0] if args else 'on'
    if word not in ('on', 'off'):
        raise CommandError(f'expected on or off, not {word!r}')
    return word == 'on'


def _rate(text: str, what: str) -> float:
    value = _number(text, what)
    if not 0.0 <= value <= 1.0:
        raise CommandError(f'{what} {value} must be within [0, 1]')
    return value


class FaultControl:
    """Applies command lines to the board's faults and the emulator's link faults."""

    def __init__(self, board_faults: BoardFaults, link_faults: object,
                 unplug: Callable[[float], None]) -> None:
        self.board = board_faults
        self.link = link_faults  # emulator.Faults: drop_rate, corrupt_rate
        self._unplug = unplug

    def apply(self, line: str) -> str:
        """Apply one command; return the reply text.

        :raises CommandError: naming what is wrong with the command.
        """
        words = line.split()
        if not words:
            raise CommandError('empty command')
        cmd, args = words[0], words[1:]
        b = self.board
        if cmd in ('reverse-encoder', 'reverse-motor'):
            self._need(cmd, args, 1, 2)
            signs = b.encoder_sign if cmd == 'reverse-encoder' else b.motor_sign
            signs[_joint(args[0])] = -1 if _on(args[1:]) else 1
        elif cmd == 'current-offset':
            self._need(cmd, args, 2, 2)
            b.current_offset[_joint(args[0])] = _number(args[1], 'current offset [A]')
        elif cmd == 'battery-voltage':
            self._need(cmd, args, 1, 1)
            volts = None if args[0] == 'off' else _number(args[0], 'battery voltage [V]')
            if volts is not None and volts < 0.0:
                raise CommandError(f'battery voltage {volts} V must be >= 0')
            b.battery_voltage = volts
        elif cmd == 'driver-fault':
            self._need(cmd, args, 0, 1)
            b.driver_fault = _on(args)
        elif cmd == 'hold-joint':
            self._need(cmd, args, 2, 2)
            deg = _number(args[1], 'angle [deg]')
            if abs(deg) > 120.0:
                raise CommandError(f'angle {deg} deg is beyond +-120 deg')
            b.hand[_joint(args[0])] = math.radians(deg)
        elif cmd == 'release':
            self._need(cmd, args, 1, 1)
            b.hand[_joint(args[0])] = None
        elif cmd in ('drop-rate', 'corrupt-rate'):
            self._need(cmd, args, 1, 1)
            setattr(self.link, cmd.replace('-', '_'), _rate(args[0], cmd))
        elif cmd == 'unplug':
            self._need(cmd, args, 1, 1)
            seconds = _number(args[0], 'unplug time [s]')
            if not 0.0 < seconds <= 60.0:
                raise CommandError(f'unplug time {seconds} s must be within (0, 60]')
            self._unplug(seconds)
        elif cmd == 'clear':
            self._need(cmd, args, 0, 0)
            fresh = BoardFaults()
            for name in vars(fresh):
                setattr(b, name, getattr(fresh, name))
            self.link.drop_rate = self.link.corrupt_rate = 0.0
        elif cmd != 'status':
            raise CommandError(f'unknown command {cmd!r} (see trident_emulator.control)')
        return 'ok ' + (', '.join(self._present()) or 'no faults')

    def _present(self) -> list[str]:
        out = self.board.active()
        if self.link.drop_rate:
            out.append(f'drop-rate {self.link.drop_rate:g}')
        if self.link.corrupt_rate:
            out.append(f'corrupt-rate {self.link.corrupt_rate:g}')
        return out

    @staticmethod
    def _need(cmd: str, args: list[str], lo: int, hi: int) -> None:
        if not lo <= len(args) <= hi:
            want = str(lo) if lo == hi else f'{lo}..{hi}'
            raise CommandError(f'{cmd} takes {want} arguments, got {len(args)}')


class ControlServer:
    """The listening socket: select on :meth:`fileno`, then call :meth:`serve`."""

    def __init__(self, path: str) -> None:
        self.path = path
        if os.path.exists(path):
            os.unlink(path)  # a stale socket of an emulator that was killed
        self._sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        self._sock.bind(path)
        self._sock.listen(4)
        self._sock.setblocking(False)

    def fileno(self) -> int:
        """Return the listening socket's descriptor."""
        return self._sock.fileno()

    def serve(self, apply: Callable[[str], str]) -> None:
        """Answer the connections waiting now (one command each)."""
        while True:
            try:
                conn, _ = self._sock.accept()
            except BlockingIOError:
                return
            with conn:
                conn.settimeout(0.2)  # a client writes its line at once
                try:
                    line = conn.recv(1024).decode(errors='replace').strip()
                    try:
                        reply = apply(line)
                    except CommandError as err:
                        reply = f'error: {err}'
                    conn.sendall(reply.encode() + b'\n')
                except OSError:
                    pass  # the client went away; the emulator goes on

    def close(self) -> None:
        """Stop listening and remove the socket file."""
        self._sock.close()
        if os.path.exists(self.path):
            os.unlink(self.path)


def send(path: str, command: str, timeout: float = CONNECT_TIMEOUT) -> str:
    """Send ``command`` to the emulator listening at ``path``; return its reply.

    :raises CommandError: if the emulator refused the command.
    :raises OSError: if no emulator listens there.
    """
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as sock:
        sock.settimeout(timeout)
        sock.connect(path)
        sock.sendall(command.encode() + b'\n')
        reply = b''
        while not reply.endswith(b'\n'):
            chunk = sock.recv(1024)
            if not chunk:
                break
            reply += chunk
    text = reply.decode(errors='replace').strip()
    if text.startswith('error: '):
        raise CommandError(text[len('error: '):])
    return text
