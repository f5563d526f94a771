"""Known robots and recorded-jump writers shared by the calibration tests (conftest fixtures)."""
from __future__ import annotations

from dataclasses import replace
import math
import pathlib

import numpy as np

from trident_common import names
from trident_common.pulse import Pulse
from trident_sim.params import RobotParams
from trident_sim.studies.recordings import _typestore

BASE = RobotParams()
# The lab's robot: stickier spines, more slip, a weaker motor (issue 17).
TRUTH = replace(BASE, c_y=1.5 * BASE.c_y, slip=0.007, tau_stall=0.85 * BASE.tau_stall)
TRUE = {'c_y': TRUTH.c_y, 'slip': TRUTH.slip, 'stall_scale': 0.85, 'speed_scale': 1.1}
# A motor that differs in stall torque and no-load speed only (the current-residual check).
MOTOR_TRUTH = replace(BASE, tau_stall=0.85 * BASE.tau_stall, omega_nl=1.1 * BASE.omega_nl)
DEG = math.pi / 180
# The regimes a lab records, fast to simulate: vertical at omega_E 900 and 500 (micro-hops
# after the apex re-attachment), lateral, and a mid one (gamma_max, omega_c, omega_e in deg).
LAB_KINDS = ((90, 1000, 900), (50, -2000, 900), (90, -1000, 500), (70, 1500, 700))


# The model floats the head through the rest (c_y 0.675 N > m*g'); with rests just over the
# 0.1 s the net rise is averaged on, 4 jumps no longer separate C_y from the slip (-0.984).
def lab_pulses(n: int, rest_time: float = 0.3) -> list[Pulse]:
    return [Pulse(g * DEG, w * DEG, e * DEG, rest_time, id=k)
            for k, (g, w, e) in enumerate(LAB_KINDS[k % len(LAB_KINDS)] for k in range(n))]


def write_bag(path: pathlib.Path, raw, *, drop_topic: str | None = None,
              gap: tuple[float, float] | None = None, motors: bool = True) -> None:
    """Write a rosbag2 bag (MCAP) of a raw recording as the stack's recorder would."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    store = _typestore()
    T = store.types

    def header(t):
        sec = int(math.floor(t))
        return T['std_msgs/msg/Header'](stamp=T['builtin_interfaces/msg/Time'](
            sec=sec, nanosec=int(round((t - sec) * 1e9))), frame_id='')

    epoch = 1000.0  # [s] bag time of the recording's t = 0
    rows = []
    for k, (pulse, t0) in enumerate(zip(raw.pulses, raw.starts, strict=True)):
        rows.append((names.GAIT_PULSE, 'trident_msgs/msg/GaitPulse', t0 - 0.01, T[
            'trident_msgs/msg/GaitPulse'](header=header(epoch + t0 - 0.01), id=k,
                                          gamma_max=pulse.gamma_max, omega_c=pulse.omega_c,
                                          omega_e=pulse.omega_e, rest_time=pulse.rest_time)))
        for state, t in ((1, t0), (4, t0 + pulse.gamma_max / abs(pulse.omega_c)
                                   + pulse.gamma_max / pulse.omega_e + pulse.rest_time)):
            rows.append((names.PULSE_STATUS, 'trident_msgs/msg/PulseStatus', t, T[
                'trident_msgs/msg/PulseStatus'](header=header(epoch + t), id=k, state=state,
                                                reason='')))
    for t, g, i in zip(raw.t_joint, raw.gamma, raw.current, strict=True):
        if gap and gap[0] <= t < gap[1]:
            continue
        rows.append((names.JOINT_STATES, 'sensor_msgs/msg/JointState', t, T[
            'sensor_msgs/msg/JointState'](header=header(epoch + t), name=['joint1', 'joint2'],
                                          position=np.array(g), velocity=np.zeros(2),
                                          effort=np.zeros(2))))
        if motors:
            rows.append((names.MOTOR_STATE, 'trident_msgs/msg/MotorState', t, T[
                'trident_msgs/msg/MotorState'](header=header(epoch + t), current=np.array(i),
                                               duty=np.zeros(2), torque=i * BASE.k_t,
                                               bus_voltage=11.1, enabled=True, estop=False)))
    for n, (t, world) in enumerate(zip(raw.t_marker, raw.markers, strict=True)):
        rows.append((names.MOCAP_MARKERS, 'trident_msgs/msg/MarkerSet', t, T[
            'trident_msgs/msg/MarkerSet'](header=header(epoch + t), frame_number=n,
                                          names=list(names.HEAD_MARKERS),
                                          positions=[T['geometry_msgs/msg/Point'](
                                              x=p[0], y=p[1], z=p[2]) for p in world],
                                          occluded=np.zeros(4, bool))))
    rows = [r for r in rows if r[0] != drop_topic]
    rows.sort(key=lambda r: r[2])
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conns = {}
        for topic, msgtype, t, msg in rows:
            if topic not in conns:  # the recorder stores absolute names
                conns[topic] = writer.add_connection(names.absolute(topic), msgtype,
                                                     typestore=store)
            writer.write(conns[topic], int((epoch + t) * 1e9),
                         store.serialize_cdr(msg, msgtype))
