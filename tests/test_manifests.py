"""Every package.xml declares what its code and tests import (rosdep installs enough), no more.

Each ament_python package's Python files are parsed (ast, nothing is imported): what the package
itself and its launch files import must be a run dependency (``depend`` / ``exec_depend``), what
its tests import a run or test dependency. Import names map to rosdep keys through the small table
below; ROS packages map to themselves. The keys not in rosdep's own lists are defined in the
repository's ``rosdep.yaml``, which is checked too. The other way round, a declared dependency
that nothing uses fails (a run dependency only the tests use must be a test dependency); the few
used without an import are listed with their reasons.
"""
from __future__ import annotations

import ast
import pathlib
import re
import sys
import xml.etree.ElementTree as ET

import pytest
import yaml

ROOT = pathlib.Path(__file__).resolve().parents[1]
SRC = ROOT / 'src'
RUN_TAGS = ('depend', 'exec_depend')
TEST_TAGS = RUN_TAGS + ('test_depend',)

# the package that answers for the repository's end-to-end tests (tests/) and root conftest.py
END_TO_END = 'trident_bringup'
# import name -> rosdep key, for what is not a ROS package of the same name
ROSDEP_KEY = {
    'numpy': 'python3-numpy',
    'scipy': 'python3-scipy',
    'yaml': 'python3-yaml',
    'matplotlib': 'python3-matplotlib',
    'serial': 'python3-serial',
    'cobs': 'python3-cobs',
    'psutil': 'python3-psutil',
    'pytest': 'python3-pytest',
    'hypothesis': 'python3-hypothesis',
    'ruamel': 'python3-ruamel.yaml',
    'dask': 'python3-dask',
    'distributed': 'python3-distributed',
    'rosbags': 'python3-rosbags-pip',
    'mcap': 'python3-mcap-pip',
    'mcap_ros2': 'python3-mcap-ros2-support-pip',
    'pyarrow': 'python3-pyarrow-pip',
    'pytransform3d': 'python3-pytransform3d-pip',
    'lxml': 'python3-lxml',
}
# pytest plugins the suite needs without importing them (pyproject's timeout, make test's reruns
# and its workers)
PYTEST_PLUGINS = ('python3-pytest-timeout', 'python3-pytest-rerunfailures',
                  'python3-pytest-xdist')
# ROS packages whose import name is their package name
ROS_PACKAGES = {'rclpy', 'launch', 'launch_ros', 'ament_index_python', 'rosidl_runtime_py'}
# imports that come with the interpreter or the build tool, never declared
IGNORED = set(sys.stdlib_module_names) | {'setuptools', 'conftest'}


def packages() -> list[pathlib.Path]:
    return sorted(p.parent for p in SRC.glob('*/package.xml'))


def declared(pkg: pathlib.Path, tags: tuple[str, ...]) -> set[str]:
    root = ET.parse(pkg / 'package.xml').getroot()
    return {e.text.strip() for tag in tags for e in root.iter(tag)}


def build_type(pkg: pathlib.Path) -> str:
    return ET.parse(pkg / 'package.xml').getroot().findtext('export/build_type', '')


def imports(path: pathlib.Path) -> set[str]:
    tree = ast.parse(path.read_text(), str(path))
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name.split('.')[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            out.add(node.module.split('.')[0])
    return out


def rosdep_key(name: str) -> str | None:
    """Return the rosdep key for import ``name``, or None when it needs no declaration."""
    if name in IGNORED:
        return None
    if name in ROSDEP_KEY:
        return ROSDEP_KEY[name]
    if name in ROS_PACKAGES or name.startswith('trident_') or name.endswith(
            ('_msgs', '_srvs', '_interfaces')):
        return name
    raise KeyError(name)


def needed(pkg: pathlib.Path, test: bool) -> dict[str, set[str]]:
    """Return ``{rosdep key: files importing it}`` for the package's code or its tests."""
    if test:
        files = list((pkg / 'test').rglob('*.py'))
        if pkg.name == END_TO_END:
            files += [ROOT / 'conftest.py', *(ROOT / 'tests').rglob('*.py')]
    else:
        files = [p for p in pkg.rglob('*.py') if 'test' not in p.relative_to(pkg).parts
                 and p.name != 'setup.py']
    out: dict[str, set[str]] = {}
    for path in files:
        for name in imports(path):
            if (path.parent / f'{name}.py').is_file():
                continue  # a helper module next to the importer (test/lagrange_ref.py)
            try:
                key = rosdep_key(name)
            except KeyError:
                pytest.fail(f'{path.relative_to(ROOT)} imports {name!r}: add its rosdep key to '
                            'ROSDEP_KEY in tests/test_manifests.py')
            if key is not None and key != pkg.name:
                out.setdefault(key, set()).add(str(path.relative_to(ROOT)))
    return out


PYTHON_PACKAGES = [p for p in packages() if build_type(p) == 'ament_python']


@pytest.mark.parametrize('pkg', PYTHON_PACKAGES, ids=lambda p: p.name)
def test_package_xml_declares_what_the_code_imports(pkg):
    missing = {k: v for k, v in needed(pkg, test=False).items()
               if k not in declared(pkg, RUN_TAGS)}
    assert not missing, f'{pkg.name}/package.xml lacks run dependencies: ' + '; '.join(
        f'{k} (imported by {", ".join(sorted(v))})' for k, v in sorted(missing.items()))


# Run dependencies used without an import of them, with the reason (anything else declared must
# be imported, or be a ROS package the code names as a string: a launched executable's package,
# a share directory looked up).
USED_WITHOUT_IMPORT = {
    ('trident_common_ros', 'rcl'): 'gil_free.py calls rcl_publish_serialized_message via ctypes',
    ('trident_common_ros', 'rcutils'): "gil_free.py reads rcutils' error state via ctypes",
    ('trident_sim', 'python3-bokeh-pip'): "the Dask dashboard (found with importlib's find_spec)",
    ('trident_sim', 'python3-pandas'): 'study results are read as data frames (the README)',
}
# trident_common.robot reads trident_description's robot file; declaring it there would be a
# cycle, so every package that imports trident_common declares trident_description instead
ROBOT_FILE = ('trident_common', 'trident_description')


def strings(pkg: pathlib.Path, test: bool) -> set[str]:
    """Return the string constants in the package's code (or its tests)."""
    files = list((pkg / 'test').rglob('*.py')) if test else [
        p for p in pkg.rglob('*.py') if 'test' not in p.relative_to(pkg).parts]
    return {n.value for path in files for n in ast.walk(ast.parse(path.read_text()))
            if isinstance(n, ast.Constant) and isinstance(n.value, str)}


def unused(pkg: pathlib.Path) -> list[str]:
    """Return the declared dependencies nothing uses, each with what to do about it."""
    code, tests = set(needed(pkg, test=False)), set(needed(pkg, test=True))
    named, test_named = strings(pkg, False), strings(pkg, True)
    if ROBOT_FILE[0] in code:
        code.add(ROBOT_FILE[1])
    if ROBOT_FILE[0] in tests:
        tests.add(ROBOT_FILE[1])
    out = []
    for dep in sorted(declared(pkg, RUN_TAGS)):
        if dep in code or dep in named or (pkg.name, dep) in USED_WITHOUT_IMPORT:
            continue
        out.append(f'{dep}: only the tests use it, make it a test_depend' if dep in tests else
                   f'{dep}: nothing imports it, remove it')
    for dep in sorted(declared(pkg, ('test_depend',)) - declared(pkg, RUN_TAGS)):
        if dep not in tests and dep not in test_named and dep not in PYTEST_PLUGINS:
            out.append(f'{dep} (test_depend): no test imports it, remove it')
    return out


@pytest.mark.parametrize('pkg', PYTHON_PACKAGES, ids=lambda p: p.name)
def test_package_xml_declares_nothing_unused(pkg):
    found = unused(pkg)
    assert not found, f'{pkg.name}/package.xml: ' + '; '.join(found)


@pytest.mark.parametrize('pkg', PYTHON_PACKAGES, ids=lambda p: p.name)
def test_package_xml_declares_what_the_tests_import(pkg):
    have = declared(pkg, TEST_TAGS)
    missing = {k: v for k, v in needed(pkg, test=True).items() if k not in have}
    assert not missing, f'{pkg.name}/package.xml lacks test dependencies: ' + '; '.join(
        f'{k} (imported by {", ".join(sorted(v))})' for k, v in sorted(missing.items()))
    if (pkg / 'test').is_dir():
        assert set(PYTEST_PLUGINS) <= have, f'{pkg.name}: declare {PYTEST_PLUGINS}'


def test_every_declared_trident_package_exists_and_nothing_depends_on_itself():
    names = {p.name for p in packages()}
    for pkg in packages():
        for dep in declared(pkg, TEST_TAGS + ('build_depend', 'buildtool_depend')):
            if dep.startswith('trident_'):
                assert dep in names, f'{pkg.name} declares unknown {dep}'
                assert dep != pkg.name, f'{pkg.name} depends on itself'


def test_the_trident_packages_have_no_dependency_cycle():
    deps = {p.name: {d for d in declared(p, TEST_TAGS + ('build_depend',))
                     if d.startswith('trident_')} for p in packages()}
    done: set[str] = set()
    while len(done) < len(deps):
        ready = {n for n, d in deps.items() if n not in done and d <= done}
        assert ready, f'dependency cycle among {sorted(set(deps) - done)}'
        done |= ready


def test_pip_only_keys_are_defined_in_the_repository_rosdep_yaml():
    rules = yaml.safe_load((ROOT / 'rosdep.yaml').read_text())
    used = {k for pkg in packages() for k in declared(pkg, TEST_TAGS) if k.endswith('-pip')}
    assert used, 'no pip-only key is used: is the check still needed?'
    for key in used:
        assert key in rules, f'{key} is declared in a package.xml but not defined in rosdep.yaml'
        assert rules[key]['ubuntu']['pip']['packages'], key
    for key in PYTEST_PLUGINS:
        assert key in rules, f'{key}: define it in rosdep.yaml'


def test_rosdep_yaml_defines_each_key_once():
    # YAML loaders keep the last of two equal keys without a word; rosdep would too.
    keys = re.findall(r'^([^\s#][^:]*):', (ROOT / 'rosdep.yaml').read_text(), re.MULTILINE)
    repeated = sorted({k for k in keys if keys.count(k) > 1})
    assert not repeated, f'rosdep.yaml defines {repeated} more than once'


def test_the_checker_catches_an_undeclared_import(tmp_path, monkeypatch):
    pkg = tmp_path / 'trident_probe'
    (pkg / 'trident_probe').mkdir(parents=True)
    (pkg / 'package.xml').write_text('<package format="3"><name>trident_probe</name>'
                                     '<exec_depend>python3-numpy</exec_depend>'
                                     '<export><build_type>ament_python</build_type></export>'
                                     '</package>')
    (pkg / 'trident_probe' / 'core.py').write_text(
        'import numpy\nfrom scipy import optimize\nimport json\nfrom . import core\n')
    monkeypatch.setattr(sys.modules[__name__], 'ROOT', tmp_path)
    got = needed(pkg, test=False)
    assert set(got) == {'python3-numpy', 'python3-scipy'}
    assert set(got) - declared(pkg, RUN_TAGS) == {'python3-scipy'}


def test_the_checker_catches_an_unused_dependency(tmp_path, monkeypatch):
    # the driver's manifest declared trident_sim, imported nowhere: this is that case
    pkg = tmp_path / 'trident_probe'
    (pkg / 'trident_probe').mkdir(parents=True)
    (pkg / 'test').mkdir()
    (pkg / 'package.xml').write_text(
        '<package format="3"><name>trident_probe</name><depend>trident_sim</depend>'
        '<exec_depend>python3-numpy</exec_depend><exec_depend>python3-yaml</exec_depend>'
        '<exec_depend>trident_description</exec_depend><test_depend>python3-scipy</test_depend>'
        '<export><build_type>ament_python</build_type></export></package>')
    (pkg / 'trident_probe' / 'core.py').write_text(
        'import numpy\nLAUNCHED = "trident_description"\n')
    (pkg / 'test' / 'test_core.py').write_text('import yaml\n')
    monkeypatch.setattr(sys.modules[__name__], 'ROOT', tmp_path)
    assert unused(pkg) == [
        'python3-yaml: only the tests use it, make it a test_depend',
        'trident_sim: nothing imports it, remove it',
        'python3-scipy (test_depend): no test imports it, remove it']


def test_trident_msgs_declares_every_interface_package_its_fields_use():
    pkg = SRC / 'trident_msgs'
    used = set()
    for path in pkg.glob('*/*.*'):
        if path.suffix in ('.msg', '.srv', '.action'):
            for line in path.read_text().splitlines():
                field = line.split('#')[0].split()
                if field and '/' in field[0]:
                    used.add(field[0].split('/')[0])
            if path.suffix == '.action':
                used.add('action_msgs')
    used.discard('trident_msgs')
    assert used >= {'std_msgs', 'geometry_msgs', 'action_msgs'}
    assert used <= declared(pkg, RUN_TAGS), sorted(used - declared(pkg, RUN_TAGS))
