from __future__ import annotations

import pathlib

import numpy as np
import pytest

from trident_common.nexus import (
    NexusDevices,
    NexusFormatError,
    NexusTrajectories,
    format_nexus,
    parse_devices,
    parse_nexus,
    read_nexus,
    write_nexus,
)

HEADER = ('Trajectories\n100\n,,Trident:head1,,,Trident:head2,,\nFrame,Sub Frame,X,Y,Z,X,Y,Z\n'
          ',,mm,mm,mm,mm,mm,mm\n')


def _traj(n: int = 50) -> NexusTrajectories:
    rng = np.random.default_rng(3)
    pos = rng.uniform(-500, 1500, size=(n, 3, 3))
    pos[5, 0] = np.nan  # occluded sample
    pos[7, 2] = np.nan  # last marker occluded: the row ends in empty cells
    pos[9] = np.nan  # whole frame occluded
    return NexusTrajectories(rate=100.0, frames=np.arange(1, n + 1), sub_frames=np.zeros(n, int),
                             markers=['head1', 'head2', 'head3'], positions=pos,
                             subject='Trident')


@pytest.mark.parametrize('options', [
    {},
    {'newline': '\r\n'},
    {'trailing_comma': True},
    {'sep': ';', 'newline': '\r\n', 'trailing_comma': True},
    {'preamble': False},
])
def test_round_trip_keeps_values_and_occlusions(tmp_path: pathlib.Path, options: dict) -> None:
    traj = _traj()
    path = tmp_path / 'capture.csv'
    write_nexus(path, traj, **options)
    back = read_nexus(path)
    assert back.rate == 100.0
    assert back.markers == traj.markers
    assert back.subject == 'Trident'
    assert back.units == 'mm'
    np.testing.assert_array_equal(back.frames, traj.frames)
    np.testing.assert_array_equal(np.isnan(back.positions), np.isnan(traj.positions))
    np.testing.assert_allclose(back.positions, traj.positions, atol=1e-5, equal_nan=True)
    np.testing.assert_allclose(back.times, traj.frames / 100.0)


def test_sections_before_and_after_trajectories_are_skipped() -> None:
    text = ('Devices\n1000\n,,Plate,,\nFrame,Sub Frame,Fx,Fy,Fz\n,,N,N,N\n1,0,1,2,3\n,,,,\n\n'
            'Joints\n100\n,,Trident:neck,,\nFrame,Sub Frame,RX,RY,RZ\n,,deg,deg,deg\n1,0,1,2,3\n'
            ',,\n' + HEADER + '1,0,1,2,3,4,5,6\n2,0,,,,7,8,9\n,,,,,,,\n'
            'Model Outputs\n100\n,,x,,\nFrame,Sub Frame,X,Y,Z\n,,mm,mm,mm\n1,0,0,0,0\n')
    traj = parse_nexus(text)
    assert traj.markers == ['head1', 'head2']
    assert traj.positions.shape == (2, 2, 3)
    assert np.isnan(traj.positions[1, 0]).all()
    np.testing.assert_array_equal(traj.positions[1, 1], [7, 8, 9])


def test_units_in_metres_are_reported() -> None:
    text = HEADER.replace('mm', 'm') + '1,0,1,2,3,4,5,6\n'
    assert parse_nexus(text).units == 'm'


def test_decimal_commas_with_semicolon_separator() -> None:
    text = HEADER.replace(',', ';') + '1;0;1,5;2;3;4;5;6,25\n'
    traj = parse_nexus(text)
    np.testing.assert_allclose(traj.positions[0].ravel(), [1.5, 2, 3, 4, 5, 6.25])


def test_missing_section_is_reported() -> None:
    with pytest.raises(NexusFormatError, match=r'line 1: no "Trajectories" section'):
        parse_nexus('Devices\n100\n')


@pytest.mark.parametrize(('text', 'pattern'), [
    ('Trajectories\n100\n', r'line 2: file ends inside the Trajectories header'),
    (HEADER.replace('100', 'fast'), r'line 2: expected the capture rate'),
    (HEADER.replace('100', '-5'), r'line 2: capture rate must be > 0'),
    (HEADER.replace('Frame,Sub Frame', 'Time,Sub Frame'), r'line 4: expected "Frame,Sub Frame'),
    (HEADER.replace('X,Y,Z,X,Y,Z', 'X,Y,Z,X,Y'), r'line 4: expected X,Y,Z column triples'),
    (HEADER.replace(',,Trident:head2', ',,,Trident:head2'), r'line 3: expected a "Subject:'),
    (HEADER.replace('head2', 'head1'), r'line 3: duplicate marker names'),
    (HEADER.replace(',,mm,mm,mm,mm,mm,mm', ',,in,in,in,in,in,in'), r'line 5: expected a units'),
    (HEADER.replace(',,mm,mm,mm,mm,mm,mm', ',,mm,mm,mm,m,m,m'),
     r"line 5: marker 'head2' \(columns 6-8\) has units \['m', 'm', 'm'\]"),
    (HEADER + '1,0,1,2,3,4,5,6,,,\n2,0,1,2,3,4,5,6,,7,\n',
     r"line 7: expected 8 cells .* and empty padding, got '7' in column 10"),
    (HEADER, r'line 6: expected data rows'),
    (HEADER + '1,0,1,2,3,4,5,6\n2,0,1,2,oops,4,5,6\n', r'line 7: expected a number in column 5'),
    (HEADER + '1,0,1,2,3,4,5,6\n2,0,1,2,3\n', r'line 7: expected 8 cells'),
    (HEADER + '1,0,1,2,3,4,5,6\n,0,1,2,3,4,5,6\n', r'line 7: expected a frame number'),
])
def test_malformed_file_names_line_and_expectation(text: str, pattern: str) -> None:
    with pytest.raises(NexusFormatError, match=pattern):
        parse_nexus(text)


def test_error_names_the_file(tmp_path: pathlib.Path) -> None:
    path = tmp_path / 'bad.csv'
    path.write_text(HEADER + '1,0,1,2,3,4,5,x\n')
    with pytest.raises(NexusFormatError, match=r'bad\.csv:6: expected a number in column 8'):
        read_nexus(path)


def test_formatter_writes_empty_cells_for_nan() -> None:
    text = format_nexus(_traj(12), preamble=False)
    lines = text.splitlines()
    assert lines[0] == 'Trajectories'
    assert lines[4 + 10] == '10,0' + ',' * 9  # frame 10: every marker occluded


def _devices(n: int = 30) -> NexusDevices:
    k = np.arange(n)
    values = np.column_stack([np.sin(k / 5.0), 0.5 * np.cos(k / 7.0), np.full(n, 11.0)])
    values = np.concatenate([values, np.zeros((n, 11))], axis=1)  # 16 columns with the index
    return NexusDevices(1000.0, 1 + k // 10, k % 10, ['I1', 'I2', 'V'] + [f'S{j}' for j in
                        range(11)], ['Teensy - Current'] * 2 + ['Supply'] + ['Spare'] * 11,
                        ['V', 'V', 'V'] + ['mV'] * 11, values)


def test_excel_resave_with_padding_and_decimal_commas_reads_both_sections(tmp_path) -> None:
    """Rows padded with ';' to the 16-column Devices section, as a European Excel saves."""
    traj, dev = _traj(), _devices()
    path = tmp_path / 'excel.csv'
    write_nexus(path, traj, sep=';', newline='\r\n', devices=dev, pad=True)
    text = path.read_text()
    widths = {line.count(';') for line in text.splitlines()}
    assert widths == {15}  # 16 cells per line, Trajectories (11 cells) included
    assert '1;0;' in text and ',' in text  # decimal commas
    back = read_nexus(path)
    np.testing.assert_array_equal(np.isnan(back.positions), np.isnan(traj.positions))
    np.testing.assert_allclose(back.positions, traj.positions, atol=1e-5, equal_nan=True)
    got = parse_devices(text, 'excel.csv')
    assert got is not None and got.channels == dev.channels and got.units == dev.units
    assert got.groups[:4] == ['Teensy - Current', 'Teensy - Current', 'Supply', 'Spare']
    np.testing.assert_allclose(got.values, dev.values, atol=1e-5)
    # Frame 1 sub frame 3 at 1 kHz under a 100 Hz capture: 0.01 s + 0.003 s.
    assert got.times(100.0)[3] == pytest.approx(0.013)
    assert got.index('I2') == 1 and got.index('Supply:V') == 2


def test_devices_channel_lookup_names_what_is_there() -> None:
    dev = _devices()
    dev.channels[2] = 'I1'  # two channels of the same name: only group:name picks one
    assert dev.index('Teensy - Current:I1') == 0 and dev.index('Supply:I1') == 2
    with pytest.raises(KeyError, match="'I1' is ambiguous"):
        dev.index('I1')
    with pytest.raises(KeyError, match=r"'Imot' not found: the section has \['Teensy"):
        dev.index('Imot')


def test_a_file_without_devices_has_none() -> None:
    assert parse_devices(HEADER + '1,0,1,2,3,4,5,6\n') is None
