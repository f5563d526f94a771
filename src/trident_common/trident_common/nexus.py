"""Vicon Nexus CSV export (pure core): read the Trajectories and Devices sections, write them.

A Nexus export holds sections (Devices, Joints, Model Outputs, Trajectories, ...) separated by
blank or comma-only lines. Each section has five header lines::

    Trajectories
    100
    ,,Trident:head1,,,Trident:head2,,,
    Frame,Sub Frame,X,Y,Z,X,Y,Z
    ,,mm,mm,mm,mm,mm,mm
    1,0,12.3,45.6,78.9,,,

An empty cell is an occluded sample. The Devices section has the same layout with one column
per analog channel, grouped under a device output name (``Teensy - Current``), and ``Sub
Frame`` counting the device samples within a capture frame (0..9 at 1 kHz under 100 Hz).

Accepted as a lab produces them: CRLF line ends; ``;`` separators with ``,`` decimal marks
(a European-locale Excel re-save); rows padded with trailing separators to the widest section
(empty cells beyond the header's width are dropped; a non-empty one is an error naming the
line). The data block is parsed by numpy in one call.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
import io
import math
import pathlib

import numpy as np

SECTION = 'Trajectories'
DEVICES = 'Devices'
_HEADER_LINES = 5


class NexusFormatError(ValueError):
    """A Nexus CSV file is malformed; the message names the line and what was expected."""

    def __init__(self, line: int, message: str, source: str = '') -> None:
        prefix = f'{source}:' if source else 'line '
        super().__init__(f'{prefix}{line}: {message}')
        self.line = line


@dataclass
class NexusTrajectories:
    """The Trajectories section: marker positions in the file's units, NaN where occluded."""

    rate: float  # [Hz] capture rate
    frames: np.ndarray  # (N,) int frame numbers
    sub_frames: np.ndarray  # (N,) int
    markers: list[str]  # marker labels without the 'Subject:' prefix
    positions: np.ndarray  # (N, M, 3) in ``units``; NaN = occluded
    units: str = 'mm'
    subject: str = ''

    @property
    def times(self) -> np.ndarray:
        """Return the sample times [s]: frame number / capture rate."""
        return self.frames.astype(float) / self.rate


# Units a Devices channel may carry: volts (times a scale the caller knows), or the quantity's
# own units.
VOLTS = {'V': 1.0, 'mV': 1e-3}
AMPS = {'A': 1.0, 'mA': 1e-3}
RADIANS = {'rad': 1.0, 'deg': math.pi / 180.0}


@dataclass
class NexusDevices:
    """The Devices section: analog channels at the device rate, in the file's units."""

    rate: float  # [Hz] device sample rate
    frames: np.ndarray  # (K,) int capture frame numbers
    sub_frames: np.ndarray  # (K,) int device sample within the frame
    channels: list[str]  # channel names (the fields line)
    groups: list[str]  # device output name of each channel
    units: list[str]  # unit cell of each channel
    values: np.ndarray  # (K, C); NaN = empty cell

    def times(self, frame_rate: float) -> np.ndarray:
        """Return the sample times [s] on the Trajectories time base (frame / frame rate).

        :param frame_rate: the capture (Trajectories) rate [Hz].
        """
        return self.frames.astype(float) / frame_rate + self.sub_frames / self.rate

    def index(self, name: str) -> int:
        """Return the column of channel ``name`` (a channel name, or ``group:channel``).

        :raises KeyError: naming the channels there are, if ``name`` is absent or ambiguous.
        """
        full = [f'{g}:{c}' for g, c in zip(self.groups, self.channels, strict=True)]
        hits = [k for k, (c, f) in enumerate(zip(self.channels, full, strict=True))
                if name in (c, f)]
        if len(hits) != 1:
            problem = 'is ambiguous' if hits else 'not found'
            raise KeyError(f'Devices channel {name!r} {problem}: the section has {full}')
        return hits[0]

    def pair_in_si(self, names: Sequence[str], volt_scale: float, direct: dict[str, float],
                   quantity: str) -> np.ndarray:
        """Return channels ``names`` (joint 1, joint 2) in SI, (K, 2).

        A channel in volts is multiplied by ``volt_scale``; one in a unit of ``direct`` (e.g.
        :data:`AMPS`) by that unit's factor.

        :raises KeyError: a channel is absent or ambiguous (:meth:`index`).
        :raises ValueError: not two names, or a channel in a unit that is neither.
        """
        if len(names) != 2:
            raise ValueError(f'{quantity} channels {list(names)}: expected two (joint 1, 2)')
        cols = []
        for name in names:
            k = self.index(name)
            unit = self.units[k]
            if unit in VOLTS:
                factor = VOLTS[unit] * volt_scale
            elif unit in direct:
                factor = direct[unit]
            else:
                raise ValueError(f'Devices channel {name!r} has units {unit!r}: expected one of '
                                 f'{sorted(VOLTS) + sorted(direct)}')
            cols.append(self.values[:, k] * factor)
        return np.stack(cols, axis=1)


@dataclass
class _Header:
    """The five header lines of a section, split into cells (trailing padding removed)."""

    sep: str
    rate: float
    names: list[str]  # the names line, padded to ncols
    fields: list[str]
    units: list[str]  # the units line, padded to ncols
    ncols: int


def _split(line: str, sep: str) -> list[str]:
    return [cell.strip() for cell in line.split(sep)]


def _is_blank(line: str) -> bool:
    return not line.strip().strip(',;').strip()


def _find_section(lines: list[str], name: str) -> int:
    for i, line in enumerate(lines):
        head = line.split(',', 1)[0].split(';', 1)[0].strip()
        if head == name:
            return i
    return -1


def _parse_header(lines: list[str], start: int, name: str, source: str) -> _Header:
    """Split the five header lines of section ``name`` at ``start``; check rate and fields."""
    if start + _HEADER_LINES > len(lines):
        raise NexusFormatError(len(lines), f'file ends inside the {name} header: expected '
                               'the rate, names, "Frame,Sub Frame,..." and units lines', source)
    fields_line = lines[start + 3]
    sep = ';' if fields_line.count(';') > fields_line.count(',') else ','
    rate_cells = _split(lines[start + 1], sep)
    what = 'capture' if name == SECTION else name
    try:
        rate = float(rate_cells[0].replace(',', '.'))
    except ValueError:
        raise NexusFormatError(start + 2, f'expected the {what} rate [Hz], got '
                               f'{lines[start + 1].strip()!r}', source) from None
    if not (math.isfinite(rate) and rate > 0.0):
        raise NexusFormatError(start + 2, f'{what} rate must be > 0 Hz, got {rate}', source)
    fields = _split(fields_line, sep)
    while fields and fields[-1] == '':
        fields.pop()
    if len(fields) < 3 or fields[0] != 'Frame' or fields[1] != 'Sub Frame':
        raise NexusFormatError(start + 4, f'expected "Frame,Sub Frame,...", got '
                               f'{fields_line.strip()!r}', source)
    ncols = len(fields)
    pad = [''] * ncols
    return _Header(sep, rate, (_split(lines[start + 2], sep) + pad)[:ncols], fields,
                   (_split(lines[start + 4], sep) + pad)[:ncols], ncols)


def _marker_header(head: _Header, start: int, source: str) -> tuple[list[str], str, str]:
    """Check a Trajectories header: X,Y,Z triples, names, one unit; return labels, subject."""
    axes = head.fields[2:]
    if len(axes) % 3 or any(axes[i:i + 3] != ['X', 'Y', 'Z'] for i in range(0, len(axes), 3)):
        raise NexusFormatError(start + 4, 'expected X,Y,Z column triples after "Frame,Sub '
                               f'Frame", got {",".join(axes)!r}', source)
    n_markers = len(axes) // 3
    cells = head.names
    labels, subject = [], ''
    for k in range(n_markers):
        cell = cells[2 + 3 * k]
        if not cell or any(cells[2 + 3 * k + j] for j in (1, 2)):
            raise NexusFormatError(start + 3, f'expected a "Subject:Marker" name followed by two '
                                   f'empty cells at column {3 + 3 * k}, got '
                                   f'{cells[2 + 3 * k:5 + 3 * k]}', source)
        subject, _, marker = cell.rpartition(':')
        labels.append(marker)
    if len(set(labels)) != len(labels):
        raise NexusFormatError(start + 3, f'duplicate marker names {labels}', source)

    unit_cells = head.units[2:]
    units = unit_cells[0]
    if units not in ('mm', 'm'):
        raise NexusFormatError(start + 5, f'expected a units row of "mm" or "m" cells, got '
                               f'{",".join(head.units)!r}', source)
    for k, label in enumerate(labels):
        own = unit_cells[3 * k:3 * k + 3]
        if any(c != units for c in own):
            raise NexusFormatError(start + 5, f'marker {label!r} (columns {3 + 3 * k}-'
                                   f'{5 + 3 * k}) has units {own}, the first marker '
                                   f'{labels[0]!r} has {units!r}: one unit for all markers',
                                   source)
    return labels, subject, units


def _data_end(lines: list[str], first: int) -> int:
    """Return the index after the data block: the first blank or comma-only line, or EOF."""
    for i in range(first, len(lines)):
        if not lines[i][:1].isdigit() and _is_blank(lines[i]):  # data rows start with a digit
            return i
    return len(lines)


def _locate_bad_row(block: list[str], first_line: int, sep: str, ncols: int,
                    source: str) -> NexusFormatError:
    """Find the first row numpy refused and say what was wrong (error path only)."""
    for k, line in enumerate(block):
        cells = _split(line, sep)
        if len(cells) != ncols:
            return NexusFormatError(first_line + k, f'expected {ncols} cells (Frame, Sub Frame '
                                    f'and {ncols - 2} values), got {len(cells)}', source)
        for j, cell in enumerate(cells):
            if j < 2 and not cell:
                return NexusFormatError(first_line + k, 'expected a frame number, got an '
                                        'empty cell', source)
            try:
                float(cell.replace(',', '.')) if cell else None
            except ValueError:
                return NexusFormatError(first_line + k, f'expected a number in column {j + 1}, '
                                        f'got {cell!r}', source)
    return NexusFormatError(first_line, 'could not parse the data block', source)


def _unpad(block: list[str], first_line: int, sep: str, ncols: int, source: str) -> list[str]:
    """Drop trailing empty cells beyond ``ncols``; a non-empty one is an error naming the line.

    Rows shorter than ``ncols`` are left for :func:`_locate_bad_row` to report.
    """
    extra = [line.count(sep) - (ncols - 1) for line in block]
    if not any(e > 0 for e in extra):
        return block
    out = []
    for k, (line, e) in enumerate(zip(block, extra, strict=True)):
        if e > 0:
            cut = len(line)
            for _ in range(e):
                cut = line.rindex(sep, 0, cut)
            if line[cut:].strip(sep + ' \t'):
                cells = _split(line, sep)
                col = next(j for j in range(len(cells) - 1, ncols - 1, -1) if cells[j])
                raise NexusFormatError(first_line + k, f'expected {ncols} cells (Frame, Sub '
                                       f'Frame and {ncols - 2} values) and empty padding, got '
                                       f'{cells[col]!r} in column {col + 1}', source)
            line = line[:cut]
        out.append(line)
    return out


def _parse_block(block: list[str], first_line: int, sep: str, ncols: int,
                 source: str) -> np.ndarray:
    """Parse the data rows into an (N, ncols) float array with NaN for empty cells."""
    block = _unpad(block, first_line, sep, ncols, source)
    text = '\n'.join(block) + '\n'
    if sep == ';':
        text = text.replace(',', '.').replace(';', ',')
    # Empty cells become 'nan'; two passes because str.replace does not overlap matches.
    text = text.replace(',,', ',nan,').replace(',,', ',nan,').replace(',\n', ',nan\n')
    try:
        data = np.loadtxt(io.StringIO(text), delimiter=',', ndmin=2)
    except ValueError:
        raise _locate_bad_row(block, first_line, sep, ncols, source) from None
    if data.shape[1] != ncols:
        raise _locate_bad_row(block, first_line, sep, ncols, source)
    bad = ~np.isfinite(data[:, :2])
    if bad.any():
        row = int(np.argmax(bad.any(axis=1)))
        raise NexusFormatError(first_line + row, 'expected a frame number and sub frame, got '
                               'an empty cell', source)
    return data


def _section(lines: list[str], start: int, name: str, source: str
             ) -> tuple[_Header, np.ndarray]:
    head = _parse_header(lines, start, name, source)
    first = start + _HEADER_LINES
    end = _data_end(lines, first)
    if end == first:
        raise NexusFormatError(first + 1, 'expected data rows after the units line', source)
    return head, _parse_block(lines[first:end], first + 1, head.sep, head.ncols, source)


def parse_nexus(text: str, source: str = '') -> NexusTrajectories:
    """Parse the Trajectories section of a Nexus CSV export given as text.

    :param text: the whole file's text (any line ends).
    :param source: a file name for error messages.
    :return: the trajectories, positions in the file's units.
    :raises NexusFormatError: naming the line and what was expected.
    """
    lines = text.splitlines()
    start = _find_section(lines, SECTION)
    if start < 0:
        raise NexusFormatError(1, f'no "{SECTION}" section: expected a line "{SECTION}" '
                               'followed by the rate, names, fields and units lines', source)
    head = _parse_header(lines, start, SECTION, source)
    labels, subject, units = _marker_header(head, start, source)
    _, data = _section(lines, start, SECTION, source)
    n = data.shape[0]
    return NexusTrajectories(rate=head.rate, frames=data[:, 0].astype(np.int64),
                             sub_frames=data[:, 1].astype(np.int64), markers=labels,
                             positions=data[:, 2:].reshape(n, len(labels), 3), units=units,
                             subject=subject)


def parse_devices(text: str, source: str = '') -> NexusDevices | None:
    """Parse the Devices section (analog channels) of a Nexus CSV export; None if absent.

    :raises NexusFormatError: naming the line and what was expected.
    """
    lines = text.splitlines()
    start = _find_section(lines, DEVICES)
    if start < 0:
        return None
    head, data = _section(lines, start, DEVICES, source)
    groups, group = [], ''
    for cell in head.names[2:]:
        group = cell or group  # a device output's name heads its first column only
        groups.append(group)
    return NexusDevices(rate=head.rate, frames=data[:, 0].astype(np.int64),
                        sub_frames=data[:, 1].astype(np.int64), channels=head.fields[2:],
                        groups=groups, units=head.units[2:], values=data[:, 2:])


def _read_text(path: pathlib.Path) -> str:
    raw = path.read_bytes()
    try:
        return raw.decode('utf-8-sig')
    except UnicodeDecodeError:
        return raw.decode('latin-1')


def read_nexus(path: str | pathlib.Path) -> NexusTrajectories:
    """Read the Trajectories of a Nexus CSV export file.

    :raises NexusFormatError: on a malformed file (line number and expectation in the message).
    :raises OSError: if the file cannot be read.
    """
    path = pathlib.Path(path)
    return parse_nexus(_read_text(path), source=str(path))


def read_nexus_file(path: str | pathlib.Path
                    ) -> tuple[NexusTrajectories, NexusDevices | None]:
    """Read the Trajectories and, if present, the Devices section of a Nexus CSV export.

    :raises NexusFormatError: on a malformed file (line number and expectation in the message).
    :raises OSError: if the file cannot be read.
    """
    path = pathlib.Path(path)
    text = _read_text(path)
    return parse_nexus(text, source=str(path)), parse_devices(text, source=str(path))


def _device_lines(dev: NexusDevices, sep: str, decimals: int) -> list[str]:
    names, last = [], None
    for g in dev.groups:
        names.append('' if g == last else g)
        last = g
    cells = np.char.mod(f'%.{decimals}f', dev.values)
    cells[~np.isfinite(dev.values)] = ''
    if sep == ';':
        cells = np.char.replace(cells, '.', ',')
    index = np.stack([dev.frames.astype(str), dev.sub_frames.astype(str)], axis=1)
    rows = np.concatenate([index, cells], axis=1)
    return [DEVICES, f'{dev.rate:g}', sep * 2 + sep.join(names),
            sep.join(['Frame', 'Sub Frame', *dev.channels]), sep * 2 + sep.join(dev.units),
            *(sep.join(row) for row in rows.tolist())]


def format_nexus(traj: NexusTrajectories, *, sep: str = ',', newline: str = '\n',
                 trailing_comma: bool = False, preamble: bool = True,
                 decimals: int = 5, devices: NexusDevices | None = None,
                 pad: bool = False) -> str:
    """Return ``traj`` as the text of a Nexus CSV export (NaN written as empty cells).

    :param preamble: write a Devices section before Trajectories, as Nexus does (``devices``,
        or a two-sample force plate stand-in).
    :param pad: pad every line with separators to the widest section, as an Excel re-save.
    """
    n, m = traj.positions.shape[:2]
    tail = sep if trailing_comma else ''
    prefix = f'{traj.subject}:' if traj.subject else ''
    out: list[str] = []
    if devices is not None:
        out += _device_lines(devices, sep, decimals) + ['']
    elif preamble:
        out += ['Devices', '1000', f'{sep}{sep}Force Plate 1 - Force{sep}{sep}',
                f'Frame{sep}Sub Frame{sep}Fx{sep}Fy{sep}Fz', f'{sep}{sep}N{sep}N{sep}N',
                f'1{sep}0{sep}0{sep}0{sep}0', f'1{sep}1{sep}0{sep}0{sep}0', sep * 4]
    out += [SECTION, f'{traj.rate:g}',
            sep * 2 + sep.join(f'{prefix}{name}{sep}{sep}' for name in traj.markers) + tail,
            f'Frame{sep}Sub Frame' + f'{sep}X{sep}Y{sep}Z' * m + tail,
            sep * 2 + sep.join([traj.units] * (3 * m)) + tail]
    cells = np.char.mod(f'%.{decimals}f', traj.positions.reshape(n, 3 * m))
    cells[~np.isfinite(traj.positions.reshape(n, 3 * m))] = ''
    if sep == ';':
        cells = np.char.replace(cells, '.', ',')
    index = np.stack([traj.frames.astype(str), traj.sub_frames.astype(str)], axis=1)
    rows = np.concatenate([index, cells], axis=1)
    out += [sep.join(row) + tail for row in rows.tolist()]
    if pad:
        width = max(line.count(sep) for line in out)
        out = [line + sep * (width - line.count(sep)) for line in out]
    return newline.join(out) + newline


def write_nexus(path: str | pathlib.Path, traj: NexusTrajectories, **kwargs: object) -> None:
    """Write ``traj`` as a Nexus CSV export (options as :func:`format_nexus`)."""
    text = format_nexus(traj, **kwargs)  # type: ignore[arg-type]
    pathlib.Path(path).write_bytes(text.encode())
