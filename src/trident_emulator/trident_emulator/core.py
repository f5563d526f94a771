"""The firmware core (``firmware/trident_teensy/src/core``) through its C ABI, with ctypes.

``capi/trident_fw_capi.h`` declares the ABI; this module mirrors it. The library is the one
this package installs (built by setup.py with the firmware's Makefile), or ``TRIDENT_FW_LIB``.
"""
from __future__ import annotations

import ctypes
import os
import pathlib

ABI_VERSION = 1  # TRIDENT_FW_ABI_VERSION in trident_fw_capi.h
LIB_NAME = 'libtrident_fw.so'
LIB_ENV = 'TRIDENT_FW_LIB'


class CoreLoadError(RuntimeError):
    """The firmware library is missing or speaks another ABI."""


class Sensors(ctypes.Structure):
    """``trident_fw_sensors``: what the board reads each tick."""

    _fields_ = [('count', ctypes.c_int32 * 2), ('current', ctypes.c_float * 2),
                ('bus_voltage', ctypes.c_float), ('driver_fault', ctypes.c_uint8)]


class Outputs(ctypes.Structure):
    """``trident_fw_outputs``: what the board drives each tick."""

    _fields_ = [('duty', ctypes.c_float * 2), ('drive_enable', ctypes.c_uint8)]


def library_path() -> pathlib.Path:
    """Return the firmware library: ``$TRIDENT_FW_LIB``, else this package's installed copy.

    :raises CoreLoadError: if it does not exist.
    """
    if os.environ.get(LIB_ENV):
        path = pathlib.Path(os.environ[LIB_ENV])
    else:
        from ament_index_python.packages import (
            PackageNotFoundError,
            get_package_share_directory,
        )
        try:
            share = get_package_share_directory('trident_emulator')
        except PackageNotFoundError:
            raise CoreLoadError('trident_emulator is not installed (colcon build), and '
                                f'{LIB_ENV} is not set') from None
        path = pathlib.Path(share) / 'lib' / LIB_NAME
    if not path.exists():
        raise CoreLoadError(f'firmware library {path} does not exist (colcon build '
                            'trident_emulator builds it)')
    return path


def _load(path: pathlib.Path) -> ctypes.CDLL:
    lib = ctypes.CDLL(str(path))
    fw, size, u8p = ctypes.c_void_p, ctypes.c_size_t, ctypes.POINTER(ctypes.c_uint8)
    signatures = {
        'trident_fw_abi_version': (ctypes.c_int, []),
        'trident_fw_new': (fw, []),
        'trident_fw_free': (None, [fw]),
        'trident_fw_set_identity': (None, [fw, ctypes.c_uint16, ctypes.c_uint32]),
        'trident_fw_rx_free': (size, [fw]),
        'trident_fw_feed': (size, [fw, ctypes.c_char_p, size]),
        'trident_fw_take': (size, [fw, u8p, size]),
        'trident_fw_tick': (None, [fw, ctypes.c_uint32, ctypes.POINTER(Sensors),
                                   ctypes.POINTER(Outputs)]),
        'trident_fw_port_opened': (None, [fw]),
        'trident_fw_flags': (ctypes.c_uint16, [fw]),
        'trident_fw_rx_errors': (ctypes.c_uint16, [fw]),
        'trident_fw_tx_dropped': (ctypes.c_uint32, [fw]),
        'trident_fw_session': (ctypes.c_int, [fw]),
        'trident_fw_rad_per_count': (ctypes.c_float, []),
    }
    for name, (restype, argtypes) in signatures.items():
        func = getattr(lib, name)
        func.restype, func.argtypes = restype, argtypes
    version = lib.trident_fw_abi_version()
    if version != ABI_VERSION:
        raise CoreLoadError(f'{path} has C ABI version {version}, this module speaks '
                            f'{ABI_VERSION}')
    return lib


class FirmwareCore:
    """One firmware instance (one board): bytes in and out, a 1 kHz tick, plant I/O."""

    TAKE_CHUNK = 8192  # the core's tx ring size

    def __init__(self, path: pathlib.Path | None = None) -> None:
        """Load the library (once per path) and boot a firmware instance.

        :raises CoreLoadError: if the library is missing or of another ABI.
        """
        self._lib = _load(path or library_path())
        self._fw = self._lib.trident_fw_new()
        if not self._fw:
            raise CoreLoadError('trident_fw_new failed (out of memory)')
        self._buf = (ctypes.c_uint8 * self.TAKE_CHUNK)()
        self.sensors = Sensors()
        self.outputs = Outputs()
        self.rad_per_count = float(self._lib.trident_fw_rad_per_count())

    def close(self) -> None:
        """Free the instance."""
        if self._fw:
            self._lib.trident_fw_free(self._fw)
            self._fw = None

    def set_identity(self, protocol_version: int, firmware_build: int) -> None:
        """Speak as another firmware: what HELLO is checked against and VERSION reports."""
        self._lib.trident_fw_set_identity(self._fw, protocol_version, firmware_build)

    @property
    def rx_free(self) -> int:
        """Bytes the rx ring takes now."""
        return self._lib.trident_fw_rx_free(self._fw)

    def feed(self, data: bytes) -> int:
        """Push received bytes; return how many were taken (the rest must wait)."""
        return self._lib.trident_fw_feed(self._fw, data, len(data))

    def take(self) -> bytes:
        """Pop everything the firmware has queued to send."""
        out = b''
        while True:
            n = self._lib.trident_fw_take(self._fw, self._buf, self.TAKE_CHUNK)
            if not n:
                return out
            out += bytes(self._buf[:n])

    def tick(self, now_us: int) -> Outputs:
        """Run one control period with :attr:`sensors`; return (and keep) the outputs."""
        self._lib.trident_fw_tick(self._fw, now_us & 0xFFFFFFFF, ctypes.byref(self.sensors),
                                  ctypes.byref(self.outputs))
        return self.outputs

    def port_opened(self) -> None:
        """Report that the host reopened the port: the next tick sends a leading 0x00."""
        self._lib.trident_fw_port_opened(self._fw)

    @property
    def flags(self) -> int:
        """Return the StatusFlag word."""
        return self._lib.trident_fw_flags(self._fw)

    @property
    def rx_errors(self) -> int:
        """Return the count of rejected host frames (mod 2^16)."""
        return self._lib.trident_fw_rx_errors(self._fw)

    @property
    def tx_dropped(self) -> int:
        """Return the frames dropped because the tx ring was full."""
        return self._lib.trident_fw_tx_dropped(self._fw)

    @property
    def session(self) -> bool:
        """Return True once a HELLO opened a session."""
        return bool(self._lib.trident_fw_session(self._fw))
