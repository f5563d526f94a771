"""visualizer over DDS: trail from head-pose batches, goal, obstacles and plan from SteerPlan."""
from __future__ import annotations

from geometry_msgs.msg import Point, PoseStamped
from nav_msgs.msg import Path
from rclpy.qos import QoSProfile, ReliabilityPolicy
from visualization_msgs.msg import Marker, MarkerArray

from trident_common_ros import qos
from trident_msgs.msg import Obstacle, SteerPlan


def test_markers_follow_the_head_and_the_steer_plan(processes, make_node, executor, spin):
    proc = processes.start('trident_description', 'visualizer', '--ros-args', '-p',
                           'rate:=20.0', '-p', 'frame_prefix:=r1/')
    node = make_node('viz_probe')
    executor.add_node(node)
    arrays: list[MarkerArray] = []
    node.create_subscription(MarkerArray, '/trident/visualization', arrays.append,
                             QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    poses = node.create_publisher(Path, '/trident/head_pose_batch', qos.BATCH)
    plans = node.create_publisher(SteerPlan, '/trident/steer_plan', qos.EVENTS)
    assert spin(executor, lambda: poses.get_subscription_count() > 0
                and plans.get_subscription_count() > 0, 20.0), processes.output(proc)

    def shown() -> dict[tuple[str, int], Marker]:
        return {(m.ns, m.id): m for m in arrays[-1].markers if m.action == Marker.ADD} \
            if arrays else {}

    # Until a batch has come through both ways matched, the best-effort reader may drop it:
    # two poses off to the side, until the trail (two points or more) shows them.
    def warm() -> bool:
        side = [PoseStamped(), PoseStamped()]
        side[0].pose.position.x, side[1].pose.position.x = -1.0, -1.1
        poses.publish(Path(poses=side))
        return spin(executor, lambda: ('r1/trail', 0) in shown(), 0.2)
    assert spin(executor, warm, 20.0), processes.output(proc)
    batch = []
    for i in range(5):  # in two batches, as mocap_node sends them
        msg = PoseStamped()
        msg.pose.position.y = 0.02 * i
        batch.append(msg)
        if i in (2, 4):
            poses.publish(Path(poses=batch))
            batch = []
    plan = SteerPlan(active=True, target=Point(x=0.3, y=0.5), tolerance=0.02,
                     obstacles=[Obstacle(x_min=0.1, y_min=0.2, x_max=0.2, y_max=0.3)],
                     waypoints=[Point(x=0.0, y=0.2), Point(x=0.3, y=0.5)])
    plans.publish(plan)
    def trail() -> list[float]:  # the y of the trail's points after the warm-up's
        return [p.y for p in shown().get(('r1/trail', 0), Marker()).points if p.x > -0.5]

    assert spin(executor, lambda: ('r1/goal', 0) in shown() and len(trail()) == 5, 10.0)
    assert trail() == [0.0, 0.02, 0.04, 0.06, 0.08]
    markers = shown()
    assert markers[('r1/goal', 0)].pose.position.x == 0.3
    assert markers[('r1/obstacles', 0)].type == Marker.CUBE
    assert [p.y for p in markers[('r1/plan', 0)].points] == [0.08, 0.2, 0.5]
    assert markers[('r1/wall', 0)].header.frame_id == 'wall'
    plans.publish(SteerPlan(active=False))
    assert spin(executor, lambda: any(m.action == Marker.DELETE and m.ns == 'r1/goal'
                                      for a in arrays for m in a.markers), 10.0)
    assert ('r1/goal', 0) not in shown()
    assert processes.stop(proc) == 0
