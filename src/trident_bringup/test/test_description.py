"""The one node-set description, and the launch file that is built from it."""
from __future__ import annotations

import importlib.util
import pathlib
import re
import sys

import pytest

from trident_bringup.bringup_cli import build_parser, options_from_args
from trident_bringup.description import (
    LAUNCH_ARGUMENTS,
    Backend,
    BringupOptions,
    DescriptionError,
    describe,
    emulator_port,
    published_topics,
    with_backend_token,
)
from trident_bringup.launcher import command_line
from trident_common import names
from trident_common.names import absolute as topic  # bags and the graph: absolute names

LAUNCH_FILE = pathlib.Path(__file__).resolve().parents[1] / 'launch' / 'trident.launch.py'


def executables(specs):
    return [(s.package, s.executable) for s in specs]


def test_backend_argument_swaps_only_the_backend():
    sim = describe(BringupOptions(backend=Backend.SIM))
    robot = describe(BringupOptions(backend=Backend.ROBOT))
    emu = describe(BringupOptions(backend=Backend.EMULATOR))
    assert executables(sim) == [('trident_sim', 'sim_node'),
                                ('trident_description', 'state_publisher'),
                                ('trident_description', 'visualizer'),
                                ('trident_mocap', 'mocap_node'), ('trident_gait', 'gait_node')]
    assert executables(robot) == [('trident_driver', 'driver_node')] + executables(sim)[1:]
    assert executables(emu) == [('trident_emulator', 'teensy_emulator')] + executables(robot)
    assert sim[1:] != robot[1:]  # use_sim_time follows the sim's /clock ...
    assert [s.param_files for s in sim[1:]] == [s.param_files for s in robot[1:]]  # ... only
    assert [dict(s.parameters, use_sim_time=None) for s in sim[1:]] == [
        dict(s.parameters, use_sim_time=None) for s in robot[1:]]


def test_only_the_backend_gets_the_claim_token():
    for backend in Backend:
        specs = with_backend_token(describe(BringupOptions(backend=backend)), 'tok-1')
        tokens = {s.executable: s.parameters.get('backend_token') for s in specs}
        backend_exe = 'sim_node' if backend is Backend.SIM else 'driver_node'
        assert tokens.pop(backend_exe) == 'tok-1' and set(tokens.values()) == {None}
        assert 'backend_token:=tok-1' in next(
            s for s in specs if s.executable == backend_exe).ros_arguments()


def test_emulator_backend_links_the_pty_where_the_driver_opens_it():
    emu, driver = describe(BringupOptions(backend=Backend.EMULATOR))[:2]
    assert emu.arguments == ('--link', emulator_port(), '--mocap', '--namespace', '/')
    assert emu.ready_file == emulator_port()
    assert not emu.is_ros_node and emu.ros_arguments() == []
    assert driver.parameters['port'] == emulator_port()
    robot = describe(BringupOptions(backend=Backend.ROBOT, port='/dev/ttyACM3'))[0]
    assert robot.parameters['port'] == '/dev/ttyACM3'


def test_the_recorder_waits_for_markers_from_the_sim_and_the_emulator_not_the_robot():
    marker_sources = [b for b in Backend
                      if topic(names.MOCAP_MARKERS) in published_topics(BringupOptions(backend=b))]
    assert marker_sources == [Backend.SIM, Backend.EMULATOR]
    assert topic(names.HEAD_POSE) in published_topics(BringupOptions(backend=Backend.ROBOT))


def test_record_adds_the_recorder_with_its_bag_folder():
    specs = describe(BringupOptions(record=True, bag='/tmp/x'))
    assert specs[0].executable == 'record' and specs[0].arguments == ('-o', '/tmp/x')
    assert specs[1:] == describe(BringupOptions())


def test_command_line_passes_param_files_and_inline_parameters():
    spec = describe(BringupOptions(real_time_factor=3.0))[0]
    cmd = command_line(spec)
    assert cmd[1].endswith('lib/trident_sim/sim_node')
    ros = cmd[cmd.index('--ros-args'):]
    assert ros[:3] == ['--ros-args', '-r', '__node:=sim_node']
    files = [ros[i + 1] for i, a in enumerate(ros) if a == '--params-file']
    assert [f.split('/share/')[-1] for f in files] == ['trident_sim/config/sim_node.yaml',
                                                       'trident_bringup/config/trident.yaml']
    assert 'real_time_factor:=3.0' in ros and 'publish_clock:=true' in ros


def test_each_node_loads_its_package_config_then_the_bringup_config():
    for backend in Backend:
        for spec in describe(BringupOptions(backend=backend)):
            if not spec.is_ros_node:
                continue
            assert spec.name == spec.executable, 'node named as its executable'
            own, bringup = spec.param_files
            assert pathlib.Path(own).parent.parent.name == spec.package
            assert own.endswith('.yaml') and pathlib.Path(own).is_file()
            assert bringup.endswith('trident_bringup/config/trident.yaml')
    sim = describe(BringupOptions())[0]
    assert sim.param_files[0].endswith('trident_sim/config/sim_node.yaml')


def test_no_launch_file_starts_a_process_through_ros2_run():
    # ros2run does not pass SIGTERM on: its child outlives a stopped launch
    for path in pathlib.Path(__file__).resolve().parents[2].glob('*/launch/*.launch.py'):
        assert not re.search(r"['\"]ros2['\"],\s*['\"]run['\"]", path.read_text()), path


def test_bad_bringup_arguments_are_named():
    with pytest.raises(DescriptionError, match="backend 'mars': use one of sim, robot"):
        BringupOptions.from_strings({'backend': 'mars'})
    with pytest.raises(DescriptionError, match="real_time_factor 'fast' is not a number"):
        BringupOptions.from_strings({'real_time_factor': 'fast'})
    with pytest.raises(DescriptionError, match='unknown bringup argument'):
        BringupOptions.from_strings({'bakend': 'sim'})
    with pytest.raises(DescriptionError, match='telemetry_rate 5000.0 Hz outside'):
        BringupOptions(telemetry_rate=5000.0)
    with pytest.raises(DescriptionError, match='no such file'):
        describe(BringupOptions(config='/nonexistent.yaml'))


def test_bringup_flags_are_the_launch_arguments():
    ns = build_parser().parse_args(['--backend', 'emulator', '--record', '--real-time-factor',
                                    '2'])
    assert options_from_args(ns) == BringupOptions(backend=Backend.EMULATOR, record=True,
                                                   real_time_factor=2.0)
    helps = {a.dest: a.help for a in build_parser()._actions}
    assert all(helps[a.name] == a.description and a.description for a in LAUNCH_ARGUMENTS)


class _Action:
    """Stand-in for a launch action class: keeps its constructor arguments."""

    def __init__(self, *args, **kwargs) -> None:
        self.args, self.kwargs = args, kwargs


class _Configuration(_Action):
    def perform(self, context: dict) -> str:
        return context[self.args[0]]


def _fake_launch_modules(monkeypatch) -> None:
    """Minimal launch / launch_ros so the launch file runs where they are not installed.

    Only the framework is stood in for; the launch file's own code (argument declarations, the
    node list from the bringup description) runs for real and is observed through the actions.
    """
    import types
    launch = types.ModuleType('launch')
    launch.LaunchContext = dict
    launch.LaunchDescription = _Action
    actions = types.ModuleType('launch.actions')
    actions.DeclareLaunchArgument = type('DeclareLaunchArgument', (_Action,), {})
    actions.ExecuteProcess = type('ExecuteProcess', (_Action,), {})
    actions.OpaqueFunction = type('OpaqueFunction', (_Action,), {})
    actions.SetEnvironmentVariable = type('SetEnvironmentVariable', (_Action,), {})
    substitutions = types.ModuleType('launch.substitutions')
    substitutions.LaunchConfiguration = _Configuration
    launch_ros = types.ModuleType('launch_ros')
    ros_actions = types.ModuleType('launch_ros.actions')
    ros_actions.Node = type('Node', (_Action,), {})
    for name, module in (('launch', launch), ('launch.actions', actions),
                         ('launch.substitutions', substitutions), ('launch_ros', launch_ros),
                         ('launch_ros.actions', ros_actions)):
        monkeypatch.setitem(sys.modules, name, module)
    monkeypatch.delitem(sys.modules, 'trident_common_ros.launch_access', raising=False)


def test_launch_file_declares_the_bringup_flags_and_starts_their_node_set(monkeypatch):
    """The launch arguments are the bringup flags (listed here by hand, as a user types them).

    With ``backend:=emulator record:=true`` the launch file starts, in order: the recorder,
    the Teensy emulator (a plain process, not a ROS node), the driver, the mocap and the gait
    nodes.
    """
    _fake_launch_modules(monkeypatch)  # also where launch is installed: the same check
    spec = importlib.util.spec_from_file_location('trident_launch_fake', LAUNCH_FILE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    entities = module.generate_launch_description().args[0]
    declared = [(e.args[0], e.kwargs['default_value']) for e in entities[:-1]]
    assert declared == [('backend', 'sim'), ('port', ''), ('record', 'false'), ('bag', ''),
                        ('real_time_factor', '1.0'), ('robot', 'printed'),
                        ('telemetry_rate', '200.0'),
                        ('config', ''), ('namespace', ''), ('discovery_range', 'LOCALHOST'),
                        ('static_peers', ''), ('enclave', ''), ('keystore', '')]
    assert all(e.kwargs['description'] for e in entities[:-1])
    context = {name: default for name, default in declared}
    context.update(backend='emulator', record='true')
    started = entities[-1].kwargs['function'](context)
    kinds = [(type(a).__name__, a.kwargs.get('executable') or a.kwargs.get('name'))
             for a in started]
    assert kinds == [('SetEnvironmentVariable', None),  # LOCALHOST: test_robot_access.py
                     ('Node', 'record'), ('ExecuteProcess', 'teensy_emulator'),
                     ('Node', 'driver_node'), ('Node', 'state_publisher'), ('Node', 'visualizer'),
                     ('Node', 'mocap_node'), ('Node', 'gait_node')]
    # the installed executable itself: `ros2 run` would not pass SIGTERM on to it (orphaned)
    cmd = started[2].kwargs['cmd']
    assert cmd[0] == sys.executable and cmd[1].endswith(
        'trident_emulator/lib/trident_emulator/teensy_emulator')


def test_robot_profile_reaches_sim_node_as_its_params_file(monkeypatch, tmp_path):
    """``robot:=paper_fit`` (launch) and ``--robot paper_fit`` (bringup) set sim_node's overlay."""
    def sim_params(specs):
        return next(s for s in specs if s.executable == 'sim_node').parameters

    assert sim_params(describe(BringupOptions()))['params_file'] == 'printed'
    ns = build_parser().parse_args(['--robot', 'paper_fit'])
    sim = next(s for s in describe(options_from_args(ns)) if s.executable == 'sim_node')
    assert sim.parameters['params_file'] == 'paper_fit'
    assert '-p' in sim.ros_arguments() and 'params_file:=paper_fit' in sim.ros_arguments()
    # an overlay file is passed absolute (the nodes may start elsewhere); a missing one refused
    overlay = tmp_path / 'my_robot.yaml'
    overlay.write_text('drag: {vertical: {value: 0.6, unit: N, source: test}}\n')
    monkeypatch.chdir(tmp_path)
    assert sim_params(describe(BringupOptions(robot='my_robot.yaml')))['params_file'] == str(
        overlay)
    with pytest.raises(DescriptionError, match='robot missing.yaml: no such file'):
        describe(BringupOptions(robot='missing.yaml'))
    with pytest.raises(DescriptionError, match='robot is empty'):
        BringupOptions(robot=' ')
    # the real robot has no profile: the driver gets no params_file
    assert all('params_file' not in s.parameters
               for s in describe(BringupOptions(backend=Backend.ROBOT, robot='paper_fit')))
    # and through the launch file (the framework stood in for, as above)
    _fake_launch_modules(monkeypatch)
    spec = importlib.util.spec_from_file_location('trident_launch_fake_robot', LAUNCH_FILE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    entities = module.generate_launch_description().args[0]
    context = {e.args[0]: e.kwargs['default_value'] for e in entities[:-1]}
    context['robot'] = 'paper_fit'
    nodes = [a for a in entities[-1].kwargs['function'](context)
             if a.kwargs.get('executable') == 'sim_node']
    assert [a.kwargs['parameters'][-1]['params_file'] for a in nodes] == ['paper_fit']


@pytest.mark.skipif(importlib.util.find_spec('launch_ros') is None,
                    reason='launch / launch_ros are not installed (PyPI wheels only)')
def test_launch_file_builds_the_described_nodes():
    from launch import LaunchContext
    from launch.actions import OpaqueFunction, SetEnvironmentVariable

    spec = importlib.util.spec_from_file_location('trident_launch', LAUNCH_FILE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    ld = module.generate_launch_description()
    context = LaunchContext()
    for action in ld.entities:
        if not isinstance(action, OpaqueFunction):
            action.visit(context)
    context.launch_configurations['backend'] = 'emulator'
    opaque = [a for a in ld.entities if isinstance(a, OpaqueFunction)][0]
    actions = [a for a in opaque.execute(context) if not isinstance(a, SetEnvironmentVariable)]
    expected = describe(BringupOptions(backend=Backend.EMULATOR))
    assert len(actions) == len(expected)
    names = [getattr(a, 'node_executable', None) or a.name for a in actions]
    assert names == [s.executable for s in expected]


def test_namespace_puts_every_node_under_it_with_prefixed_frames_and_own_pty():
    specs = describe(BringupOptions(backend=Backend.EMULATOR, namespace='r1'))
    assert {s.namespace for s in specs} == {'/r1'}
    ros = [s for s in specs if s.is_ros_node]
    assert all(s.ros_arguments()[3:5] == ['-r', '__ns:=/r1'] for s in ros)
    framed = {s.executable: s.parameters.get('frame_prefix') for s in ros}
    assert framed['state_publisher'] == framed['mocap_node'] == 'r1/'
    assert specs[0].arguments[1] == emulator_port('/r1') != emulator_port()
    assert specs[0].arguments[-2:] == ('--namespace', '/r1')  # its Vicon stand-in too
    assert topic(names.HEAD_POSE, '/r1') in published_topics(
        BringupOptions(namespace='r1'))


def test_bad_namespace_is_refused_naming_the_rule():
    with pytest.raises(DescriptionError, match='starts with a digit'):
        BringupOptions.from_strings({'namespace': '2robots'})
