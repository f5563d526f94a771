"""Drive a managed (lifecycle) node's transitions from a tool (a short-lived client node)."""
from __future__ import annotations

from dataclasses import replace
import time

from lifecycle_msgs.msg import State, Transition
from lifecycle_msgs.srv import ChangeState, GetState
import rclpy
from rclpy.context import Context
from rclpy.signals import SignalHandlerOptions

from trident_bringup.description import NodeSpec
from trident_common_ros.services import (
    FIRST_ATTEMPT,
    SpinUntil,
    call_idempotent,
    executor_spinner,
)

DRIVER = ('trident_driver', 'driver_node')
TRANSITIONS = {'configure': Transition.TRANSITION_CONFIGURE,
               'activate': Transition.TRANSITION_ACTIVATE,
               'deactivate': Transition.TRANSITION_DEACTIVATE,
               'cleanup': Transition.TRANSITION_CLEANUP}
# Where each transition leaves the node. A transition is not idempotent (rclpy's lifecycle
# node raises on a repeat instead of answering), so a reply that DDS lost
# (trident_common_ros.services) is made up for by asking the node's state, not by a repeat.
GOALS = {'configure': State.PRIMARY_STATE_INACTIVE, 'activate': State.PRIMARY_STATE_ACTIVE,
         'deactivate': State.PRIMARY_STATE_INACTIVE, 'cleanup': State.PRIMARY_STATE_UNCONFIGURED}


class LifecycleError(RuntimeError):
    """A node did not answer, or refused, a lifecycle transition."""


def managed(specs: list[NodeSpec]) -> tuple[list[NodeSpec], list[str]]:
    """Return ``specs`` with the driver waiting for transitions, and the managed node names."""
    out, nodes = [], []
    for spec in specs:
        if (spec.package, spec.executable) == DRIVER:
            spec = replace(spec, parameters={**spec.parameters, 'autostart': False})
            # the fully qualified name, e.g. r1/trident_driver under --namespace r1
            nodes.append(f'{spec.namespace.strip("/")}/{spec.name}'.lstrip('/'))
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
    spin_until = executor_spinner(executor)
    try:
        client = node.create_client(ChangeState, f'/{node_name}/change_state')
        state = node.create_client(GetState, f'/{node_name}/get_state')
        if not client.wait_for_service(timeout_sec=timeout):
            raise LifecycleError(f'/{node_name}/change_state not served (waited {timeout} s)')
        state.wait_for_service(timeout_sec=timeout)  # served with change_state; only asked late
        for name in transitions:
            if not _transition(client, state, name, spin_until, timeout):
                raise LifecycleError(f'{node_name}: {name} refused')
        return f'{node_name}: {", ".join(transitions)}'
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def _transition(change: object, state: object, name: str, spin_until: SpinUntil,
                timeout: float) -> bool:
    """Request transition ``name``; True once done, False if refused.

    :raises LifecycleError: when neither the reply nor the node's state shows an outcome in
        ``timeout`` seconds.
    """
    end = time.monotonic() + timeout
    future = change.call_async(ChangeState.Request(transition=Transition(id=TRANSITIONS[name])))
    try:
        while True:
            if spin_until(future.done, max(min(FIRST_ATTEMPT, end - time.monotonic()), 0.0)):
                return future.result().success
            now = call_idempotent(state, GetState.Request(), spin_until,
                                  max(end - time.monotonic(), 0.0))
            if now is not None and now.current_state.id == GOALS[name]:
                return True  # done; its reply was lost
            if time.monotonic() >= end:
                raise LifecycleError(f'{change.srv_name}: {name} did not answer within '
                                     f'{timeout} s')
    finally:
        if not future.done():
            change.remove_pending_request(future)
