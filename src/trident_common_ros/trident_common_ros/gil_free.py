"""Publish with the GIL released, so a publish that waits in DDS stops only its own thread.

rclpy's ``Publisher.publish`` and ``publish_raw`` call ``rcl_publish`` with the GIL held. A Fast
DDS write can wait for a lock it shares with another process (a reader's shared-memory port)
or with its own discovery; on a loaded machine, when another participant joined the domain
(the steer CLI, a motor switch), a telemetry publish in the driver's reader thread was caught
waiting 230-420 ms, and every Python thread of the driver waited with it. The executor's
heartbeat timer did not run, and the firmware's 250 ms watchdog disabled the motors mid-steer.

:class:`GilFreePublisher` calls ``rcl_publish_serialized_message`` through ctypes, which
releases the GIL for the call (bench/bench_gil_free_publish.py measures the difference). The
CDR bytes come from :func:`rclpy.serialization.serialize_message` or a pre-serialising encoder
(trident_driver.cdr); the rclpy publisher stays the owner of the DDS writer.
"""
from __future__ import annotations

import ctypes

from rclpy.publisher import Publisher
from rclpy.serialization import serialize_message

RCL_RET_OK = 0
ERROR_MESSAGE_MAX = 1024  # RCUTILS_ERROR_MESSAGE_MAX_LENGTH


class PublishError(RuntimeError):
    """rcl refused the publish (the context was shut down, or the publisher is gone)."""


class _Allocator(ctypes.Structure):  # rcutils_allocator_t; unused by the publish
    _fields_ = [('allocate', ctypes.c_void_p), ('deallocate', ctypes.c_void_p),
                ('reallocate', ctypes.c_void_p), ('zero_allocate', ctypes.c_void_p),
                ('state', ctypes.c_void_p)]


class _SerializedMessage(ctypes.Structure):  # rcl_serialized_message_t (rcutils_uint8_array_t)
    _fields_ = [('buffer', ctypes.c_char_p), ('buffer_length', ctypes.c_size_t),
                ('buffer_capacity', ctypes.c_size_t), ('allocator', _Allocator)]


class _ErrorString(ctypes.Structure):  # rcutils_error_string_t
    _fields_ = [('str', ctypes.c_char * ERROR_MESSAGE_MAX)]


# rclpy has loaded both libraries already: dlopen finds them by soname, in a venv and under
# /opt/ros alike.
_rcl = ctypes.CDLL('librcl.so')
_rcutils = ctypes.CDLL('librcutils.so')
_publish = _rcl.rcl_publish_serialized_message
_publish.argtypes = [ctypes.c_void_p, ctypes.POINTER(_SerializedMessage), ctypes.c_void_p]
_publish.restype = ctypes.c_int
_error_string = _rcutils.rcutils_get_error_string
_error_string.restype = _ErrorString
_reset_error = _rcutils.rcutils_reset_error


class GilFreePublisher:
    """Publish through ``publisher``'s writer without holding the GIL during the write."""

    def __init__(self, publisher: Publisher) -> None:
        self.publisher = publisher
        self._handle = publisher.handle
        # the rcl_publisher_t; only used inside ``with self._handle`` (it raises once destroyed)
        self._pointer = self._handle.pointer

    def publish_cdr(self, data: bytes) -> None:
        """Publish ``data``, the CDR serialisation of one message of the publisher's type.

        :raises PublishError: if rcl refuses (after shutdown, or the publisher destroyed).
        """
        size = len(data)
        message = _SerializedMessage(data, size, size)
        with self._handle:  # held: the writer is not destroyed meanwhile
            ret = _publish(self._pointer, ctypes.byref(message), None)
        if ret != RCL_RET_OK:
            # rcl's error state is per thread: read and clear it in the thread that failed
            text = _error_string().str.decode(errors='replace')
            _reset_error()
            raise PublishError(f'publish on {self.publisher.topic_name} failed (rcl {ret}): '
                               f'{text}')

    def publish(self, msg: object) -> None:
        """Serialise ``msg`` (the GIL held: Python objects) and publish it without the GIL."""
        self.publish_cdr(serialize_message(msg))
