"""change_state against a real lifecycle node: an outcome whose reply never came is read back."""
import threading

import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn

from trident_bringup.lifecycle import LifecycleError, change_state

RCLError = _rclpy.RCLError


class Managed(LifecycleNode):
    def __init__(self, context, refuse_activate: bool = False) -> None:
        super().__init__('managed', context=context)
        self.configured = 0
        self._refuse = refuse_activate

    def on_configure(self, state):
        self.configured += 1
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state):
        return TransitionCallbackReturn.FAILURE if self._refuse else super().on_activate(state)


@pytest.fixture
def serve(rclpy_context):
    """Spin a lifecycle node of the test's domain in a thread, surviving its callbacks' errors.

    rclpy's lifecycle node raises instead of answering a transition that is not valid in its
    state: that request gets no reply, like one whose reply DDS lost.
    """
    executor = SingleThreadedExecutor(context=rclpy_context)
    stop, errors = threading.Event(), []

    def spin():
        while not stop.is_set():
            try:
                executor.spin_once(timeout_sec=0.05)
            except RCLError as err:
                errors.append(str(err))

    thread = threading.Thread(target=spin, daemon=True)

    def start(node):
        executor.add_node(node)
        thread.start()
        return node

    yield start, errors
    stop.set()
    thread.join(5)
    executor.shutdown()


def test_a_transition_without_a_reply_is_done_when_the_node_is_in_its_goal_state(
        serve, rclpy_context):
    start, errors = serve
    node = start(Managed(rclpy_context))
    assert change_state('managed', ['configure']) == 'managed: configure'
    # configure again: the node raises, no reply comes; its state (inactive) shows it is done
    assert change_state('managed', ['configure', 'activate']) == 'managed: configure, activate'
    assert node.configured == 1
    assert any('Transition is not registered' in e for e in errors), errors
    node.destroy_node()


def test_a_refused_transition_is_an_error(serve, rclpy_context):
    start, _ = serve
    node = start(Managed(rclpy_context, refuse_activate=True))
    with pytest.raises(LifecycleError, match='managed: activate refused'):
        change_state('managed', ['configure', 'activate'])
    node.destroy_node()
