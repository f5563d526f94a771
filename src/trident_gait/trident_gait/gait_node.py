"""ROS 2 gait node: pulse trains, the SetGait service and the Steer action over any backend."""
from __future__ import annotations

from collections.abc import Sequence
import copy
import dataclasses
import math
import time

from action_msgs.msg import GoalStatus
from geometry_msgs.msg import Point as PointMsg
from geometry_msgs.msg import PoseStamped
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
import rclpy
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.action.server import ServerGoalHandle
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions

from trident_common import names, qos
from trident_common.convert import pulse_to_msg
from trident_common.pulse import JOINT_LIMIT, PulseError, PulseLimits
from trident_gait.displacement import (
    Displacement,
    DisplacementModel,
    TableError,
    default_table_path,
    load_table,
)
from trident_gait.executor import InlineGroupExecutor
from trident_gait.planner import PlanError, PlannerConfig, Point, Rect
from trident_gait.regimes import (
    MAX_PULSE_RATE,
    GaitError,
    GaitSettings,
    Regime,
    make_gait,
    parse_regime,
)
from trident_gait.runner import GaitJob, Job, Outcome, PulseEnd, Runner, SteerJob
from trident_gait.steering import STEER_REGIMES, Gaits, SteerSession
from trident_msgs.action import Steer
from trident_msgs.msg import GaitPulse, GaitState, JumpMetrics, MotorState, PulseStatus
from trident_msgs.srv import SetGait

OMEGA_MAX = PulseLimits().omega_max  # [rad/s], motor no-load speed at the supply voltage
PULSE_ENDS = {PulseStatus.DONE: PulseEnd.DONE, PulseStatus.ABORTED: PulseEnd.ABORTED,
              PulseStatus.REJECTED: PulseEnd.REJECTED}
MODEL_SOURCES = ('head_pose', 'jump_metrics')
# Parameters that change the pulses or the prior: the displacement model is re-seeded.
RESEED = {'omega_e', 'rest_time', 'pulse_rate', 'custom_gamma_max', 'custom_omega_c',
          'displacement_table', 'model_prior_weight', 'model_memory'}


def _float(lo: float, hi: float, text: str) -> ParameterDescriptor:
    return ParameterDescriptor(description=text, floating_point_range=[
        FloatingPointRange(from_value=lo, to_value=hi)])


def _int(lo: int, hi: int, text: str) -> ParameterDescriptor:
    return ParameterDescriptor(description=text, integer_range=[
        IntegerRange(from_value=lo, to_value=hi, step=1)])


# name: (default, descriptor); defaults also in config/gait.yaml
PARAMETERS: dict[str, tuple[object, ParameterDescriptor]] = {
    'omega_e': (math.radians(900.0), _float(0.1, OMEGA_MAX, 'extension rate [rad/s]')),
    'rest_time': (0.0, _float(0.0, 60.0, 'minimum rest after extension [s]')),
    'pulse_rate': (1.3, _float(0.01, MAX_PULSE_RATE, 'pulse rate [Hz]; rest is stretched to it')),
    'custom_gamma_max': (math.radians(60.0), _float(0.01, JOINT_LIMIT,
                                                     'CUSTOM regime amplitude [rad]')),
    'custom_omega_c': (math.radians(1500.0), _float(-OMEGA_MAX, OMEGA_MAX,
                                                     'CUSTOM signed compression rate [rad/s]')),
    'pulse_timeout_factor': (3.0, _float(1.0, 100.0,
                                         'a pulse times out after factor * duration + margin')),
    'pulse_timeout_margin': (1.0, _float(0.0, 60.0, 'pulse timeout margin [s]')),
    'tolerance': (0.05, _float(0.001, 1.0, 'default steering goal tolerance [m]')),
    'max_pulses': (200, _int(1, 100000, 'default steering pulse budget')),
    'obstacle_margin': (0.02, _float(0.0, 0.5, 'head clearance from obstacles [m]')),
    'wall_x_min': (-1.0, _float(-100.0, 100.0, 'wall bounds, lateral min [m]')),
    'wall_x_max': (1.0, _float(-100.0, 100.0, 'wall bounds, lateral max [m]')),
    'wall_y_min': (-1.0, _float(-100.0, 100.0, 'wall bounds, bottom [m]')),
    'wall_y_max': (3.0, _float(-100.0, 100.0, 'wall bounds, top [m]')),
    'mocap_timeout': (0.5, _float(0.01, 60.0, 'head pose older than this is stale [s]')),
    'input_wait': (5.0, _float(0.0, 60.0, 'a request waits this long for a first motor state '
                                           'and head pose [s]')),
    'displacement_table': ('', ParameterDescriptor(
        description='displacement table YAML; empty = the shipped config/displacement_table')),
    'model_prior_weight': (3.0, _float(0.01, 1000.0, 'weight of the table prior [jumps]')),
    'model_memory': (20, _int(1, 100000, 'jumps the online mean remembers')),
    'model_source': ('head_pose', ParameterDescriptor(
        description='model update from "head_pose" (pose delta per pulse) or "jump_metrics"')),
    'control_rate': (200.0, _float(1.0, 1000.0, 'pulse scheduling timer rate [Hz]')),
    'state_rate': (2.0, _float(0.1, 100.0, 'gait_state publication rate when idle [Hz]')),
}


class GaitNode(Node):
    """Sends pulses one at a time, serves SetGait and Steer, publishes GaitState."""

    def __init__(self, **kwargs: object) -> None:
        super().__init__('gait_node', **kwargs)
        for name, (default, descriptor) in PARAMETERS.items():
            self.declare_parameter(name, default, descriptor)
        self.settings, self.planner_config, self.model = self._build(self._values())
        self.runner = Runner(self.model, self._p('pulse_timeout_factor'),
                             self._p('pulse_timeout_margin'))
        self.add_on_set_parameters_callback(self._on_set_parameters)

        self._pose: PoseStamped | None = None
        self._pose_time = -math.inf  # monotonic receipt time of the last head pose
        self._motor: MotorState | None = None
        # terminal pulse statuses: (id, end, reason, status stamp [ns], monotonic receipt [s])
        self._ends: list[tuple[int, PulseEnd, str, int, float]] = []
        self._metrics: list[JumpMetrics] = []
        self._last_rise = math.nan
        self._last_state = 0.0

        self.io = io = MutuallyExclusiveCallbackGroup()  # inputs + timer: run inline
        # Only the newest head pose and motor state matter: depth 1 (otherwise as TELEMETRY) so a
        # busy node skips a backlog of 100-1000 Hz samples instead of working through it late.
        latest = copy.copy(qos.TELEMETRY)
        latest.depth = 1
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.pulse_pub = self.create_publisher(GaitPulse, names.GAIT_PULSE, qos.COMMAND)
        self.state_pub = self.create_publisher(GaitState, names.GAIT_STATE, qos.EVENTS)
        self.create_subscription(PulseStatus, names.PULSE_STATUS, self._on_status, qos.COMMAND,
                                 callback_group=io)
        self.create_subscription(PoseStamped, names.HEAD_POSE, self._on_pose, latest,
                                 callback_group=io)
        self.create_subscription(MotorState, names.MOTOR_STATE, self._on_motor, latest,
                                 callback_group=io)
        self.create_subscription(JumpMetrics, names.JUMP_METRICS, self._on_metrics, qos.EVENTS,
                                 callback_group=io)
        # Requests may wait for first inputs, so they must not share the subscriptions' group.
        self.create_service(SetGait, names.SET_GAIT, self._on_set_gait,
                            callback_group=MutuallyExclusiveCallbackGroup())
        self.timer = self.create_timer(1.0 / self._p('control_rate'), self._tick,
                                       callback_group=io, clock=steady)
        self.steer_server = ActionServer(
            self, Steer, names.STEER, self._execute, callback_group=ReentrantCallbackGroup(),
            goal_callback=lambda _goal: GoalResponse.ACCEPT,
            cancel_callback=lambda _goal: CancelResponse.ACCEPT)
        table = self.model.table
        self.get_logger().info(
            f'gait node ready; displacement table: {table.meta.get("source", "?")}'
            + (' (PROVISIONAL numbers)' if table.provisional else ''))

    # ---- parameters -------------------------------------------------------------------------
    def _p(self, name: str) -> object:
        return self.get_parameter(name).value

    def _values(self, changes: Sequence[Parameter] = ()) -> dict[str, object]:
        values = {name: self._p(name) for name in PARAMETERS}
        values.update({p.name: p.value for p in changes})
        return values

    def _build(self, v: dict[str, object]) -> tuple[GaitSettings, PlannerConfig,
                                                     DisplacementModel]:
        """Build settings, planner config and a table-seeded model; ValueError if inconsistent."""
        if v['model_source'] not in MODEL_SOURCES:
            raise ValueError(f'model_source {v["model_source"]!r}: expected one of '
                             f'{", ".join(MODEL_SOURCES)}')
        settings = GaitSettings(omega_e=v['omega_e'], rest_time=v['rest_time'],
                                pulse_rate=v['pulse_rate'],
                                custom_gamma_max=v['custom_gamma_max'],
                                custom_omega_c=v['custom_omega_c'])
        if settings.custom_omega_c == 0.0:
            raise ValueError('custom_omega_c must be non-zero: its sign sets the direction')
        wall = Rect(v['wall_x_min'], v['wall_y_min'], v['wall_x_max'], v['wall_y_max'])
        config = PlannerConfig(wall=wall, tolerance=v['tolerance'], max_pulses=v['max_pulses'],
                               obstacle_margin=v['obstacle_margin'])
        table = load_table(v['displacement_table'] or default_table_path())
        gaits = {r: make_gait(r, settings) for r in STEER_REGIMES}
        model = DisplacementModel(table, gaits, v['model_prior_weight'], v['model_memory'])
        return settings, config, model

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        try:
            built = self._build(self._values(params))
        except (GaitError, PulseError, PlanError, TableError, ValueError) as err:
            return SetParametersResult(successful=False, reason=str(err))
        values = self._values(params)
        with self.runner.lock:
            self.settings, self.planner_config = built[:2]
            if {p.name for p in params} & RESEED:  # otherwise keep what was learnt
                self.model = self.runner.model = built[2]
            self.runner.timeout_factor = values['pulse_timeout_factor']
            self.runner.timeout_margin = values['pulse_timeout_margin']
        return SetParametersResult(successful=True)

    # ---- subscriptions: store only ------------------------------------------------------------
    def _on_status(self, msg: PulseStatus) -> None:
        end = PULSE_ENDS.get(msg.state)
        if end is not None:
            stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            self._ends.append((msg.id, end, msg.reason, stamp, time.monotonic()))

    def _on_pose(self, msg: PoseStamped) -> None:
        if msg.header.frame_id != names.FRAME_WALL:
            self.get_logger().warning(
                f'head pose in frame {msg.header.frame_id!r} ignored: expected '
                f'{names.FRAME_WALL!r}', throttle_duration_sec=5.0)
            return
        if not (math.isfinite(msg.pose.position.x) and math.isfinite(msg.pose.position.y)):
            self.get_logger().warning('non-finite head pose ignored', throttle_duration_sec=5.0)
            return
        self._pose, self._pose_time = msg, time.monotonic()

    def _on_motor(self, msg: MotorState) -> None:
        self._motor = msg

    def _on_metrics(self, msg: JumpMetrics) -> None:
        self._metrics.append(msg)

    # ---- helpers ------------------------------------------------------------------------------
    def position(self) -> Point | None:
        """Return the latest head position [m] in the wall frame, None when stale."""
        pose = self._pose
        if pose is None or time.monotonic() - self._pose_time > self._p('mocap_timeout'):
            return None
        return pose.pose.position.x, pose.pose.position.y

    def _wait_inputs(self, pose: bool) -> None:
        """Give a node that just started up to ``input_wait`` s to hear the backend and mocap."""
        end = time.monotonic() + self._p('input_wait')
        while time.monotonic() < end and (self._motor is None or
                                          (pose and self.position() is None)):
            time.sleep(0.01)

    def _motors_problem(self) -> str | None:
        motor = self._motor
        if motor is None:
            return ('motor state unknown: nothing received on '
                    f'{self.resolve_topic_name(names.MOTOR_STATE)}')
        if motor.estop:
            return f'emergency stop latched: call {self.resolve_service_name(names.ENABLE)}'
        if not motor.enabled:
            return f'motors disabled: call {self.resolve_service_name(names.ENABLE)}'
        return None

    # ---- the timer: all computing happens here ------------------------------------------------
    def _pose_behind(self, stamp: int, received: float) -> bool:
        """Return True while flowing head poses are older than a status stamped ``stamp``.

        Mocap lags the backend's status (processing, a sim faster than real time); the jump's
        displacement and the next decision need the pose from after the pulse.
        """
        pose = self._pose
        if pose is None or self.position() is None or \
                time.monotonic() - received > self._p('mocap_timeout'):
            return False
        return pose.header.stamp.sec * 1_000_000_000 + pose.header.stamp.nanosec < stamp

    def _tick(self) -> None:
        ends = []
        while self._ends and not self._pose_behind(*self._ends[0][3:]):
            ends.append(self._ends.pop(0))
        metrics, self._metrics = self._metrics, []
        position = self.position()
        source = self._p('model_source')
        for pulse_id, end, reason, _, _ in ends:
            jump = self.runner.on_pulse_end(pulse_id, end, reason, position)
            if jump is not None and jump.displacement is not None:
                self._last_rise = jump.displacement.dy
                if source == 'head_pose':
                    self.runner.learn(jump.regime, jump.pulse, jump.displacement, jump.repeat)
        for m in metrics:
            self._last_rise = m.net_rise
            last = self.runner.last_flight
            if source == 'jump_metrics' and m.valid and last is not None:
                self.runner.learn(last.regime, last.pulse,
                                  Displacement(m.lateral_displacement, m.net_rise), last.repeat)
        if self._ends and self.runner.busy:
            return  # the pulse in flight is done but the head pose has not caught up yet
        pulse = self.runner.poll(time.monotonic(), position)
        if pulse is not None:
            msg = pulse_to_msg(pulse)
            msg.header.stamp = self.get_clock().now().to_msg()
            self.pulse_pub.publish(msg)
        if pulse is not None or ends or time.monotonic() - self._last_state > \
                1.0 / self._p('state_rate'):
            self._publish_state()

    def _publish_state(self) -> None:
        self._last_state = time.monotonic()
        job = self.runner.job
        msg = GaitState()
        msg.header.stamp = self.get_clock().now().to_msg()
        if job is not None and job.running:
            msg.regime = int(job.regime)
            msg.mode = job.mode
            msg.pulses_sent = job.pulses_sent
            msg.pulses_remaining = job.pulses_remaining
            msg.segment = job.segment
        else:
            msg.mode = 'idle'
            msg.pulses_sent = job.pulses_sent if job is not None else 0
        if self.runner.last_pulse is not None:
            msg.last_pulse = pulse_to_msg(self.runner.last_pulse)
        self.state_pub.publish(msg)

    # ---- SetGait ------------------------------------------------------------------------------
    def _on_set_gait(self, request: SetGait.Request,
                     response: SetGait.Response) -> SetGait.Response:
        try:
            regime = parse_regime(request.regime)
            if regime is Regime.STOP:
                busy = self.runner.job is not None and self.runner.job.running
                self.runner.stop(Outcome.STOPPED, 'stopped by SetGait STOP')
                response.accepted = True
                response.message = 'stopping after the current pulse' if busy else \
                    'idle: nothing to stop'
                return response
            spec = make_gait(regime, self.settings, gamma_max=request.gamma_max,
                             omega_c=request.omega_c, omega_e=request.omega_e,
                             rest_time=request.rest_time)
        except (GaitError, PulseError) as err:
            response.accepted = False
            response.message = str(err)
            self.get_logger().warning(f'SetGait rejected: {err}')
            return response
        self._wait_inputs(pose=False)
        problem = self._motors_problem()
        if problem is not None:
            response.accepted, response.message = False, problem
            return response
        self.runner.start(GaitJob(spec, request.pulses), f'preempted by SetGait {regime.label}')
        response.accepted = True
        count = f'{request.pulses} pulses' if request.pulses else 'until stopped'
        response.message = f'{spec.describe()}, {count}'
        response.effective_pulse = pulse_to_msg(spec.pulse(0, self.runner.next_id))
        self.get_logger().info(f'SetGait: {response.message}')
        return response

    # ---- Steer --------------------------------------------------------------------------------
    def _start_steer(self, goal: Steer.Goal) -> SteerJob:
        """Validate a goal and make it the current job; PlanError names why it cannot run."""
        self._wait_inputs(pose=True)
        problem = self._motors_problem()
        if problem is not None:
            raise PlanError(problem)
        position = self.position()
        if position is None:
            age = time.monotonic() - self._pose_time
            raise PlanError(f'mocap stale: no head pose on '
                            f'{self.resolve_topic_name(names.HEAD_POSE)} for '
                            + (f'{age:.2f} s' if math.isfinite(age) else 'ever')
                            + f' (limit {self._p("mocap_timeout"):.2f} s)')
        cfg = self.planner_config
        if goal.tolerance != 0.0:
            if not (math.isfinite(goal.tolerance) and goal.tolerance > 0.0):
                raise PlanError(f'tolerance {goal.tolerance} m must be a positive number')
            cfg = dataclasses.replace(cfg, tolerance=goal.tolerance)
        obstacles = [Rect(o.x_min, o.y_min, o.x_max, o.y_max) for o in goal.obstacles]
        with self.runner.lock:
            gaits = Gaits({r: make_gait(r, self.settings) for r in STEER_REGIMES})
            session = SteerSession((goal.target.x, goal.target.y), position, gaits, self.model,
                                   obstacles, cfg, goal.max_pulses or cfg.max_pulses)
            job = SteerJob(session)
            self.runner.start(job, 'preempted by a newer steer goal')
        self.get_logger().info(f'steering to ({goal.target.x:.3f}, {goal.target.y:.3f}) m: '
                               f'{session.plan.describe()}')
        return job

    def _feedback(self, job: SteerJob) -> Steer.Feedback:
        fb = Steer.Feedback()
        if self._pose is not None:
            fb.head_pose = self._pose
            p = self._pose.pose.position
            fb.distance_remaining = job.session.distance((p.x, p.y))
        else:
            fb.distance_remaining = math.nan
        fb.pulses_sent = job.pulses_sent
        fb.regime = int(job.regime)
        fb.segment = job.segment
        fb.last_rise = float(self._last_rise)
        return fb

    def _execute(self, goal_handle: ServerGoalHandle) -> Steer.Result:
        started = time.monotonic()
        result = Steer.Result()
        try:
            job = self._start_steer(goal_handle.request)
        except (PlanError, GaitError, PulseError) as err:
            result.message = str(err)
            self.get_logger().warning(f'steer goal aborted: {err}')
            goal_handle.abort()
            return result
        seen = -1
        while not job.done.wait(0.02):
            if goal_handle.is_cancel_requested:
                with self.runner.lock:  # this goal's job only: it may have been preempted
                    job.request_stop(Outcome.CANCELED, 'canceled by the client')
            if len(job.jumps) != seen:
                seen = len(job.jumps)
                goal_handle.publish_feedback(self._feedback(job))
        goal_handle.publish_feedback(self._feedback(job))
        if self._pose is not None:
            p = self._pose.pose.position
            result.final_position = PointMsg(x=p.x, y=p.y, z=0.0)
            result.error = job.session.distance((p.x, p.y))
        else:
            result.error = math.nan
        result.reached = job.outcome is Outcome.REACHED
        result.pulses = job.pulses_sent
        result.elapsed = time.monotonic() - started
        result.message = job.message
        self._finish_goal(goal_handle, job)
        self.get_logger().info(f'steer goal {job.outcome.value}: {job.message}')
        return result

    @staticmethod
    def _finish_goal(goal_handle: ServerGoalHandle, job: Job) -> None:
        if job.outcome is Outcome.REACHED:
            goal_handle.succeed()
        elif job.outcome is Outcome.CANCELED and goal_handle.status == GoalStatus.STATUS_CANCELING:
            goal_handle.canceled()
        else:
            goal_handle.abort()


def main(args: list[str] | None = None) -> None:
    """Run the gait node; steering goals get worker threads so they do not block the inputs."""
    # Ctrl-C raises KeyboardInterrupt in the spinning thread; rclpy's own handler would shut
    # the context down under the worker threads (RCLError from the wait set).
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node = GaitNode()
    executor = InlineGroupExecutor(node.io)
    try:
        rclpy.spin(node, executor=executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
