"""``TridentCommander``: steer and pulse the robot from your own Python code.

In the manner of nav2_simple_commander's ``BasicNavigator``: one object owns a node and an
executor, and each call spins them just long enough. The ``steer`` and ``set_gait`` CLIs and the
demo are built on it::

    commander = TridentCommander()
    commander.wait_until_ready()
    commander.enable_motors()
    commander.steer_to(0.0, 0.40, obstacles=[(-0.06, 0.12, 0.06, 0.22)])
    while not commander.is_done():
        print(commander.feedback())
    print(commander.result())
    commander.destroy()
"""
from __future__ import annotations

from collections.abc import Callable, Sequence
import math

from action_msgs.msg import GoalStatus
from geometry_msgs.msg import Point, PoseStamped
from nav_msgs.msg import Path
import rclpy
from rclpy.action import ActionClient
from rclpy.action.client import ClientGoalHandle
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future
from std_srvs.srv import SetBool

from trident_common import names
from trident_common_ros import qos
from trident_common_ros.services import call_idempotent, executor_spinner
from trident_gait.regimes import Regime
from trident_msgs.action import Steer
from trident_msgs.msg import Obstacle
from trident_msgs.srv import SetGait

Rectangle = tuple[float, float, float, float]  # x_min, y_min, x_max, y_max [m], wall frame


class CommanderError(RuntimeError):
    """A request could not be made: no server, no answer, or no goal to act on."""


class TridentCommander:
    """A client of gait_node (Steer, SetGait) and the backend (enable), for scripts and nodes."""

    def __init__(self, node_name: str = 'trident_commander', namespace: str = '',
                 args: list[str] | None = None, context: Context | None = None) -> None:
        """Create the commander's node in ``context`` (a private one by default).

        A private context is initialised without rclpy's signal handlers, so Ctrl-C in the
        caller raises KeyboardInterrupt and the commander can still cancel its goal.
        """
        self._own_context = context is None
        self.context = Context() if context is None else context
        if self._own_context:
            rclpy.init(args=args, context=self.context,
                       signal_handler_options=SignalHandlerOptions.NO)
        self.node = Node(node_name, namespace=namespace, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._spin_until = executor_spinner(self.executor)
        self._steer = ActionClient(self.node, Steer, names.STEER)
        self._set_gait = self.node.create_client(SetGait, names.SET_GAIT)
        self._enable = self.node.create_client(SetBool, names.ENABLE)
        self._pose: PoseStamped | None = None
        # the 20 Hz batches, not the 100 Hz poses: a script's process wakes 20 times a second
        self.node.create_subscription(Path, names.HEAD_POSE_BATCH, self._on_poses,
                                      qos.BATCH_LISTENER)
        self._goal: ClientGoalHandle | None = None
        self._result: Future | None = None
        self._feedback: Steer.Feedback | None = None
        self._on_feedback: Callable[[Steer.Feedback], None] | None = None

    # ---- plumbing -----------------------------------------------------------------------------
    def _on_poses(self, batch: Path) -> None:
        if batch.poses:
            self._pose = batch.poses[-1]

    def spin_until(self, done: Callable[[], bool], timeout: float) -> bool:
        """Spin the commander's node until ``done()`` or ``timeout`` seconds; return ``done()``."""
        return self._spin_until(done, timeout)

    def _call(self, client: object, request: object, timeout: float, what: str,
              idempotent: bool = False) -> object:
        """Call ``client``; an ``idempotent`` request is sent again if its reply is lost."""
        if not self.spin_until(client.service_is_ready, timeout):
            raise CommanderError(f'no service {client.srv_name} ({what})')
        if idempotent:
            reply = call_idempotent(client, request, self.spin_until, timeout)
        else:  # SetGait: a repeat would start the gait over
            future = client.call_async(request)
            reply = future.result() if self.spin_until(future.done, timeout) else None
        if reply is None:
            raise CommanderError(f'{client.srv_name} did not answer within {timeout:.1f} s')
        return reply

    # ---- state --------------------------------------------------------------------------------
    def wait_until_ready(self, timeout: float = 10.0) -> bool:
        """Wait for gait_node's Steer and SetGait servers; False if they did not appear."""
        return self.spin_until(lambda: self._steer.server_is_ready()
                               and self._set_gait.service_is_ready(), timeout)

    def head(self, timeout: float = 0.0) -> tuple[float, float] | None:
        """Return the newest head position [m] in the wall frame, waiting up to ``timeout`` s."""
        self.spin_until(lambda: self._pose is not None, timeout)
        if self._pose is None:
            return None
        p = self._pose.pose.position
        return p.x, p.y

    # ---- requests -----------------------------------------------------------------------------
    def enable_motors(self, enabled: bool = True, timeout: float = 10.0) -> str:
        """Switch the backend's motors; return its message, CommanderError if it refused."""
        res = self._call(self._enable, SetBool.Request(data=enabled), timeout,
                         'is a backend running?', idempotent=True)
        if not res.success:
            enable = self.node.resolve_service_name(names.ENABLE)
            raise CommanderError(f'{enable} refused: {res.message}')
        return res.message

    def set_gait(self, regime: Regime | str, pulses: int = 0, gamma_max: float = 0.0,
                 omega_c: float = 0.0, omega_e: float = 0.0, rest_time: float = 0.0,
                 timeout: float = 10.0) -> SetGait.Response:
        """Run ``pulses`` pulses of a regime (0 = until STOP); SI units, 0 = regime default."""
        if isinstance(regime, str):
            try:
                regime = Regime[regime.upper()]
            except KeyError:
                raise CommanderError(f'unknown regime {regime!r}: expected one of '
                                     f'{", ".join(r.label for r in Regime)}') from None
        request = SetGait.Request(regime=int(regime), pulses=pulses, gamma_max=gamma_max,
                                  omega_c=omega_c, omega_e=omega_e, rest_time=rest_time)
        return self._call(self._set_gait, request, timeout, 'is gait_node running?')

    def steer_to(self, x: float, y: float, tolerance: float = 0.0,
                 obstacles: Sequence[Rectangle] = (), max_pulses: int = 0,
                 relative: bool = False, timeout: float = 10.0,
                 on_feedback: Callable[[Steer.Feedback], None] | None = None) -> bool:
        """Send a Steer goal to (x, y) [m], wall frame; True when gait_node accepted it.

        :param relative: the goal is relative to the current head position (obstacles are not)
        :raises CommanderError: no gait node, no head pose for ``relative``, or no answer
        """
        origin = (0.0, 0.0)
        if relative:
            head = self.head(timeout)
            if head is None:
                pose = self.node.resolve_topic_name(names.HEAD_POSE)
                raise CommanderError(f'a relative goal needs a head pose on {pose}; '
                                     'none received')
            origin = head
        if not self.spin_until(self._steer.server_is_ready, timeout):
            steer = self.node.resolve_service_name(names.STEER)
            raise CommanderError(f'no action server on {steer} (is gait_node running?)')
        goal = steer_goal((x + origin[0], y + origin[1]), tolerance, obstacles, max_pulses)
        self._feedback, self._on_feedback, self._result = None, on_feedback, None
        sent = self._steer.send_goal_async(goal, feedback_callback=self._feedback_cb)
        if not self.spin_until(sent.done, timeout):
            raise CommanderError('gait_node did not answer the steer goal')
        self._goal = sent.result()
        if not self._goal.accepted:
            self._goal = None
            return False
        self._result = self._goal.get_result_async()
        self.goal = goal
        return True

    def _feedback_cb(self, msg: object) -> None:
        self._feedback = msg.feedback
        if self._on_feedback is not None:
            self._on_feedback(msg.feedback)

    def is_done(self, spin: float = 0.1) -> bool:
        """Spin up to ``spin`` seconds; True once the current goal has a result (or none runs)."""
        if self._result is None:
            return True
        return self.spin_until(self._result.done, spin)

    def feedback(self) -> Steer.Feedback | None:
        """Return the goal's latest feedback."""
        return self._feedback

    def status(self) -> int:
        """Return the goal's ``GoalStatus`` (STATUS_UNKNOWN before a result)."""
        if self._result is None or not self._result.done():
            return GoalStatus.STATUS_UNKNOWN
        return self._result.result().status

    def result(self) -> Steer.Result | None:
        """Return the goal's result once it is done, else None."""
        if self._result is None or not self._result.done():
            return None
        return self._result.result().result

    def wait(self, timeout: float) -> Steer.Result | None:
        """Wait up to ``timeout`` s for the goal's result."""
        if self._result is None:
            raise CommanderError('no steer goal was sent')
        self.spin_until(self._result.done, timeout)
        return self.result()

    def cancel(self, timeout: float = 5.0) -> Steer.Result | None:
        """Cancel the goal (the pulse in flight finishes) and wait for its final result."""
        if self._goal is None or self._result is None:
            return None
        future = self._goal.cancel_goal_async()
        self.spin_until(future.done, timeout)
        self.spin_until(self._result.done, timeout)
        return self.result()

    def destroy(self) -> None:
        """Destroy the node (and the private context)."""
        self.executor.shutdown(timeout_sec=0.0)
        self.node.destroy_node()
        if self._own_context:
            rclpy.try_shutdown(context=self.context)


def steer_goal(target: tuple[float, float], tolerance: float = 0.0,
               obstacles: Sequence[Rectangle] = (), max_pulses: int = 0) -> Steer.Goal:
    """Build a Steer goal: target [m] and obstacles in the wall frame, 0 = node defaults."""
    return Steer.Goal(target=Point(x=target[0], y=target[1], z=0.0), tolerance=tolerance,
                      max_pulses=max_pulses,
                      obstacles=[Obstacle(x_min=a, y_min=b, x_max=c, y_max=d)
                                 for a, b, c, d in obstacles])


def describe_result(result: Steer.Result) -> str:
    """Return one line: reached or not, why, where the head ended, pulses and time."""
    status = 'reached' if result.reached else 'NOT reached'
    where = (f'final ({result.final_position.x:.3f}, {result.final_position.y:.3f}) m, error '
             f'{result.error:.3f} m' if math.isfinite(result.error) else
             'final position unknown')
    return (f'{status}: {result.message} ({where}, {result.pulses} pulses, '
            f'{result.elapsed:.1f} s)')
