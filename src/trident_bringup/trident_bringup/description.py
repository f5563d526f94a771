"""The one description of the Trident node set, used by the launch file and by ``bringup``.

Pure Python (no rclpy, no launch): ``describe(options)`` returns the processes to start, each
with its package, executable, node name, parameter files and inline parameters. The backend
argument swaps the simulator for the driver (robot) or for the driver plus the firmware emulator
on a pseudo-terminal; the other nodes, topics and parameters stay the same.
"""
from __future__ import annotations

from collections.abc import Mapping
import dataclasses
from dataclasses import dataclass, field
import enum
import os
import pathlib

from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

from trident_common import names
from trident_common.ros_access import ACCESS_ARGUMENTS, Access, AccessError

BRINGUP_PACKAGE = 'trident_bringup'
BRINGUP_CONFIG = 'trident.yaml'  # bringup-level parameters, keyed by node name
DEFAULT_PORT = names.ROBOT_PORT  # the udev rule's /dev/trident (trident_driver/udev)
EMULATOR_PORT = '/tmp/trident_emulator_tty'  # symlink the emulator creates to its pty (stem)


class DescriptionError(ValueError):
    """A bringup option is invalid or a configuration file is missing."""


class Backend(enum.Enum):
    """What stands behind the backend topics and services (docs/contract.md#backends)."""

    SIM = 'sim'
    ROBOT = 'robot'
    EMULATOR = 'emulator'


@dataclass(frozen=True)
class LaunchArgument:
    """A launch argument (also a ``bringup`` flag): name, default as text, description."""

    name: str
    default: str
    description: str


def emulator_port(namespace: str = '/') -> str:
    """Return the emulator's pty symlink: one per user and namespace, so none collide."""
    ns = names.check_namespace(namespace)
    suffix = '' if ns == '/' else '_' + ns[1:].replace('/', '_')
    return f'{EMULATOR_PORT}_{os.getuid()}{suffix}'


LAUNCH_ARGUMENTS = (
    LaunchArgument('backend', Backend.SIM.value,
                   'sim (simulated robot), robot (driver_node on the Teensy serial port) or '
                   'emulator (driver_node + teensy_emulator on a pseudo-terminal)'),
    LaunchArgument('port', '',
                   f'serial port of the Teensy (path or glob); robot default {DEFAULT_PORT}, '
                   f'emulator default {EMULATOR_PORT}_<uid>[_<namespace>] (the pty symlink)'),
    LaunchArgument('record', 'false', 'also run the recorder (rosbag2, MCAP) on the Trident '
                   'topics'),
    LaunchArgument('bag', '', 'bag folder for record:=true (default rosbag2_<date>-<time>)'),
    LaunchArgument('real_time_factor', '1.0',
                   'sim only: simulated seconds per wall second (0 = as fast as possible)'),
    # docs/model.md#profiles: a name resolves to trident_description's robot_NAME.yaml
    LaunchArgument('robot', 'printed',
                   'sim only: robot profile (printed: the robot file as the paper prints it, '
                   'paper_fit: fitted to its experiments; docs/model.md#profiles) or a '
                   'robot-file overlay path (sim_node params_file)'),
    LaunchArgument('telemetry_rate', '200.0',
                   'JointState/MotorState rate of the backend [Hz], 1..1000'),
    LaunchArgument('config', '', f'bringup parameter file (default share/{BRINGUP_PACKAGE}/'
                   f'config/{BRINGUP_CONFIG})'),
    LaunchArgument('namespace', '', 'ROS namespace of the robot (e.g. r1): its nodes, topics, '
                   'services and actions under /r1, its frames prefixed r1/'),
    # who can reach the nodes (docs/contract.md#who-can-command-the-robot)
    *(LaunchArgument(a.name, a.default, a.description) for a in ACCESS_ARGUMENTS),
)


@dataclass(frozen=True)
class NodeSpec:
    """One process of the bringup."""

    package: str
    executable: str
    name: str  # ROS node name; '' for a plain process (the emulator)
    param_files: tuple[str, ...] = ()
    parameters: Mapping[str, object] = field(default_factory=dict)
    arguments: tuple[str, ...] = ()  # command-line arguments before --ros-args
    ready_file: str = ''  # start the next process only once this path exists
    namespace: str = '/'  # absolute ROS namespace of the node

    @property
    def is_ros_node(self) -> bool:
        """Whether the process is a ROS node (takes ``--ros-args``)."""
        return bool(self.name)

    @property
    def remappings(self) -> tuple[tuple[str, str], ...]:
        """Return the node's topic remappings: a namespaced robot keeps its own ``/clock``.

        ``/clock`` is global by ROS convention, but each simulated robot runs its own sim: two
        of them on one domain would each feed every ``use_sim_time`` node both clocks.
        """
        if self.namespace == '/':
            return ()
        return ((names.CLOCK, f'{self.namespace}{names.CLOCK}'),)

    def ros_arguments(self) -> list[str]:
        """Return the ``--ros-args`` part of the command line (as ``ros2 run`` would get it)."""
        if not self.is_ros_node:
            return []
        out = ['--ros-args', '-r', f'__node:={self.name}']
        if self.namespace != '/':
            out += ['-r', f'__ns:={self.namespace}']
        for source, target in self.remappings:
            out += ['-r', f'{source}:={target}']
        for path in self.param_files:
            out += ['--params-file', path]
        for key, value in self.parameters.items():
            out += ['-p', f'{key}:={format_param(value)}']
        return out


def format_param(value: object) -> str:
    """Return ``value`` as a ``-p name:=value`` YAML literal."""
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, (list, tuple)):
        return '[' + ', '.join(format_param(v) for v in value) + ']'
    if isinstance(value, float):
        return repr(value)
    return str(value)


@dataclass(frozen=True)
class BringupOptions:
    """Everything the description depends on (the launch arguments, parsed)."""

    backend: Backend = Backend.SIM
    port: str = ''
    record: bool = False
    bag: str = ''
    real_time_factor: float = 1.0
    robot: str = 'printed'  # robot profile or overlay path of the sim (docs/model.md#profiles)
    telemetry_rate: float = 200.0
    config: str = ''
    namespace: str = ''
    access: Access = Access()  # discovery range, static peers, SROS2 enclave of the nodes

    @classmethod
    def from_strings(cls, values: Mapping[str, str]) -> BringupOptions:
        """Parse launch-argument strings (unknown keys are an error).

        :raises DescriptionError: naming the bad argument.
        """
        known = {a.name for a in LAUNCH_ARGUMENTS}
        unknown = sorted(set(values) - known)
        if unknown:
            raise DescriptionError(f'unknown bringup argument(s): {", ".join(unknown)}')
        merged = {a.name: a.default for a in LAUNCH_ARGUMENTS} | dict(values)
        try:
            backend = Backend(merged['backend'])
        except ValueError:
            raise DescriptionError(f'backend {merged["backend"]!r}: use one of '
                                   f'{", ".join(b.value for b in Backend)}') from None
        record = merged['record'].strip().lower()
        if record not in ('true', 'false', '1', '0'):
            raise DescriptionError(f'record {merged["record"]!r}: use true or false')
        floats = {}
        for name in ('real_time_factor', 'telemetry_rate'):
            try:
                floats[name] = float(merged[name])
            except ValueError:
                raise DescriptionError(f'{name} {merged[name]!r} is not a number') from None
        try:
            access = Access.from_strings(merged)
        except AccessError as exc:
            raise DescriptionError(str(exc)) from None
        return cls(backend=backend, port=merged['port'], record=record in ('true', '1'),
                   bag=merged['bag'], config=merged['config'], namespace=merged['namespace'],
                   robot=merged['robot'], access=access, **floats)

    def __post_init__(self) -> None:
        if self.real_time_factor < 0.0:
            raise DescriptionError(f'real_time_factor {self.real_time_factor} must be >= 0')
        if not self.robot.strip():
            raise DescriptionError('robot is empty: name a profile (printed, paper_fit) or an '
                                   'overlay file')
        if not 1.0 <= self.telemetry_rate <= 1000.0:
            raise DescriptionError(f'telemetry_rate {self.telemetry_rate} Hz outside 1..1000')
        try:
            names.check_namespace(self.namespace)
        except names.NamespaceError as exc:
            raise DescriptionError(str(exc)) from None

    @property
    def ros_namespace(self) -> str:
        """The absolute namespace ('/' for none)."""
        return names.check_namespace(self.namespace)


def share_file(package: str, *parts: str) -> str:
    """Return an installed ``share/<package>/...`` file.

    :raises DescriptionError: when the package or the file is not installed.
    """
    try:
        path = pathlib.Path(get_package_share_directory(package), *parts)
    except PackageNotFoundError:
        raise DescriptionError(f'package {package} is not installed (source the workspace)'
                               ) from None
    if not path.is_file():
        raise DescriptionError(f'{path} not found (rebuild: bash env/setup.sh)')
    return str(path)


def bringup_config(options: BringupOptions) -> str:
    """Return the bringup parameter file to use."""
    if options.config:
        if not os.path.isfile(options.config):
            raise DescriptionError(f'config {options.config}: no such file')
        return os.path.abspath(options.config)
    return share_file(BRINGUP_PACKAGE, 'config', BRINGUP_CONFIG)


def robot_overlay(options: BringupOptions) -> str:
    """Return the sim's ``params_file``: a profile name as given, an overlay file absolute.

    A name has no ``/`` or ``.`` (trident_sim.params.PROFILE_NAME); sim_node resolves it and
    refuses an unknown one, naming the known profiles.
    """
    if '/' not in options.robot and '.' not in options.robot:
        return options.robot
    if not os.path.isfile(options.robot):
        raise DescriptionError(f'robot {options.robot}: no such file (a profile name has no '
                               '/ or .)')
    return os.path.abspath(options.robot)


def describe(options: BringupOptions) -> list[NodeSpec]:
    """Return the processes of the bringup in start order (recorder, backend, mocap, gait)."""
    config = bringup_config(options)
    sim = options.backend is Backend.SIM
    # The sim publishes /clock and stamps with simulated time; everyone else follows it.
    common: dict[str, object] = {'use_sim_time': sim}
    ns = options.ros_namespace
    # per-robot frame ids (r1/head), as robot_state_publisher's frame_prefix
    framed = {'frame_prefix': names.frame_prefix(ns)} if ns != '/' else {}
    specs: list[NodeSpec] = []
    if sim:
        sim_yaml = share_file('trident_sim', 'config', 'sim_node.yaml')
        specs.append(NodeSpec('trident_sim', 'sim_node', 'sim_node', (sim_yaml, config), {
            'use_sim_time': False, 'publish_clock': True,
            'real_time_factor': options.real_time_factor,
            'telemetry_rate': options.telemetry_rate,
            # sim_node resolves the profile name and refuses an unknown one, naming the known
            'params_file': robot_overlay(options), **framed}))
    else:
        port = options.port or (emulator_port(ns) if options.backend is Backend.EMULATOR
                                else DEFAULT_PORT)
        if options.backend is Backend.EMULATOR:
            # --mocap: the emulator also stands in for the Vicon bridge (head markers), in the
            # robot's namespace like every node
            specs.append(NodeSpec('trident_emulator', 'teensy_emulator', '',
                                  arguments=('--link', port, '--mocap', '--namespace', ns),
                                  ready_file=port))
        driver_yaml = share_file('trident_driver', 'config', 'driver.yaml')
        specs.append(NodeSpec('trident_driver', 'driver_node', 'driver_node',
                              (driver_yaml, config), {
                                  **common, 'port': port,
                                  'telemetry_rate': options.telemetry_rate}))
    # robot_description and the chain's TF (the launch-only view uses robot_state_publisher
    # where installed; the bringup runs the same executables everywhere), and the markers
    # (state_publisher takes the backend's 20 Hz telemetry batches, not 200-1000 Hz joint states)
    for exe, extra in (('state_publisher', {'joint_input': 'telemetry_batch'}),
                       ('visualizer', {})):
        specs.append(NodeSpec('trident_description', exe, exe,
                              (share_file('trident_description', 'config', f'{exe}.yaml'),
                               config), {**common, **framed, **extra}))
    specs.append(NodeSpec('trident_mocap', 'mocap_node', 'mocap_node',
                          (share_file('trident_mocap', 'config', 'mocap.yaml'), config),
                          {**common, **framed}))
    specs.append(NodeSpec('trident_gait', 'gait_node', 'gait_node',
                          (share_file('trident_gait', 'config', 'gait.yaml'), config), common))
    if options.record:  # first, so it subscribes as the other nodes' topics appear
        specs.insert(0, NodeSpec(BRINGUP_PACKAGE, 'record', 'trident_recorder',
                                 arguments=('-o', options.bag) if options.bag else ()))
    return [dataclasses.replace(s, namespace=ns) for s in specs]


BACKEND_NODES = frozenset({('trident_sim', 'sim_node'), ('trident_driver', 'driver_node')})


def is_backend(spec: NodeSpec) -> bool:
    """Whether ``spec`` is the backend node (it serves ``trident/enable`` and claims the name)."""
    return (spec.package, spec.executable) in BACKEND_NODES


def with_backend_token(specs: list[NodeSpec], token: str) -> list[NodeSpec]:
    """Return ``specs`` with the backend claiming its namespace under ``token``.

    The bringup's probe tells its own backend's claim from another's by this token
    (docs/contract.md#one-backend-per-namespace).
    """
    return [dataclasses.replace(s, parameters={**s.parameters, 'backend_token': token})
            if is_backend(s) else s for s in specs]


def published_topics(options: BringupOptions) -> tuple[str, ...]:
    """Return the topics the described nodes publish (the recorder waits to be on all)."""
    relative = (names.JOINT_STATES, names.MOTOR_STATE, names.PULSE_STATUS, names.DIAGNOSTICS,
              names.HEAD_POSE, names.JUMP_METRICS, names.GAIT_PULSE, names.GAIT_STATE,
              names.TF, names.TF_STATIC, names.ROBOT_DESCRIPTION, names.VISUALIZATION,
              names.BACKEND_CLAIM)
    # On the robot the lab's Vicon bridge publishes the markers, not a described node.
    relative += () if options.backend is Backend.ROBOT else (names.MOCAP_MARKERS,)
    return tuple(names.absolute(t, options.ros_namespace) for t in relative)
