"""Host-side pulse queue and life cycle (QUEUED -> ... -> DONE / ABORTED / REJECTED).

Pure: the firmware runs one pulse at a time, so the host keeps the queue and sends the next
pulse when the previous one is DONE. Status changes are returned as :class:`StatusEvent`.
"""
from __future__ import annotations

from collections import deque
import math

from trident_common.pulse import (
    DISABLED_REASON,
    ESTOP_REASON,
    QUEUE_DEPTH,
    Pulse,
    PulseError,
    PulseLimits,
    PulseState,
    StatusEvent,
    validate_pulse,
)
from trident_driver.messages import AbortReason, ErrorCode, Phase, PulseCmd

ACTIVE_STATES = (PulseState.COMPRESSING, PulseState.EXTENDING, PulseState.RESTING)

_NACK_TEXT = {
    ErrorCode.UNKNOWN_TYPE: 'firmware does not know PULSE',
    ErrorCode.BAD_LENGTH: 'firmware rejected the PULSE length',
    ErrorCode.BAD_VALUE: 'firmware rejected the pulse values',
    ErrorCode.NOT_ENABLED: DISABLED_REASON,
    ErrorCode.BUSY: 'firmware busy with another pulse',
    ErrorCode.ESTOP_LATCHED: ESTOP_REASON,
    ErrorCode.NO_HANDSHAKE: 'firmware session not open',
}

_ABORT_TEXT = {
    AbortReason.ESTOP: 'estop',
    AbortReason.DISABLED: 'motors disabled',
    AbortReason.WATCHDOG: 'firmware heartbeat watchdog tripped (no host frame within its timeout)',
    AbortReason.HELLO: 'firmware session restarted',
    AbortReason.JOINT_LIMIT: 'a joint left its limit (firmware trip)',
    AbortReason.DRIVER_FAULT: 'motor driver fault (overcurrent or overtemperature)',
    AbortReason.RUNAWAY: 'a joint ran away from its setpoint (firmware trip: encoder or motor '
                         'wired the wrong way round)',
    AbortReason.UNDERVOLTAGE: 'battery below its cutoff (firmware trip): charge it',
}


def nack_reason(code: int) -> str:
    """Return the PulseStatus reason for a NACK error code."""
    try:
        return _NACK_TEXT[ErrorCode(code)]
    except (ValueError, KeyError):
        return f'firmware refused the pulse (error code {code})'


def abort_reason(reason: int) -> str:
    """Return the PulseStatus reason for a PULSE_EVENT abort reason."""
    try:
        return _ABORT_TEXT[AbortReason(reason)]
    except (ValueError, KeyError):
        return f'aborted by the firmware (reason code {reason})'


def check_pulse(pulse: Pulse, joint_limit: float | None = None) -> None:
    """Validate ``pulse`` with the shared limits, tightened to the firmware's joint limit.

    :raises PulseError: naming the field and the limit.
    """
    limits = PulseLimits()
    if joint_limit is not None and joint_limit < limits.gamma_max:
        limits = PulseLimits(gamma_max=joint_limit)
    validate_pulse(pulse, limits)


def to_command(pulse: Pulse) -> PulseCmd:
    """Return the PULSE message for ``pulse`` (ids are sent mod 2^32)."""
    return PulseCmd(int(pulse.id) & 0xFFFFFFFF, pulse.gamma_max, pulse.omega_c, pulse.omega_e,
                    pulse.rest_time)


class PulseQueue:
    """The queue of accepted pulses and the one the firmware is running."""

    def __init__(self, depth: int = QUEUE_DEPTH, ack_timeout: float = 0.5) -> None:
        self.depth = depth
        self.ack_timeout = ack_timeout  # [s]
        self.queue: deque[Pulse] = deque()
        self.current: Pulse | None = None
        self.state: PulseState | None = None
        self._seq: int | None = None
        self._acked = False
        self._sent_at = math.inf

    def __len__(self) -> int:
        return len(self.queue) + (self.current is not None)

    def submit(self, pulse: Pulse, blocked: str = '',
               joint_limit: float | None = None) -> StatusEvent:
        """Validate and queue ``pulse``; ``blocked`` is a reason the backend refuses any pulse."""
        try:
            check_pulse(pulse, joint_limit)
        except PulseError as err:
            return StatusEvent(pulse.id, PulseState.REJECTED, str(err))
        if blocked:
            return StatusEvent(pulse.id, PulseState.REJECTED, blocked)
        if len(self) >= self.depth:
            return StatusEvent(pulse.id, PulseState.REJECTED,
                               f'queue full ({self.depth} pulses)')
        self.queue.append(pulse)
        return StatusEvent(pulse.id, PulseState.QUEUED)

    def next_to_send(self) -> Pulse | None:
        """Return the pulse to send now (and make it current), or None."""
        if self.current is not None or not self.queue:
            return None
        self.current = self.queue.popleft()
        self.state = PulseState.QUEUED
        self._seq, self._acked, self._sent_at = None, False, math.inf
        return self.current

    def sent(self, seq: int, now: float) -> None:
        """Record the host sequence number the current pulse went out with."""
        self._seq, self._sent_at = seq, now

    def on_ack(self, seq: int) -> None:
        """Note the firmware's ACK of the current pulse."""
        if self.current is not None and seq == self._seq:
            self._acked = True

    def on_nack(self, seq: int, code: int) -> list[StatusEvent]:
        """Abort the current pulse if the firmware refused it."""
        if self.current is None or seq != self._seq:
            return []
        return self._finish(PulseState.ABORTED, nack_reason(code))

    def observe(self, pulse_id: int, phase: int, reason: int = 0) -> list[StatusEvent]:
        """Advance the current pulse from a PULSE_EVENT or a TELEMETRY (id, phase) pair.

        Only forward, each state is reported once. Before the ACK only an active phase counts
        (and stands in for an ACK lost on the link: the firmware takes a pulse's id only when
        it accepts it); a finished phase then is a previous pulse's with the same id.
        """
        if self.current is None or pulse_id != (int(self.current.id) & 0xFFFFFFFF):
            return []
        try:
            state = PulseState(int(Phase(phase)))
        except ValueError:
            return []
        if not self._acked:
            if state not in ACTIVE_STATES:
                return []
            self._acked = True
        if state is PulseState.QUEUED or (self.state is not None and state <= self.state):
            return []
        if state is PulseState.ABORTED:
            return self._finish(state, abort_reason(reason))
        if state is PulseState.DONE:
            return self._finish(state, '')
        self.state = state
        return [StatusEvent(self.current.id, state)]

    def poll(self, now: float) -> list[StatusEvent]:
        """Abort the current pulse if its ACK is overdue."""
        if self.current is not None and not self._acked and now - self._sent_at > self.ack_timeout:
            return self._finish(PulseState.ABORTED,
                                f'no acknowledgement from the firmware within '
                                f'{self.ack_timeout:.3g} s')
        return []

    def abort_all(self, reason: str) -> list[StatusEvent]:
        """Abort the current pulse and everything queued, in order."""
        events = []
        if self.current is not None:
            events += self._finish(PulseState.ABORTED, reason)
        events += [StatusEvent(p.id, PulseState.ABORTED, reason) for p in self.queue]
        self.queue.clear()
        return events

    def _finish(self, state: PulseState, reason: str) -> list[StatusEvent]:
        assert self.current is not None
        event = StatusEvent(self.current.id, state, reason)
        self.current, self.state, self._seq, self._acked = None, None, None, False
        return [event]
