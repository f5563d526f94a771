"""The robot stand-in behind ``sim_node`` (pure core): pulse queue, 1 kHz PD loop and plant.

It follows the backend contract of the driver: motors start disabled, pulses are validated
with :func:`trident_common.pulse.validate_pulse`, queued (16 deep) and run one after another,
each state change is returned as a :class:`StatusEvent`. Simulation errors abort the pulses,
disable the motors and restart the plant at rest where the head is; they never raise.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass, replace
import math

import numpy as np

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
from trident_sim.controller import Phase, PulseCommand, pd_pair
from trident_sim.params import RobotParams
from trident_sim.plant import HybridPlant, PlantState, SimulationError

_PHASE_STATE = {Phase.COMPRESSING: PulseState.COMPRESSING, Phase.EXTENDING: PulseState.EXTENDING,
                Phase.RESTING: PulseState.RESTING, Phase.DONE: PulseState.DONE}



@dataclass(frozen=True)
class Telemetry:
    """What the firmware would report for one control period, SI units."""

    t: float  # [s] simulated time
    gamma: tuple[float, float]  # [rad]
    gamma_dot: tuple[float, float]  # [rad/s]
    tau: tuple[float, float]  # [N*m] applied joint torque
    current: tuple[float, float]  # [A] tau / k_t
    duty: tuple[float, float]  # [-1, 1] from the linear DC-motor model
    bus_voltage: float  # [V]
    enabled: bool
    estop: bool


def start_state(head: tuple[float, float] = (0.0, 0.0), theta1: float = -math.pi / 2,
                gamma: tuple[float, float] = (0.0, 0.0)) -> PlantState:
    """Return a resting plant state from the head position [m], link-1 angle and joints [rad]."""
    th = np.array([theta1, theta1 + gamma[0], theta1 + gamma[0] + gamma[1]], dtype=float)
    return PlantState(theta=th, head=np.asarray(head, dtype=float))


class SimBackend:
    """Pulses in, plant state out; advanced one control period at a time."""

    def __init__(self, params: RobotParams, start: PlantState | None = None,
                 control_rate: float = 1000.0, queue_depth: int = QUEUE_DEPTH,
                 drag: bool = True) -> None:
        self.params = params
        self.dt = 1.0 / control_rate  # [s]
        self.depth = queue_depth
        self.drag = drag
        self.plant = HybridPlant(params, start, drag=drag)
        self.limits = PulseLimits(gamma_max=min(params.joint_limit, PulseLimits().gamma_max))
        self.queue: deque[Pulse] = deque()
        self.current: tuple[Pulse, PulseCommand, int, PulseState] | None = None
        self.enabled = False
        self.estopped = False
        self.ticks = 0
        self.tau = (0.0, 0.0)
        self.errors = 0
        self.last_error = ''
        self.pulses_done = 0

    @property
    def t(self) -> float:
        """Simulated time [s]."""
        return self.ticks * self.dt

    def set_params(self, params: RobotParams) -> None:
        """Swap parameters (gains, slip, ...) keeping the state."""
        self.params = params
        self.plant = self.plant.with_params(params)

    def __len__(self) -> int:
        return len(self.queue) + (self.current is not None)

    def submit(self, pulse: Pulse) -> StatusEvent:
        """Validate and queue ``pulse``; return QUEUED or REJECTED with the reason."""
        try:
            validate_pulse(pulse, self.limits)
        except PulseError as err:
            return StatusEvent(pulse.id, PulseState.REJECTED, str(err), self.t)
        if self.estopped:
            return StatusEvent(pulse.id, PulseState.REJECTED, ESTOP_REASON, self.t)
        if not self.enabled:
            return StatusEvent(pulse.id, PulseState.REJECTED, DISABLED_REASON, self.t)
        if len(self) >= self.depth:
            return StatusEvent(pulse.id, PulseState.REJECTED,
                               f'queue full ({self.depth} pulses)', self.t)
        self.queue.append(pulse)
        return StatusEvent(pulse.id, PulseState.QUEUED, '', self.t)

    def enable(self) -> None:
        """Enable the motors and clear a latched estop."""
        self.enabled, self.estopped = True, False

    def disable(self, reason: str = 'motors disabled') -> list[StatusEvent]:
        """Disable the motors, aborting the running pulse and the queue."""
        self.enabled = False
        return self.abort_all(reason)

    def estop(self) -> list[StatusEvent]:
        """Latch the estop: motors off, everything aborted."""
        self.estopped = True
        return self.disable('estop')

    def abort_all(self, reason: str) -> list[StatusEvent]:
        """Abort the running pulse and every queued one."""
        events = []
        if self.current is not None:
            events.append(StatusEvent(self.current[0].id, PulseState.ABORTED, reason, self.t))
            self.current = None
        events += [StatusEvent(p.id, PulseState.ABORTED, reason, self.t) for p in self.queue]
        self.queue.clear()
        return events

    def tick(self) -> list[StatusEvent]:
        """Run one control period: command, PD torque (held), plant step."""
        events: list[StatusEvent] = []
        if self.current is None and self.queue and self.enabled:
            pulse = self.queue.popleft()
            self.current = (pulse, PulseCommand(pulse), self.ticks, PulseState.QUEUED)
        gc = wc = 0.0
        if self.current is not None:
            pulse, cmd, start, last = self.current
            gc, wc, phase = cmd.sample((self.ticks - start) * self.dt)
            state = _PHASE_STATE[phase]
            if state is not last:
                # Report every state passed (a short segment can fit in one period).
                for s in (PulseState.COMPRESSING, PulseState.EXTENDING, PulseState.RESTING,
                          PulseState.DONE):
                    if last < s <= state and not (s is PulseState.RESTING
                                                  and pulse.rest_time == 0.0):
                        events.append(StatusEvent(pulse.id, s, '', self.t))
                self.current = (pulse, cmd, start, state)
            if state is PulseState.DONE:
                self.current = None
                self.pulses_done += 1
        if self.enabled:
            self.tau = pd_pair(gc, wc, *self.plant.joint_readings(), self.params)
        else:
            self.tau = (0.0, 0.0)
        try:
            self.plant.advance(self.dt, *self.tau)
        except SimulationError as err:
            events += self._fault(str(err))
        self.ticks += 1
        return events

    def _fault(self, text: str) -> list[StatusEvent]:
        self.errors += 1
        self.last_error = f't = {self.t:.3f} s: {text}'
        events = self.disable(f'simulation error: {text}')
        s = self.plant.state
        head = s.head if np.all(np.isfinite(s.head)) else np.zeros(2)
        self.plant.set_state(replace(start_state(tuple(head)), t=self.t + self.dt))
        self.tau = (0.0, 0.0)
        return events

    def telemetry(self) -> Telemetry:
        """Return the current joint readings and motor-side estimates."""
        p = self.params
        g1, g2, gd1, gd2 = self.plant.joint_readings()
        tau = self.tau
        current = (tau[0] / p.k_t, tau[1] / p.k_t)
        slope = p.tau_stall / p.omega_nl
        full = p.v_ratio * p.tau_stall  # stall torque at full duty
        if self.enabled:
            duty = tuple(max(-1.0, min(1.0, (t + slope * w) / full))
                         for t, w in ((tau[0], gd1), (tau[1], gd2)))
        else:
            duty = (0.0, 0.0)
        return Telemetry(self.t, (g1, g2), (gd1, gd2), tau, current, duty, p.v_supply,
                         self.enabled, self.estopped)
