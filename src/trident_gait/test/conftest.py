"""A test-only fake backend: answers GaitPulse with PulseStatus and moves a head pose."""
from __future__ import annotations

from collections.abc import Callable, Iterator
import math
import threading

import pytest

from trident_common import names
from trident_common.pulse import PulseError, validate_pulse
from trident_common_ros import qos
from trident_common_ros.convert import pulse_from_msg
from trident_gait.displacement import Displacement, default_table_path, load_table
from trident_gait.regimes import active_duration, pulse_duration

TABLE = load_table(default_table_path())


def weaker_robot(pulse) -> Displacement:
    """The fake robot climbs 25 % less than the table and drifts 20 % less."""
    d = TABLE.lookup(pulse.gamma_max, pulse.omega_c)
    return Displacement(0.8 * d.dx, 0.75 * d.dy)


class FakeBackend:
    """Backend stand-in: validates pulses, runs them speed_up times faster than real time."""

    def __init__(self, context, speed_up: float = 10.0, enabled: bool = True,
                 jump: Callable = weaker_robot, answer: bool = True,
                 mocap: bool = True) -> None:
        from geometry_msgs.msg import PoseStamped
        from nav_msgs.msg import Path
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from std_srvs.srv import SetBool

        from trident_msgs.msg import BackendState, GaitPulse, PulseStatus

        self.node = rclpy.create_node('fake_backend', context=context)
        self.speed_up, self.enabled, self.jump, self.answer = speed_up, enabled, jump, answer
        self.mocap = mocap
        self.head = [0.0, 0.0]
        self.queue: list = []
        self.received: list = []
        self.current = None
        self.t0 = 0.0
        self.moved = False
        self.PulseStatus, self.PoseStamped, self.Path = PulseStatus, PoseStamped, Path
        self.BackendState = BackendState
        self.status_pub = self.node.create_publisher(PulseStatus, names.PULSE_STATUS, qos.COMMAND)
        # head poses in batches of two, as mocap_node sends them (docs/contract.md#batches)
        self.pose_pub = self.node.create_publisher(Path, names.HEAD_POSE_BATCH, qos.BATCH)
        self.poses: list = []
        self.state_pub = self.node.create_publisher(BackendState, names.BACKEND_STATE,
                                                    qos.LATCHED)
        self.node.create_subscription(GaitPulse, names.GAIT_PULSE, self.on_pulse, qos.COMMAND)
        self.node.create_service(SetBool, names.ENABLE, self.on_enable)
        self.node.create_timer(0.005, self.step)
        self.node.create_timer(0.01, self.publish_pose)
        self.node.create_timer(BackendState.HEARTBEAT_PERIOD, self.publish_state)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()

    def now(self) -> float:
        return self.node.get_clock().now().nanoseconds * 1e-9

    def status(self, pulse_id: int, state: int, reason: str = '') -> None:
        msg = self.PulseStatus(id=pulse_id, state=state, reason=reason)
        msg.header.stamp = self.node.get_clock().now().to_msg()
        self.status_pub.publish(msg)

    def on_pulse(self, msg) -> None:
        pulse = pulse_from_msg(msg)
        self.received.append(pulse)
        try:
            validate_pulse(pulse)
        except PulseError as err:
            self.status(pulse.id, self.PulseStatus.REJECTED, str(err))
            return
        if not self.enabled:
            self.status(pulse.id, self.PulseStatus.REJECTED, 'motors disabled: call '
                        '/trident/enable')
            return
        self.queue.append(pulse)
        self.status(pulse.id, self.PulseStatus.QUEUED)

    def on_enable(self, request, response):
        self.enabled = request.data
        self.publish_state()
        response.success = True
        return response

    def step(self) -> None:
        if self.current is None:
            if not self.queue:
                return
            self.current, self.t0, self.moved = self.queue.pop(0), self.now(), False
            self.status(self.current.id, self.PulseStatus.COMPRESSING)
        p = self.current
        t = (self.now() - self.t0) * self.speed_up
        if not self.moved and t >= active_duration(p.gamma_max, p.omega_c, p.omega_e):
            d = self.jump(p)
            self.head = [self.head[0] + d.dx, self.head[1] + d.dy]
            self.moved = True
        if t >= pulse_duration(p) and self.answer:
            self.status(p.id, self.PulseStatus.DONE)
            self.current = None

    def publish_pose(self) -> None:
        if not self.mocap:
            return
        msg = self.PoseStamped()
        msg.header.frame_id = names.FRAME_WALL
        msg.header.stamp = self.node.get_clock().now().to_msg()
        msg.pose.position.x, msg.pose.position.y = self.head
        msg.pose.orientation.w = 1.0
        self.poses.append(msg)
        if len(self.poses) == 2:
            self.pose_pub.publish(self.Path(poses=self.poses))
            self.poses = []

    def publish_state(self) -> None:
        msg = self.BackendState(enabled=self.enabled, estop=False, ready=True,
                                state='fake backend', bus_voltage=11.0)
        msg.header.stamp = self.node.get_clock().now().to_msg()
        self.state_pub.publish(msg)

    def close(self) -> None:
        self.executor.shutdown()
        self.thread.join(2.0)
        self.node.destroy_node()


@pytest.fixture
def fake_backend(rclpy_context) -> Iterator[Callable[..., FakeBackend]]:
    made: list[FakeBackend] = []

    def factory(**kwargs) -> FakeBackend:
        made.append(FakeBackend(rclpy_context, **kwargs))
        return made[-1]

    yield factory
    for b in made:
        b.close()


DEG = math.pi / 180
