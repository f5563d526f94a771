"""The doctor's pure parts: port choice, report lines, the motor verdict (no port, no board)."""
from __future__ import annotations

import math

import pytest

from trident_driver import doctor
from trident_driver.doctor import (
    FAIL,
    PASS,
    WARN,
    BoardLink,
    CheckResult,
    Doctor,
    DoctorError,
    find_port,
    report_text,
)
from trident_driver.messages import Telemetry
from trident_driver.session import FirmwareInfo

INFO = FirmwareInfo(2, 1, 909.72, -math.pi / 2, math.pi / 2, 1000)


def test_a_result_line_has_verdict_value_range_fault_and_advice():
    line = CheckResult('bus voltage', FAIL, '10.02 V', '10.5..12.6 V', 'BATTERY_LOW',
                       'charge the battery').line()
    assert line == ('FAIL bus voltage        10.02 V (expected 10.5..12.6 V) [BATTERY_LOW]: '
                    'charge the battery')
    assert CheckResult('link', PASS, '9 frames', '0 bad').line() == \
        'PASS link               9 frames (expected 0 bad)'


def test_the_port_is_the_given_one_or_the_one_teensy(monkeypatch, tmp_path):
    with pytest.raises(DoctorError, match='does not exist'):
        find_port(str(tmp_path / 'ttyACM3'))
    (tmp_path / 'tty').touch()
    assert find_port(str(tmp_path / 'tty')) == str(tmp_path / 'tty')
    monkeypatch.setattr(doctor, 'candidate_ports', lambda: [])
    with pytest.raises(DoctorError, match='16c0:0483'):
        find_port()
    monkeypatch.setattr(doctor, 'candidate_ports', lambda: ['/dev/ttyACM0', '/dev/ttyACM1'])
    with pytest.raises(DoctorError, match='2 Teensy ports .*choose one with --port'):
        find_port()
    monkeypatch.setattr(doctor, 'candidate_ports', lambda: ['/dev/ttyACM0'])
    assert find_port() == '/dev/ttyACM0'


def nudge(counts1, duty1, current1=0.5):
    return [Telemetry(i * 5000, c, -c, 0.0, 0.0, current1 * (1 if d >= 0 else -1), -0.5,
                      11.0, d, -0.5, 2, 1, 0x19, 0) for i, (c, d) in enumerate(
                          zip(counts1, duty1, strict=True))]


def judged(frames):
    d = Doctor(BoardLink('unused'))
    d.info = INFO
    ok = d._judge_nudge(frames)
    return ok, {r.name: r for r in d.results}


def test_a_motor_that_moves_with_its_duty_passes_and_against_it_is_reversed():
    ok, results = judged(nudge(list(range(0, 60, 2)), [0.5] * 30))
    assert ok and results['motor 1'].verdict == PASS
    ok, results = judged(nudge(list(range(0, -60, -2)), [0.5] * 30))
    assert not ok and results['motor 1'].fault == 'MOTOR_REVERSED'
    assert 'swap the motor leads' in results['motor 1'].advice
    ok, results = judged(nudge([0] * 30, [0.5] * 30))
    assert results['motor 1'].fault == 'MOTOR_SILENT'
    ok, results = judged(nudge(list(range(0, 60, 2)), [0.5] * 30, current1=0.0))
    assert results['motor 1'].fault == 'CURRENT_SILENT'
    # pushed to and fro by the other joint: neither verdict, a warning
    to_and_fro = [0, 10, 20, 10, 0, 10, 20, 10] * 4
    ok, results = judged(nudge(to_and_fro[:30], [0.5] * 30))
    assert results['motor 1'].verdict == WARN and results['motor 1'].fault == 'MOTOR_UNCLEAR'


def test_the_report_lists_every_line_and_the_failed_faults_by_name():
    d = Doctor(BoardLink('unused'))
    d.info = INFO
    d.add(CheckResult('handshake', PASS, 'VERSION in 0.01 s', 'within 3 s'))
    d.add(CheckResult('encoder 1', FAIL, 'moved -89.8 deg', '+90 +-8 deg', 'ENCODER_REVERSED',
                      'swap its encoder A/B wires'))
    d.add(CheckResult('firmware clock', WARN, '1.0100 x', '1 +-0.5%', 'CLOCK_DRIFT', 'x'))
    text = report_text(d, '/dev/ttyACM0')
    assert 'port: /dev/ttyACM0' in text and 'firmware: protocol 2 build 1' in text
    assert 'FAIL encoder 1' in text and 'PASS handshake' in text
    assert text.rstrip().endswith('FAILED: ENCODER_REVERSED; warnings: CLOCK_DRIFT')
    assert d.failed and d.faults() == ['ENCODER_REVERSED']
