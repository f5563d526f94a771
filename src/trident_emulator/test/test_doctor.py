"""``doctor`` (trident_driver) against the emulator: a clean board passes, each fault is named.

The doctor runs as the real console script on the emulator's pty; the emulator's control socket
stands in for the hand that moves the joints. The table at the end of a run is the fault vs
verdict table of the package README.
"""
from __future__ import annotations

import os
import pathlib
import subprocess
import sys
import tempfile
import time
import uuid

import pytest

pytestmark = pytest.mark.slow
ROOT = pathlib.Path(__file__).resolve().parents[3]
DOCTOR = ROOT / 'install' / 'trident_driver' / 'lib' / 'trident_driver' / 'doctor'

# fault -> (emulator flags, doctor flags, the fault names the doctor must report)
FAULTS = {
    'reversed encoder 1': (['--reverse-encoder', '1'], [], 'ENCODER_REVERSED RUNAWAY'),
    'reversed motor 2': (['--reverse-motor', '2'], [], 'MOTOR_REVERSED RUNAWAY'),
    'current offset 1': (['--current-offset', '1=0.3'], [], 'CURRENT_OFFSET'),
    'battery at 10.0 V': (['--battery-voltage', '10.0'], [], 'BATTERY_LOW'),
    'battery at 8.5 V': (['--battery-voltage', '8.5'], [], 'UNDERVOLTAGE'),
    'battery at 5.5 V': (['--battery-voltage', '5.5'], [], 'LOW_VOLTAGE'),
    'driver nFAULT': (['--driver-fault'], [], 'DRIVER_FAULT'),
    'joint 2 held at 100 deg': (['--hold-joint', '2=100'], [], 'JOINT_LIMIT'),
    'protocol version 1': (['--protocol-version', '1'], [], 'VERSION_MISMATCH'),
    'firmware build 20250101': (['--firmware-build', '20250101'], ['--min-build', '20261213'],
                                'FIRMWARE_OLD'),
    'corrupted frames 2 %': (['--corrupt-rate', '0.02', '--seed', '4'], [], 'FRAME_ERRORS'),
    'lost bytes 0.1 %': (['--drop-rate', '0.001', '--seed', '4'], [], 'FRAME_ERRORS'),
    'USB unplug 0.5 s': (['--disconnect-at', '1.5', '--disconnect-for', '0.5'], [],
                         'LINK_LOST'),
}


def run_doctor(processes, tmp_path, emulator_flags, doctor_flags=()):
    link = tmp_path / 'teensy'
    control = os.path.join(tempfile.gettempdir(), f'trident-control-{uuid.uuid4().hex}')
    emulator = processes.start('trident_emulator', 'teensy_emulator', '--link', str(link),
                               '--control', control, *emulator_flags)
    deadline = time.monotonic() + 20.0
    while not (link.is_symlink() and os.path.exists(control)) and time.monotonic() < deadline:
        time.sleep(0.05)  # a process's files, not a topic: nothing to spin
    assert link.is_symlink(), processes.output(emulator)
    report = tmp_path / 'report.txt'
    result = subprocess.run(
        [sys.executable, str(DOCTOR), '--port', str(link), '--emulator-hand', control,
         '--motors', '--yes', '--report', str(report), *doctor_flags],
        capture_output=True, text=True, timeout=120)
    processes.stop(emulator)
    return result, report


def test_a_clean_emulator_passes_every_check(processes, tmp_path):
    result, report = run_doctor(processes, tmp_path, [])
    assert result.returncode == 0, result.stdout + result.stderr
    lines = [line for line in result.stdout.splitlines() if line[:4] in ('PASS', 'WARN',
                                                                         'FAIL')]
    assert not [line for line in lines if not line.startswith('PASS')], result.stdout
    names = {line[5:23].strip() for line in lines}
    assert {'handshake', 'protocol version', 'firmware build', 'telemetry rate',
            'firmware clock', 'bus voltage', 'joint 1 at start', 'joint 2 at start',
            'current 1 at rest', 'current 2 at rest', 'driver fault line', 'watchdog',
            'estop latch', 'link', 'encoder 1', 'encoder 2', 'runaway trip', 'motor 1',
            'motor 2'} <= names
    assert 'all checks passed' in report.read_text()
    assert 'PASS watchdog' in report.read_text()


@pytest.mark.parametrize('fault', list(FAULTS))
def test_each_injected_fault_is_caught_by_name(processes, tmp_path, fault):
    emulator_flags, doctor_flags, wanted = FAULTS[fault]
    result, report = run_doctor(processes, tmp_path, emulator_flags, doctor_flags)
    assert result.returncode == 1, result.stdout + result.stderr
    failed = [line for line in result.stdout.splitlines() if line.startswith('FAIL')]
    for name in wanted.split():
        assert any(f'[{name}]' in line for line in failed), (name, result.stdout)
        assert name in report.read_text()
    assert all(': ' in line.split(']', 1)[-1] for line in failed), failed  # each says what to do
    assert 'FAILED: ' in report.read_text()
    named = sorted({line.split('[')[1].split(']')[0] for line in failed if '[' in line})
    print(f'| {fault} | {", ".join(named)} |')  # the README's table: pytest -s shows it


def test_a_missing_port_is_refused_with_a_clear_message(tmp_path):
    result = subprocess.run([sys.executable, str(DOCTOR), '--port', str(tmp_path / 'ttyACM9'),
                             '--no-hand', '--report', str(tmp_path / 'r.txt')],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    assert f'doctor: serial port {tmp_path / "ttyACM9"} does not exist' in result.stderr


def test_a_person_slow_at_the_prompts_costs_no_link_loss(processes, tmp_path):
    """PromptHand: each step waits for Enter (here 1.5 s later) while the board keeps sending."""
    from trident_driver.doctor import PromptHand, emulator_command, run_checks

    link = tmp_path / 'teensy'
    control = os.path.join(tempfile.gettempdir(), f'trident-control-{uuid.uuid4().hex}')
    processes.start('trident_emulator', 'teensy_emulator', '--link', str(link), '--control',
                    control)
    deadline = time.monotonic() + 20.0
    while not (link.is_symlink() and os.path.exists(control)) and time.monotonic() < deadline:
        time.sleep(0.05)
    prompts = []

    def person(text: str) -> str:
        prompts.append(text)
        joint = 1 if 'joint 1' in text else 2
        angle = 0 if 'back straight' in text else 90
        emulator_command(control, f'hold-joint {joint} {angle}')
        time.sleep(1.5)  # reads, moves, presses Enter
        emulator_command(control, f'release {joint}')
        return ''

    doctor = run_checks(str(link), hand=PromptHand(ask=person))
    assert len(prompts) == 4 and prompts[0].startswith('Motors are off. Move joint 1 by hand')
    assert prompts[0].endswith('then press Enter: ')
    results = {r.name: r for r in doctor.results}
    assert results['encoder 1'].verdict == results['encoder 2'].verdict == 'PASS'
    assert results['link'].verdict == 'PASS', results['link'].line()
