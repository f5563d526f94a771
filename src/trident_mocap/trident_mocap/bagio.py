"""rosbag2 access with rosbags: trident_msgs type registration and reading a capture from a bag.

``trident_typestore()`` is the reusable part: a rosbags Jazzy typestore with every installed
trident_msgs type registered from its ``.msg`` file, for any reader or writer of Trident bags.
"""
from __future__ import annotations

from collections.abc import Iterable
import pathlib
from typing import Any

from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
import numpy as np
from rosbags.highlevel import AnyReader, AnyReaderError
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from trident_common import names
from trident_mocap.analysis import Capture, capture_from_markers
from trident_mocap.markers import MarkerConfig, build_track
from trident_mocap.metrics import Telemetry
from trident_mocap.samples import (
    SampleError,
    frames_from_stamps,
    heading_from_quat,
    joint_sample,
    marker_sample,
    motor_sample,
    pose_sample,
    stack_markers,
)

TRIDENT_PACKAGES = ('trident_msgs',)


class BagError(RuntimeError):
    """A bag cannot be opened or holds nothing to analyse."""


def msg_types(packages: Iterable[str] = TRIDENT_PACKAGES) -> dict[str, Any]:
    """Return rosbags type definitions parsed from the installed ``.msg`` files of packages.

    :raises BagError: if a package is not installed.
    """
    types: dict[str, Any] = {}
    for package in packages:
        try:
            share = pathlib.Path(get_package_share_directory(package))
        except PackageNotFoundError:
            raise BagError(f'package {package!r} not found: source the workspace '
                           '(install/setup.bash)') from None
        for path in sorted((share / 'msg').glob('*.msg')):
            types.update(get_types_from_msg(path.read_text(), f'{package}/msg/{path.stem}'))
    return types


def trident_typestore(packages: Iterable[str] = TRIDENT_PACKAGES) -> Any:
    """Return a rosbags ROS 2 Jazzy typestore with the trident_msgs types registered."""
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(msg_types(packages))
    return store


def _read_topics(path: pathlib.Path, topics: Iterable[str]) -> dict[str, list[Any]]:
    """Deserialize every message of ``topics`` in a rosbag2 directory (MCAP or sqlite3).

    ``topics`` are the relative names of ``trident_common.names``, found in the root namespace;
    the result is keyed by them.
    """
    wanted = {names.absolute(t): t for t in topics}
    out: dict[str, list[Any]] = {t: [] for t in wanted.values()}
    try:
        with AnyReader([path], default_typestore=trident_typestore()) as reader:
            conns = [c for c in reader.connections if c.topic in wanted]
            for conn, _, raw in reader.messages(connections=conns):
                out[wanted[conn.topic]].append(reader.deserialize(raw, conn.msgtype))
    except AnyReaderError as exc:
        raise BagError(f'{path}: cannot read the bag: {exc}') from None
    return out


def _telemetry(joint_msgs: list[Any], motor_msgs: list[Any], notes: list[str]
               ) -> Telemetry | None:
    rows = []
    for msg in joint_msgs:
        try:
            rows.append(joint_sample(msg, names.JOINT_NAMES))
        except SampleError as exc:
            notes.append(f'{names.JOINT_STATES}: {exc}')
    if len(rows) < 2:
        return None
    efforts = [r[3] for r in rows]
    torque = np.array(efforts) if all(e is not None for e in efforts) else None
    motors = [motor_sample(m) for m in motor_msgs]
    return Telemetry.from_streams(
        np.array([r[0] for r in rows]), np.array([r[1] for r in rows]),
        np.array([r[2] for r in rows]), torque=torque,
        current_t=np.array([m[0] for m in motors]) if motors else None,
        current=np.array([m[1] for m in motors]) if motors else None)


def read_bag_capture(path: str | pathlib.Path, config: MarkerConfig, *,
                     use_telemetry: bool = True, rate: float = 100.0) -> Capture:
    """Read a capture from a rosbag2 directory.

    Uses /trident/mocap/markers when present, otherwise /trident/head_pose (already in the wall
    frame); /joint_states and /trident/motor_state, when present, give the motor work.

    :raises BagError: if the bag cannot be read or holds neither topic.
    """
    path = pathlib.Path(path)
    if not path.exists():
        raise BagError(f'{path}: no such bag directory')
    data = _read_topics(path, (names.MOCAP_MARKERS, names.HEAD_POSE, names.JOINT_STATES,
                               names.MOTOR_STATE))
    notes: list[str] = []
    tel = _telemetry(data[names.JOINT_STATES], data[names.MOTOR_STATE],
                     notes) if use_telemetry else None
    if data[names.MOCAP_MARKERS]:
        samples = []
        for msg in data[names.MOCAP_MARKERS]:
            try:
                samples.append(marker_sample(msg))
            except SampleError as exc:
                notes.append(f'{names.MOCAP_MARKERS}: {exc}')
        frames, stamps, pos, labels = stack_markers(samples)
        capture = capture_from_markers(frames, stamps, pos, labels, config, telemetry=tel,
                                       source=str(path))
    elif data[names.HEAD_POSE]:
        poses = [pose_sample(m) for m in data[names.HEAD_POSE]]
        stamps = np.array([p[0] for p in poses])
        xy = np.array([p[1][:2] for p in poses])
        heading = heading_from_quat(np.array([p[2] for p in poses]))
        track = build_track(frames_from_stamps(stamps, rate), stamps, xy, heading,
                            config.max_gap)
        capture = Capture(track=track, telemetry=tel, source=str(path))
    else:
        raise BagError(f'{path}: neither {names.absolute(names.MOCAP_MARKERS)} nor '
                       f'{names.absolute(names.HEAD_POSE)} in the '
                       'bag')
    capture.notes.extend(notes)
    return capture
