"""Host side of the protocol session: sequence numbers, handshake, heartbeats, link liveness.

Pure: no serial port, no rclpy. The caller passes in received packets and the time and writes
the frames this returns.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import enum
import math

from trident_driver.framing import Packet, seq_gap
from trident_driver.messages import (
    PROTOCOL_VERSION,
    DecodeError,
    Heartbeat,
    Hello,
    Message,
    Telemetry,
    Version,
    decode,
    encode,
)


class LinkState(enum.Enum):
    """State of the link to the firmware."""

    CLOSED = 'closed'  # port not open (absent, vanished, never there)
    HANDSHAKE = 'handshake'  # port open, waiting for VERSION
    UP = 'up'  # VERSION accepted, frames arriving
    MISMATCH = 'version mismatch'  # firmware speaks another protocol version


class HandshakeError(ValueError):
    """The firmware's VERSION is unusable (other protocol version, bad counts per revolution)."""


@dataclass(frozen=True)
class FirmwareInfo:
    """What the firmware reported in VERSION."""

    protocol_version: int
    firmware_build: int
    counts_per_rev: float
    joint_limit_lo: float  # [rad]
    joint_limit_hi: float  # [rad]
    max_telemetry_hz: int  # [Hz]


@dataclass
class LinkStats:
    """Counters the diagnostics report; framing errors come from the transport's deframer."""

    packets: int = 0
    telemetry: int = 0
    seq_gaps: int = 0  # packets missing according to the firmware's sequence numbers
    decode_errors: int = 0
    handshakes: int = 0
    link_losses: int = 0
    last_decode_error: str = ''


def check_version(version: Version) -> FirmwareInfo:
    """Return the firmware info of ``version`` if this host can talk to it.

    :raises HandshakeError: naming both protocol versions, or the bad field.
    """
    if version.protocol_version != PROTOCOL_VERSION:
        raise HandshakeError(
            f'firmware speaks protocol version {version.protocol_version}, this driver speaks '
            f'{PROTOCOL_VERSION}: flash matching firmware or update trident_driver')
    if not (math.isfinite(version.counts_per_rev) and version.counts_per_rev > 0.0):
        raise HandshakeError(f'firmware reports counts_per_rev {version.counts_per_rev}: '
                             'must be a positive number')
    if not version.joint_limit_lo < 0.0 < version.joint_limit_hi:
        raise HandshakeError(f'firmware joint limits [{version.joint_limit_lo}, '
                             f'{version.joint_limit_hi}] rad do not contain 0')
    return FirmwareInfo(version.protocol_version, version.firmware_build,
                        version.counts_per_rev, version.joint_limit_lo, version.joint_limit_hi,
                        version.max_telemetry_hz)


@dataclass
class HostSession:
    """Host protocol state machine; times are in seconds on any monotonic clock."""

    link_timeout: float = 0.5  # [s] without a valid frame -> link lost
    hello_period: float = 0.2  # [s] between HELLOs while waiting for VERSION
    mismatch_retry: float = 5.0  # [s] between HELLOs after a version mismatch
    heartbeat_period: float = 0.05  # [s]: 200 ms of a starved host before the 250 ms watchdog
    state: LinkState = LinkState.CLOSED
    firmware: FirmwareInfo | None = None
    error: str = 'port not opened yet'
    stats: LinkStats = field(default_factory=LinkStats)
    last_rx: float = -math.inf
    last_tx_seq: int = -1
    _tx_seq: int = 0
    _rx_seq: int | None = None
    _next_hello: float = 0.0
    _next_heartbeat: float = 0.0
    _last_heartbeat: float | None = None
    heartbeat_max_gap: float = 0.0  # [s] longest time between two heartbeats (reset by reader)

    def frame(self, message: Message) -> bytes:
        """Return the wire frame of ``message`` with the next host sequence number."""
        data = encode(message, self._tx_seq)
        self.last_tx_seq = self._tx_seq
        self._tx_seq = (self._tx_seq + 1) & 0xFFFF
        return data

    def opened(self, now: float) -> bytes:
        """Note that the port was (re)opened; return a delimiter and the first HELLO to write."""
        self.state = LinkState.HANDSHAKE
        self.error = 'waiting for VERSION'
        self._rx_seq = None
        self._next_hello = now + self.hello_period
        return b'\x00' + self.frame(Hello())

    def closed(self, reason: str) -> bool:
        """Note that the port closed; return True if the link was up (a link loss)."""
        was_up = self.state is LinkState.UP
        self.state = LinkState.CLOSED
        self.error = reason
        self._rx_seq = None
        if was_up:
            self.stats.link_losses += 1
        return was_up

    def receive(self, packet: Packet, now: float) -> Message | None:
        """Account for ``packet`` and return its message (None when it cannot be decoded).

        A VERSION moves the link UP, or to MISMATCH with :attr:`error` naming the versions.
        """
        self.last_rx = now
        self.stats.packets += 1
        if self._rx_seq is not None:
            self.stats.seq_gaps += seq_gap(self._rx_seq, packet.seq)
        self._rx_seq = packet.seq
        try:
            message = decode(packet)
        except DecodeError as err:
            self.stats.decode_errors += 1
            self.stats.last_decode_error = str(err)
            return None
        if isinstance(message, Telemetry):
            self.stats.telemetry += 1
        elif isinstance(message, Version):
            self._on_version(message, now)
        return message

    def _on_version(self, version: Version, now: float) -> None:
        try:
            self.firmware = check_version(version)
        except HandshakeError as err:
            self.state = LinkState.MISMATCH
            self.error = str(err)
            self._next_hello = now + self.mismatch_retry
            return
        self.state = LinkState.UP
        self.error = ''
        self.stats.handshakes += 1
        self._next_heartbeat = now
        self._last_heartbeat = None

    def poll(self, now: float) -> tuple[bytes, bool]:
        """Return (frames due now, whether the link was just lost by timeout)."""
        out = b''
        lost = False
        if self.state is LinkState.UP and now - self.last_rx > self.link_timeout:
            self.state = LinkState.HANDSHAKE
            self.error = f'no frame from the firmware for {self.link_timeout:.3g} s'
            self.stats.link_losses += 1
            self._rx_seq = None
            self._next_hello = now
            lost = True
        if self.state in (LinkState.HANDSHAKE, LinkState.MISMATCH) and now >= self._next_hello:
            period = self.mismatch_retry if self.state is LinkState.MISMATCH else self.hello_period
            self._next_hello = now + period
            out += self.frame(Hello())
        return out + self.heartbeat(now), lost

    def heartbeat(self, now: float) -> bytes:
        """Return the HEARTBEAT frame if one is due now (link up), else nothing."""
        if self.state is not LinkState.UP or now < self._next_heartbeat:
            return b''
        self._next_heartbeat = now + self.heartbeat_period
        if self._last_heartbeat is not None:
            self.heartbeat_max_gap = max(self.heartbeat_max_gap, now - self._last_heartbeat)
        self._last_heartbeat = now
        return self.frame(Heartbeat(int(now * 1000.0) & 0xFFFFFFFF))

    def last_frame_age(self, now: float) -> float:
        """Return the time since the last valid frame [s] (inf before any)."""
        return now - self.last_rx

