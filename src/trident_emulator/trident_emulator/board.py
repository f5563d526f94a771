"""The board around the firmware core: motor drivers, encoders and battery on the sim plant.

Pure (no I/O): :class:`Board` ticks the C++ core with sensor readings of the
``trident_sim.plant.HybridPlant`` and integrates the plant over one tick with the joint torque
the core's PWM duty gives on the linear motor model (docs/model.md#controller), as the real
H-bridges would. :class:`BoardFaults` are the wiring and hardware faults of a first day in the
lab (a reversed encoder or motor, a current-sensor offset, a low battery, a driver's nFAULT,
a hand holding a joint), applied between the plant and the core as the real fault would be.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math
import sys

from trident_emulator.core import FirmwareCore
from trident_sim.params import RobotParams
from trident_sim.plant import HybridPlant, PlantState, SimulationError

TICK = 1e-3  # [s], the firmware's 1 kHz control period
BATTERY_RESISTANCE = 0.05  # [ohm], 3S LiPo internal resistance: the bus voltage sags
# A hand holding a joint: a stiff, damped grip toward the held angle. Beyond the joint limit the
# hand also pushes against the stop's spring, so that the joint sits at the held angle.
HAND_STIFFNESS = 20.0  # [N*m/rad]: the wall's drag on the links holds it back by ~2 deg
HAND_DAMPING = 0.15  # [N*m*s/rad], about critical on one link's inertia


@dataclass
class BoardFaults:
    """Hardware faults the emulated board has now; joint-indexed tuples are (joint 1, joint 2).

    - ``encoder_sign``: -1 = that encoder's A/B wires swapped (counts run backwards);
    - ``motor_sign``: -1 = that motor's leads swapped (+ duty turns the joint to -gamma); the
      current sensor sits between driver and motor, so it still reads like the duty;
    - ``current_offset``: [A] added to that current reading (a sensor not zeroed);
    - ``battery_voltage``: [V] open-circuit battery voltage (None: the robot file's supply);
    - ``driver_fault``: a motor driver holds its nFAULT line low;
    - ``hand``: [rad] a joint held at this angle by hand (None: not held), motors on or off.
    """

    encoder_sign: list[int] = field(default_factory=lambda: [1, 1])
    motor_sign: list[int] = field(default_factory=lambda: [1, 1])
    current_offset: list[float] = field(default_factory=lambda: [0.0, 0.0])
    battery_voltage: float | None = None
    driver_fault: bool = False
    hand: list[float | None] = field(default_factory=lambda: [None, None])

    def active(self) -> list[str]:
        """Return a short name for each fault present (empty: a sound board)."""
        out = [f'{kind} {j + 1}' for j in range(2)
               for kind, bad in (('reversed encoder', self.encoder_sign[j] < 0),
                                 ('reversed motor', self.motor_sign[j] < 0),
                                 ('current offset', self.current_offset[j] != 0.0),
                                 ('hand on joint', self.hand[j] is not None)) if bad]
        if self.battery_voltage is not None:
            out.append(f'battery {self.battery_voltage:g} V')
        if self.driver_fault:
            out.append('driver nFAULT')
        return out


class Board:
    """One emulated Teensy: the firmware core driving the hybrid plant."""

    def __init__(self, params: RobotParams, core: FirmwareCore | None = None,
                 plant: HybridPlant | None = None) -> None:
        self.params = params
        self.core = core if core is not None else FirmwareCore()
        self.plant = plant if plant is not None else HybridPlant(params)
        self.tau = (0.0, 0.0)  # [N*m] joint torques of the last tick
        self.faults = BoardFaults()
        self._fault = False  # the driver fault line, raised for a tick on a plant failure
        self._pending = b''  # output after the last delimiter: the rest of a frame
        self._read_sensors()

    def _read_sensors(self) -> None:
        g1, g2, _, _ = self.plant.joint_readings()
        s, p = self.core.sensors, self.params
        per_count = self.core.rad_per_count
        f = self.faults
        s.count[0] = f.encoder_sign[0] * round(g1 / per_count)
        s.count[1] = f.encoder_sign[1] * round(g2 / per_count)
        # The motor's current, signed like the duty that drives it (the sensor is before the
        # motor's leads, so a swapped motor does not flip it).
        i1 = f.motor_sign[0] * self.tau[0] / p.k_t  # joint-side torque constant
        i2 = f.motor_sign[1] * self.tau[1] / p.k_t
        s.current[0], s.current[1] = i1 + f.current_offset[0], i2 + f.current_offset[1]
        battery = p.v_supply if f.battery_voltage is None else f.battery_voltage
        s.bus_voltage = battery - BATTERY_RESISTANCE * (abs(i1) + abs(i2))
        s.driver_fault = 1 if self._fault or f.driver_fault else 0

    def _hand_torque(self, j: int, gamma: float, rate: float) -> float:
        held = self.faults.hand[j]
        if held is None:
            return 0.0
        p = self.params
        beyond = abs(held) - p.joint_limit
        against_stop = math.copysign(p.stop_stiffness * beyond, held) if beyond > 0.0 else 0.0
        return HAND_STIFFNESS * (held - gamma) - HAND_DAMPING * rate + against_stop

    def tick(self, now_us: int) -> None:
        """Run one firmware tick at ``now_us`` and integrate the plant over it."""
        self._read_sensors()  # at the tick, as the board's ISR does: a fault set since counts
        out = self.core.tick(now_us)
        self._fault = False
        p = self.params
        g1, g2, gd1, gd2 = self.plant.joint_readings()
        m = self.faults.motor_sign
        if out.drive_enable:
            bus = self.core.sensors.bus_voltage
            slope = p.tau_stall / p.omega_nl
            self.tau = (p.tau_stall * m[0] * out.duty[0] * bus / p.v_motor - slope * gd1,
                        p.tau_stall * m[1] * out.duty[1] * bus / p.v_motor - slope * gd2)
        else:
            self.tau = (0.0, 0.0)  # drivers asleep: the motors coast
        try:
            self.plant.advance(TICK, self.tau[0] + self._hand_torque(0, g1, gd1),
                               self.tau[1] + self._hand_torque(1, g2, gd2))
        except SimulationError as err:
            # The plant has no answer (a non-physical state): start it over from rest and
            # tell the firmware as a real board would, through the driver fault line.
            print(f'plant: {err}; reset to rest, driver fault raised', file=sys.stderr,
                  flush=True)
            self.plant.set_state(PlantState())
            self.tau, self._fault = (0.0, 0.0), True

    def take_frames(self) -> list[bytes]:
        """Return the complete frames (each ending in 0x00) the firmware has sent."""
        data = self._pending + self.core.take()
        end = data.rfind(b'\x00') + 1
        self._pending = data[end:]
        return [chunk + b'\x00' for chunk in data[:end].split(b'\x00')[:-1]]

    def drop_output(self) -> None:
        """Discard what the firmware sent (the port is gone)."""
        self.core.take()
        self._pending = b''

    @property
    def session(self) -> bool:
        """Return True once a HELLO opened a session."""
        return self.core.session
