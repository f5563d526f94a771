"""Vicon Nexus CSV export (re-exported): the reader lives in :mod:`trident_common.nexus`.

It moved to the pure trident_common so that trident_sim's calibration reads Nexus captures
too without depending on trident_mocap (which depends on trident_sim in its tests). This
module keeps ``trident_mocap.nexus`` working for existing code.
"""
from __future__ import annotations

from trident_common.nexus import (
    DEVICES,
    SECTION,
    NexusDevices,
    NexusFormatError,
    NexusTrajectories,
    format_nexus,
    parse_devices,
    parse_nexus,
    read_nexus,
    read_nexus_file,
    write_nexus,
)

__all__ = ['DEVICES', 'SECTION', 'NexusDevices', 'NexusFormatError', 'NexusTrajectories',
           'format_nexus', 'parse_devices', 'parse_nexus', 'read_nexus', 'read_nexus_file',
           'write_nexus']
