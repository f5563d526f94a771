"""Switch the motors through ``trident/enable`` from a tool (a short-lived client node)."""
from __future__ import annotations

import rclpy
from rclpy.context import Context
from rclpy.signals import SignalHandlerOptions
from std_srvs.srv import SetBool

from trident_common import names
from trident_common_ros.services import call_idempotent, executor_spinner


class MotorCommandError(RuntimeError):
    """The backend did not answer, or refused, an enable/disable request."""


def set_motors(enabled: bool, timeout: float = 5.0, namespace: str = '/') -> str:
    """Call ``trident/enable`` in ``namespace`` with ``enabled``; return the backend's message.

    :raises MotorCommandError: when no backend answers within ``timeout`` or it refuses.
    """
    context = Context()
    # no signal handlers: the calling tool owns SIGINT/SIGTERM (bringup's shutdown sequence)
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('trident_motor_switch', context=context, namespace=namespace)
    service = names.absolute(names.ENABLE, namespace)
    try:
        client = node.create_client(SetBool, names.ENABLE)
        if not client.wait_for_service(timeout_sec=timeout):
            raise MotorCommandError(f'no backend serves {service} (waited {timeout} s)')
        executor = rclpy.executors.SingleThreadedExecutor(context=context)
        executor.add_node(node)
        # enable/disable are idempotent: a request whose reply DDS lost is sent again
        response = call_idempotent(client, SetBool.Request(data=enabled),
                                   executor_spinner(executor), timeout)
        executor.shutdown()
        if response is None:
            raise MotorCommandError(f'{service} did not answer within {timeout} s')
        if not response.success:
            raise MotorCommandError(f'{service} refused: {response.message}')
        return response.message
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)
