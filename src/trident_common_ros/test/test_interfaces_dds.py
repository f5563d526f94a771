"""Every trident_msgs interface crosses DDS intact: topics, SetGait and the Steer action."""
import math

from geometry_msgs.msg import Point
import pytest
from rclpy.action import ActionClient, ActionServer

from trident_common import names
from trident_common_ros import qos
from trident_msgs.action import Steer
from trident_msgs.msg import (
    GaitPulse,
    GaitState,
    JumpMetrics,
    MarkerSet,
    MotorState,
    Obstacle,
    PulseStatus,
)
from trident_msgs.srv import SetGait


def _gait_pulse():
    return GaitPulse(id=7, gamma_max=math.radians(90), omega_c=-math.radians(1000),
                     omega_e=math.radians(900), rest_time=0.25)


SAMPLES = {
    names.GAIT_PULSE: _gait_pulse(),
    names.PULSE_STATUS: PulseStatus(id=7, state=PulseStatus.REJECTED,
                                    reason='gamma_max outside the joint limit'),
    names.MOTOR_STATE: MotorState(current=[0.5, -1.25], duty=[0.4, -1.0], torque=[0.04, -0.1],
                                  bus_voltage=11.1, enabled=True, estop=False),
    names.MOCAP_MARKERS: MarkerSet(frame_number=123456, names=['head1', 'head2'],
                                   positions=[Point(x=0.1, y=0.2, z=0.3), Point()],
                                   occluded=[False, True]),
    names.JUMP_METRICS: JumpMetrics(jump_index=3, direction=JumpMetrics.DIRECTION_LEFT,
                                    apex_rise=0.031, net_rise=0.026, lateral_displacement=-0.012,
                                    slip=0.005, motor_work=1.5, efficiency=0.027,
                                    specific_resistance=37.0, gap_frames=2, valid=True),
    names.GAIT_STATE: GaitState(regime=SetGait.Request.REGIME_VERTICAL, mode='gait',
                                pulses_sent=4, segment='vertical x10', last_pulse=_gait_pulse()),
}
TYPES = {names.GAIT_PULSE: GaitPulse, names.PULSE_STATUS: PulseStatus,
         names.MOTOR_STATE: MotorState, names.MOCAP_MARKERS: MarkerSet,
         names.JUMP_METRICS: JumpMetrics, names.GAIT_STATE: GaitState}


@pytest.mark.parametrize('topic', sorted(SAMPLES))
def test_message_round_trip_over_dds(topic, make_node, executor, spin):
    node = make_node('roundtrip')
    executor.add_node(node)
    received = []
    node.create_subscription(TYPES[topic], topic, received.append, qos.COMMAND)
    pub = node.create_publisher(TYPES[topic], topic, qos.COMMAND)
    sent = SAMPLES[topic]
    sent.header.stamp = node.get_clock().now().to_msg()
    assert spin(executor, lambda: pub.get_subscription_count() > 0, 10)
    pub.publish(sent)
    assert spin(executor, lambda: received, 10), f'nothing received on {topic}'
    assert received[0] == sent


def test_set_gait_service_round_trip(make_node, executor, spin):
    server = make_node('gait_server')
    client_node = make_node('gait_client')
    executor.add_node(server)
    executor.add_node(client_node)

    def handle(request, response):
        response.accepted = request.regime == SetGait.Request.REGIME_LATERAL_LEFT
        response.message = f'regime {request.regime}, {request.pulses} pulses'
        response.effective_pulse = GaitPulse(gamma_max=math.radians(50),
                                             omega_c=math.radians(2000))
        return response

    server.create_service(SetGait, names.SET_GAIT, handle)
    client = client_node.create_client(SetGait, names.SET_GAIT)
    assert spin(executor, client.service_is_ready, 10)
    future = client.call_async(SetGait.Request(regime=SetGait.Request.REGIME_LATERAL_LEFT,
                                               pulses=10))
    assert spin(executor, future.done, 10)
    result = future.result()
    assert result.accepted
    assert result.message == 'regime 2, 10 pulses'
    assert result.effective_pulse.omega_c == pytest.approx(math.radians(2000))


def test_steer_action_gives_feedback_and_result(make_node, executor, spin):
    server_node = make_node('steer_server')
    client_node = make_node('steer_client')
    executor.add_node(server_node)
    executor.add_node(client_node)

    def execute(goal_handle):
        target = goal_handle.request.target
        for k in range(3):
            fb = Steer.Feedback(distance_remaining=1.0 - 0.25 * k, pulses_sent=k,
                                regime=SetGait.Request.REGIME_VERTICAL)
            goal_handle.publish_feedback(fb)
        goal_handle.succeed()
        return Steer.Result(reached=True, final_position=target, error=0.004, pulses=3,
                            message=f'{len(goal_handle.request.obstacles)} obstacle(s)')

    ActionServer(server_node, Steer, names.STEER, execute)
    client = ActionClient(client_node, Steer, names.STEER)
    assert spin(executor, client.server_is_ready, 10)
    feedback = []
    goal = Steer.Goal(target=Point(x=0.1, y=0.3), tolerance=0.02,
                      obstacles=[Obstacle(x_min=-0.05, y_min=0.1, x_max=0.05, y_max=0.15)])
    send = client.send_goal_async(goal, feedback_callback=lambda m: feedback.append(m.feedback))
    assert spin(executor, send.done, 10)
    handle = send.result()
    assert handle.accepted
    result_future = handle.get_result_async()
    assert spin(executor, result_future.done, 10)
    result = result_future.result().result
    assert result.reached
    assert result.final_position.y == pytest.approx(0.3)
    assert result.message == '1 obstacle(s)'
    assert [f.pulses_sent for f in feedback] == [0, 1, 2]
