"""Who can command the robot: the environment the bringup and the launch files give the nodes.

docs/contract.md#who-can-command-the-robot. LOCALHOST discovery unless an argument widens it,
ROS_STATIC_PEERS for a second machine, an SROS2 enclave; the robot's port /dev/trident.
"""
from __future__ import annotations

import importlib.util
import pathlib
import sys
import types

import pytest

from trident_bringup.bringup_cli import build_parser, options_from_args
from trident_bringup.description import (
    LAUNCH_ARGUMENTS,
    Backend,
    BringupOptions,
    DescriptionError,
    NodeSpec,
    describe,
)
from trident_bringup.launcher import Bringup, child_environment
from trident_common.ros_access import ACCESS_ARGUMENTS, Access, AccessError, ros_environment

SRC = pathlib.Path(__file__).resolve().parents[2]
ACCESS = [('discovery_range', 'LOCALHOST'), ('static_peers', ''), ('enclave', ''),
          ('keystore', '')]
LAUNCH_FILES = sorted(SRC.glob('*/launch/*.launch.py'))
SECURITY = ('ROS_SECURITY_ENABLE', 'ROS_SECURITY_STRATEGY', 'ROS_SECURITY_KEYSTORE',
            'ROS_SECURITY_ENCLAVE_OVERRIDE')


@pytest.fixture
def keystore(tmp_path: pathlib.Path) -> pathlib.Path:
    """A keystore with the enclave /trident (the layout ros2 security create_enclave makes)."""
    (tmp_path / 'keys' / 'enclaves' / 'trident').mkdir(parents=True)
    return tmp_path / 'keys'


def test_by_default_the_nodes_discover_on_this_computer_only():
    base = {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET', 'ROS_DOMAIN_ID': '7', 'HOME': '/h'}
    env = ros_environment({}, base)
    assert env == {**base, 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
    assert not set(SECURITY) & set(env) and 'ROS_STATIC_PEERS' not in env
    assert Access().environment() == {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}


def test_the_arguments_widen_it_name_peers_and_turn_sros2_on(keystore):
    env = ros_environment({'discovery_range': 'subnet'}, {})
    assert env == {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET'}
    env = ros_environment({'static_peers': '192.168.1.20; vicon-pc ;'}, {})
    assert env == {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST',
                   'ROS_STATIC_PEERS': '192.168.1.20;vicon-pc'}
    shell = {'ROS_STATIC_PEERS': 'desk-pc', 'ROS_SECURITY_KEYSTORE': str(keystore)}
    assert ros_environment({}, shell)['ROS_STATIC_PEERS'] == 'desk-pc'  # the shell's stays
    env = ros_environment({'enclave': '/trident'}, shell)
    assert {k: env[k] for k in SECURITY} == {
        'ROS_SECURITY_ENABLE': 'true', 'ROS_SECURITY_STRATEGY': 'Enforce',
        'ROS_SECURITY_KEYSTORE': str(keystore), 'ROS_SECURITY_ENCLAVE_OVERRIDE': '/trident'}
    env = ros_environment({'enclave': '/trident', 'keystore': str(keystore)}, {})
    assert env['ROS_SECURITY_KEYSTORE'] == str(keystore)


@pytest.mark.parametrize('values, match', [
    ({'discovery_range': 'everywhere'},
     r"discovery_range 'everywhere': use one of LOCALHOST, SUBNET, OFF, SYSTEM_DEFAULT"),
    ({'static_peers': 'lab 2'}, r"static_peers: 'lab 2' is not a host name or address"),
    ({'static_peers': 'lab2', 'discovery_range': 'OFF'}, r'static_peers with discovery_range '
     r'OFF'),
    ({'enclave': 'trident'}, r"enclave 'trident': an enclave path starts with /"),
    ({'enclave': '/trident'}, r'enclave /trident: no keystore \(give keystore:=DIR or set '
     r'ROS_SECURITY_KEYSTORE\)'),
    ({'enclave': '/robot', 'keystore': 'KEYS'}, r'enclave /robot: not in the keystore .*keys '
     r'\(make it with: ros2 security create_enclave .*keys /robot\)'),
])
def test_an_unusable_access_is_refused_naming_it(values, match, keystore):
    values = {k: v.replace('KEYS', str(keystore)) for k, v in values.items()}
    with pytest.raises(AccessError, match=match):
        Access.from_strings(values, environ={})
    with pytest.raises(DescriptionError, match=match):  # the bringup: exit 2 with the message
        BringupOptions.from_strings(values)


def test_the_bringup_flags_are_the_access_arguments(keystore):
    assert [(a.name, a.default) for a in LAUNCH_ARGUMENTS][-4:] == ACCESS
    assert [(a.name, a.default) for a in ACCESS_ARGUMENTS] == ACCESS
    args = build_parser().parse_args(['--backend', 'robot', '--discovery-range', 'SUBNET',
                                      '--static-peers', 'vicon-pc', '--enclave', '/trident',
                                      '--keystore', str(keystore)])
    access = options_from_args(args).access
    assert access == Access('SUBNET', ('vicon-pc',), '/trident', str(keystore))
    assert options_from_args(build_parser().parse_args([])).access == Access()


def test_the_bringup_gives_its_processes_localhost_discovery(ros_domain, monkeypatch):
    """A real child of the bringup, its environment read back from /proc."""
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'SUBNET')  # a lab shell's
    assert child_environment()['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    wide = child_environment(Access('SUBNET', ('vicon-pc',)))
    assert (wide['ROS_AUTOMATIC_DISCOVERY_RANGE'], wide['ROS_STATIC_PEERS']) == ('SUBNET',
                                                                                 'vicon-pc')
    for environment, expected in ((None, ('LOCALHOST', None)), (wide, ('SUBNET', 'vicon-pc'))):
        spec = NodeSpec('trident_description', 'state_publisher', 'state_publisher')
        bringup = Bringup([spec], report=lambda _text: None, environment=environment)
        bringup.start()
        try:
            pid = bringup.running[0].process.pid
            raw = pathlib.Path(f'/proc/{pid}/environ').read_bytes().split(b'\0')
            env = dict(e.decode().split('=', 1) for e in raw if b'=' in e)
        finally:
            bringup.stop()
        got = (env['ROS_AUTOMATIC_DISCOVERY_RANGE'], env.get('ROS_STATIC_PEERS'))
        assert got == expected
        assert env['ROS_DOMAIN_ID'] == str(ros_domain)


def test_the_robot_backend_opens_dev_trident_unless_told():
    def driver_port(**options: object) -> str:
        (spec,) = [s for s in describe(BringupOptions(backend=Backend.ROBOT, **options))
                   if s.executable == 'driver_node']
        return spec.parameters['port']
    assert driver_port() == '/dev/trident'
    assert driver_port(port='/dev/ttyACM1') == '/dev/ttyACM1'


# The launch files, run on stand-ins for launch / launch_ros (not on PyPI): their own code runs
# for real and is observed through the actions it builds.
class _Action:
    def __init__(self, *args: object, **kwargs: object) -> None:
        self.args, self.kwargs = args, kwargs


class _Configuration(_Action):
    def perform(self, context: dict) -> str:
        return context[self.args[0]]


def _fake_launch(monkeypatch: pytest.MonkeyPatch) -> None:
    modules = {name: types.ModuleType(name) for name in (
        'launch', 'launch.actions', 'launch.substitutions', 'launch.launch_description_sources',
        'launch_ros', 'launch_ros.actions', 'launch_ros.substitutions')}
    modules['launch'].LaunchContext = dict
    modules['launch'].LaunchDescription = _Action
    for name in ('DeclareLaunchArgument', 'ExecuteProcess', 'OpaqueFunction',
                 'SetEnvironmentVariable', 'IncludeLaunchDescription', 'LogInfo'):
        setattr(modules['launch.actions'], name, type(name, (_Action,), {}))
    modules['launch.substitutions'].LaunchConfiguration = _Configuration
    modules['launch.substitutions'].PathJoinSubstitution = _Action
    modules['launch.launch_description_sources'].PythonLaunchDescriptionSource = _Action
    modules['launch_ros.actions'].Node = type('Node', (_Action,), {})
    modules['launch_ros.substitutions'].FindPackageShare = _Action
    for name, module in modules.items():
        monkeypatch.setitem(sys.modules, name, module)
    monkeypatch.delitem(sys.modules, 'trident_common_ros.launch_access', raising=False)


def _run_launch_file(path: pathlib.Path, given: dict[str, str]) -> tuple[dict, list]:
    """Return the declared arguments and the actions in the order launch would run them."""
    spec = importlib.util.spec_from_file_location(f'launch_{path.stem}', path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    entities = module.generate_launch_description().args[0]
    declared = {e.args[0]: e.kwargs['default_value'] for e in entities
                if type(e).__name__ == 'DeclareLaunchArgument'}
    context = {**declared, **given}
    if path.name == 'trident.launch.py':
        context['backend'] = 'robot'  # no emulator pty to wait for
    ran: list = []
    for entity in entities:
        if type(entity).__name__ == 'OpaqueFunction':
            ran += entity.kwargs['function'](context)
        elif type(entity).__name__ != 'DeclareLaunchArgument':
            ran.append(entity)
    return declared, ran


def _environment_before_nodes(ran: list) -> dict[str, str]:
    kinds = [type(a).__name__ for a in ran]
    started = [i for i, k in enumerate(kinds) if k in ('Node', 'ExecuteProcess',
                                                       'IncludeLaunchDescription')]
    assert started, 'the launch file starts nothing'
    env = [a for a in ran[:started[0]] if type(a).__name__ == 'SetEnvironmentVariable']
    assert not [a for a in ran[started[0]:] if type(a).__name__ == 'SetEnvironmentVariable']
    return {a.args[0]: a.args[1] for a in env}


def test_every_launch_file_keeps_the_nodes_on_this_computer_unless_told(monkeypatch, keystore):
    assert {p.name for p in LAUNCH_FILES} == {
        'trident.launch.py', 'driver.launch.py', 'sim.launch.py', 'gait.launch.py',
        'description.launch.py', 'view.launch.py'}
    for path in LAUNCH_FILES:
        _fake_launch(monkeypatch)
        declared, ran = _run_launch_file(path, {})
        assert [(k, declared[k]) for k, _ in ACCESS] == ACCESS, path.name
        assert _environment_before_nodes(ran) == {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
        _fake_launch(monkeypatch)
        _, ran = _run_launch_file(path, {'discovery_range': 'SUBNET', 'static_peers': 'pc2',
                                         'enclave': '/trident', 'keystore': str(keystore)})
        assert _environment_before_nodes(ran) == {
            'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET', 'ROS_STATIC_PEERS': 'pc2',
            'ROS_SECURITY_ENABLE': 'true', 'ROS_SECURITY_STRATEGY': 'Enforce',
            'ROS_SECURITY_KEYSTORE': str(keystore),
            'ROS_SECURITY_ENCLAVE_OVERRIDE': '/trident'}, path.name


def test_the_robot_launch_files_default_to_dev_trident(monkeypatch):
    _fake_launch(monkeypatch)
    declared, ran = _run_launch_file(SRC / 'trident_driver' / 'launch' / 'driver.launch.py', {})
    assert declared['port'] == '/dev/trident'
    (node,) = [a for a in ran if type(a).__name__ == 'Node']
    assert node.kwargs['parameters'][1]['port'].args == ('port',)
    _fake_launch(monkeypatch)
    _, ran = _run_launch_file(SRC / 'trident_bringup' / 'launch' / 'trident.launch.py', {})
    (driver,) = [a for a in ran if a.kwargs.get('executable') == 'driver_node']
    assert driver.kwargs['parameters'][-1]['port'] == '/dev/trident'
