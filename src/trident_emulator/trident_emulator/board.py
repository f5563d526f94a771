"""The board around the firmware core: motor drivers, encoders and battery on the sim plant.

Pure (no I/O): :class:`Board` ticks the C++ core with sensor readings of the
``trident_sim.plant.HybridPlant`` and integrates the plant over one tick with the joint torque
the core's PWM duty gives on the linear motor model (docs/model.md#controller), as the real
H-bridges would.
"""
from __future__ import annotations

import sys

from trident_emulator.core import FirmwareCore
from trident_sim.params import RobotParams
from trident_sim.plant import HybridPlant, PlantState, SimulationError

TICK = 1e-3  # [s], the firmware's 1 kHz control period
BATTERY_RESISTANCE = 0.05  # [ohm], 3S LiPo internal resistance: the bus voltage sags


class Board:
    """One emulated Teensy: the firmware core driving the hybrid plant."""

    def __init__(self, params: RobotParams, core: FirmwareCore | None = None,
                 plant: HybridPlant | None = None) -> None:
        self.params = params
        self.core = core if core is not None else FirmwareCore()
        self.plant = plant if plant is not None else HybridPlant(params)
        self.tau = (0.0, 0.0)  # [N*m] joint torques of the last tick
        self._fault = False  # the driver fault line, raised for a tick on a plant failure
        self._pending = b''  # output after the last delimiter: the rest of a frame
        self._read_sensors()

    def _read_sensors(self) -> None:
        g1, g2, _, _ = self.plant.joint_readings()
        s, p = self.core.sensors, self.params
        per_count = self.core.rad_per_count
        s.count[0], s.count[1] = round(g1 / per_count), round(g2 / per_count)
        i1, i2 = self.tau[0] / p.k_t, self.tau[1] / p.k_t  # joint-side torque constant
        s.current[0], s.current[1] = i1, i2
        s.bus_voltage = p.v_supply - BATTERY_RESISTANCE * (abs(i1) + abs(i2))
        s.driver_fault = 1 if self._fault else 0

    def tick(self, now_us: int) -> None:
        """Run one firmware tick at ``now_us`` and integrate the plant over it."""
        out = self.core.tick(now_us)
        self._fault = False
        p = self.params
        _, _, gd1, gd2 = self.plant.joint_readings()
        if out.drive_enable:
            bus = self.core.sensors.bus_voltage
            slope = p.tau_stall / p.omega_nl
            self.tau = (p.tau_stall * out.duty[0] * bus / p.v_motor - slope * gd1,
                        p.tau_stall * out.duty[1] * bus / p.v_motor - slope * gd2)
        else:
            self.tau = (0.0, 0.0)  # drivers asleep: the motors coast
        try:
            self.plant.advance(TICK, self.tau[0], self.tau[1])
        except SimulationError as err:
            # The plant has no answer (a non-physical state): start it over from rest and
            # tell the firmware as a real board would, through the driver fault line.
            print(f'plant: {err}; reset to rest, driver fault raised', file=sys.stderr,
                  flush=True)
            self.plant.set_state(PlantState())
            self.tau, self._fault = (0.0, 0.0), True
        self._read_sensors()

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
