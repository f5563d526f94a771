"""Drive a managed (lifecycle) node's transitions from a tool (a short-lived client node)."""
from __future__ import annotations

from dataclasses import replace

from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState
import rclpy
from rclpy.context import Context
from rclpy.signals import SignalHandlerOptions

from trident_bringup.description import NodeSpec

DRIVER = ('trident_driver', 'driver_node')
TRANSITIONS = {'configure': Transition.TRANSITION_CONFIGURE,
               'activate': Transition.TRANSITION_ACTIVATE,
               'deactivate': Transition.TRANSITION_DEACTIVATE,
               'cleanup': Transition.TRANSITION_CLEANUP}


class LifecycleError(RuntimeError):
    """A node did not answer, or refused, a lifecycle transition."""


def managed(specs: list[NodeSpec]) -> tuple[list[NodeSpec], list[str]]:
    """Return ``specs`` with the driver waiting for transitions, and the managed node names."""
    out, nodes = [], []
    for spec in specs:
        if (spec.package, spec.executable) == DRIVER:
            spec = replace(spec, parameters={**spec.parameters, 'autostart': False})
            nodes.append(spec.name)
        out.append(spec)
    return out, nodes


def change_state(node_name: str, transitions: list[str], timeout: float = 10.0) -> str:
    """Request ``transitions`` (in order) of ``/<node_name>``; return what was done.

    :raises LifecycleError: when the node does not answer within ``timeout`` or refuses.
    """
    context = Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('trident_lifecycle_switch', context=context)
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        client = node.create_client(ChangeState, f'/{node_name}/change_state')
        if not client.wait_for_service(timeout_sec=timeout):
            raise LifecycleError(f'/{node_name}/change_state not served (waited {timeout} s)')
        for name in transitions:
            future = client.call_async(ChangeState.Request(
                transition=Transition(id=TRANSITIONS[name])))
            executor.spin_until_future_complete(future, timeout_sec=timeout)
            if not future.done():
                raise LifecycleError(f'{node_name}: {name} did not answer within {timeout} s')
            if not future.result().success:
                raise LifecycleError(f'{node_name}: {name} refused')
        return f'{node_name}: {", ".join(transitions)}'
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
