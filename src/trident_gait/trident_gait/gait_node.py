"""ROS 2 gait node: pulse trains, the SetGait service and the Steer action over any backend.

Every callback returns at once: the subscriptions store what arrived (head poses go into a
stamped history) and run the pure-core ``Runner`` on it, and the service and the action are
coroutines that await futures the subscriptions complete. So any stock rclpy executor serves
the node, and Ctrl-C or SIGTERM ends it within a tick.

The node acts a few times a second, so it wakes on events, not on telemetry
(docs/contract.md#batches): the backend's latched state (on change, 2 Hz heartbeat), the
pulse statuses, head poses in batches (20 Hz, and only while a job runs: an idle node needs
none), requests, and a 5 Hz steady housekeeping timer for timeouts and grace periods.
"""
from __future__ import annotations

from collections.abc import Sequence
import dataclasses
import math
import time

from action_msgs.msg import GoalStatus
from geometry_msgs.msg import Point as PointMsg
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.action.server import ServerGoalHandle
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.clock import Clock, ClockType
from rclpy.executors import Executor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.task import Future

from trident_common import names
from trident_common.pulse import JOINT_LIMIT, PulseError, PulseLimits
from trident_common_ros import qos
from trident_common_ros.convert import pulse_to_msg, stamp_from_seconds
from trident_common_ros.shutdown import spin_node
from trident_gait.displacement import (
    Displacement,
    DisplacementModel,
    TableError,
    default_table_path,
    load_table,
)
from trident_gait.displacement_map import ContextMap, default_map_path, load_map
from trident_gait.planner import PlanError, PlannerConfig, Point, Rect
from trident_gait.progress import pulse_shape
from trident_gait.regimes import (
    MAX_PULSE_RATE,
    GaitError,
    GaitSettings,
    Regime,
    make_gait,
    parse_regime,
    pulse_duration,
)
from trident_gait.runner import GaitJob, Outcome, PulseEnd, Runner, SteerJob, Timing
from trident_gait.steering import STEER_REGIMES, Gaits, ShapedSession, SteerSession
from trident_msgs.action import Steer
from trident_msgs.msg import (
    BackendState,
    GaitPulse,
    GaitState,
    JumpMetrics,
    PulseStatus,
    SteerPlan,
)
from trident_msgs.srv import SetGait

OMEGA_MAX = PulseLimits().omega_max  # [rad/s], motor no-load speed at the supply voltage
PULSE_ENDS = {PulseStatus.DONE: PulseEnd.DONE, PulseStatus.ABORTED: PulseEnd.ABORTED,
              PulseStatus.REJECTED: PulseEnd.REJECTED}
MODEL_SOURCES = ('head_pose', 'jump_metrics')
PLANNERS = ('shaped', 'regimes')
# Parameters that change the pulses or the prior: the displacement model is re-seeded.
RESEED = {'omega_e', 'rest_time', 'pulse_rate', 'custom_gamma_max', 'custom_omega_c',
          'displacement_table', 'model_prior_weight', 'model_memory', 'model_prior_sigma',
          'displacement_map'}
SHUTDOWN_WAIT = 0.5  # [s] for running goals to report their end before the node goes
# [s] steady: the head poses are dropped this long after the last job ended and its last pulse
# was measured (an idle node needs none, and each batch costs a wake-up)
POSE_LINGER = 2.0
RESULT_LINGER = 0.1  # [s]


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
                                         'a pulse times out after factor * duration + margin '
                                         '(backend clock)')),
    'pulse_timeout_margin': (1.0, _float(0.0, 60.0, 'pulse timeout margin [s]')),
    'settle_time': (0.05, _float(0.0, 5.0, 'after DONE, head poses stamped this much later '
                                           "count as the pulse's end [s]")),
    'tolerance': (0.05, _float(0.001, 1.0, 'default steering goal tolerance [m]')),
    'max_pulses': (200, _int(1, 100000, 'default steering pulse budget')),
    'obstacle_margin': (0.02, _float(0.0, 0.5, 'head clearance from obstacles [m]')),
    'wall_x_min': (-1.0, _float(-100.0, 100.0, 'wall bounds, lateral min [m]')),
    'wall_x_max': (1.0, _float(-100.0, 100.0, 'wall bounds, lateral max [m]')),
    'wall_y_min': (-1.0, _float(-100.0, 100.0, 'wall bounds, bottom [m]')),
    'wall_y_max': (3.0, _float(-100.0, 100.0, 'wall bounds, top [m]')),
    'mocap_timeout': (0.5, _float(0.01, 60.0, 'a head pose older than this (stamp against the '
                                              'backend clock) is stale: steering waits [s]')),
    'mocap_grace': (5.0, _float(0.0, 600.0, 'no new head pose for this long, in the backend '
                                            'clock and in real time, aborts a steer goal [s]')),
    'backend_timeout': (1.5, _float(0.01, 60.0, 'no backend state for this long (it beats every '
                                                '0.5 s): the backend is silent and pulses '
                                                'wait [s]')),
    'backend_grace': (5.0, _float(0.0, 600.0, 'a silent backend this long aborts the job [s]')),
    'input_wait': (5.0, _float(0.0, 60.0, 'SetGait waits this long for a first backend state '
                                          '[s]')),
    'overshoot_sigmas': (2.0, _float(0.0, 10.0, 'no pulse may rise past goal y + tolerance at '
                                                'this many standard deviations')),
    'model_prior_sigma': (0.005, _float(0.0, 0.2, 'spread of one pulse [m] where the table '
                                                   'gives none')),
    'displacement_table': ('', ParameterDescriptor(
        description='displacement table YAML; empty = the shipped config/displacement_table')),
    'model_prior_weight': (3.0, _float(0.01, 1000.0, 'weight of the table prior [jumps]')),
    'model_memory': (20, _int(1, 100000, 'jumps the online mean remembers')),
    'planner': ('shaped', ParameterDescriptor(
        description='steering planner: "shaped" (pulses shaped from the displacement map) or '
                    '"regimes" (the three fixed regimes)')),
    'displacement_map': ('', ParameterDescriptor(
        description='displacement map YAML of the shaped planner; empty = the shipped '
                    'config/displacement_map')),
    'model_source': ('head_pose', ParameterDescriptor(
        description='model update from "head_pose" (pose delta per pulse) or "jump_metrics"')),
    'control_rate': (5.0, _float(1.0, 1000.0, 'housekeeping timer rate [Hz]: timeouts, grace '
                                               'periods, cancels (pulses go out on events)')),
    'state_rate': (2.0, _float(0.1, 100.0, 'gait_state publication rate when idle [Hz]')),
}


class GaitNode(Node):
    """Sends pulses one at a time, serves SetGait and Steer, publishes GaitState."""

    def __init__(self, **kwargs: object) -> None:
        super().__init__('gait_node', **kwargs)
        for name, (default, descriptor) in PARAMETERS.items():
            self.declare_parameter(name, default, descriptor)
        values = self._values()
        self.settings, self.planner_config, self.model, self.shaped_map = self._build(values)
        self.runner = Runner(self.model, self._timing(values),
                             learn_from_poses=values['model_source'] == 'head_pose')
        self.add_on_set_parameters_callback(self._on_set_parameters)

        self._pose: PoseStamped | None = None  # the newest-stamped head pose, for feedback
        self._backend: BackendState | None = None
        self._backend_received = -math.inf  # [s] steady time
        self._backend_stamp = -math.inf  # [s] newest stamp of the backend's clock seen
        self._backend_waiters: list[Future] = []
        self._goals: dict[SteerJob, ServerGoalHandle] = {}
        self._feedback_seen: dict[SteerJob, tuple[int, str]] = {}
        self._metrics: list[JumpMetrics] = []
        self._last_state = -math.inf
        self._last_pulse_msg: GaitPulse | None = None
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)

        self.pulse_pub = self.create_publisher(GaitPulse, names.GAIT_PULSE, qos.COMMAND)
        self.state_pub = self.create_publisher(GaitState, names.GAIT_STATE, qos.EVENTS)
        self.plan_pub = self.create_publisher(SteerPlan, names.STEER_PLAN, qos.EVENTS)
        self.create_subscription(PulseStatus, names.PULSE_STATUS, self._on_status, qos.COMMAND)
        # Every head pose is kept (by stamp), so a batch that arrives late still measures the
        # pulse it belongs to; taken only while a job needs them (_follow_poses).
        self._pose_sub = None
        self._idle_since = -math.inf  # [s] steady
        # Latched and on change: the newest state is all that matters.
        self.create_subscription(BackendState, names.BACKEND_STATE, self._on_backend,
                                 qos.LATCHED)
        self.create_subscription(JumpMetrics, names.JUMP_METRICS, self._on_metrics, qos.EVENTS)
        # The request coroutines await futures that the subscriptions complete: they must not
        # hold the default (mutually exclusive) group while they wait.
        requests = ReentrantCallbackGroup()
        self.create_service(SetGait, names.SET_GAIT, self._on_set_gait, callback_group=requests)
        # A steady timer keeps ticking when /clock stops, so a silent backend is still noticed;
        # everything else runs on the event that makes it due.
        self.timer = self.create_timer(1.0 / self._p('control_rate'), self._tick,
                                       clock=self._steady)
        self.steer_server = ActionServer(
            self, Steer, names.STEER, self._execute, callback_group=requests,
            goal_callback=lambda _goal: GoalResponse.ACCEPT,
            cancel_callback=self._on_cancel)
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

    @staticmethod
    def _timing(v: dict[str, object]) -> Timing:
        return Timing(timeout_factor=v['pulse_timeout_factor'],
                      timeout_margin=v['pulse_timeout_margin'], settle=v['settle_time'],
                      mocap_timeout=v['mocap_timeout'], mocap_grace=v['mocap_grace'],
                      backend_grace=v['backend_grace'])

    def _build(self, v: dict[str, object]) -> tuple[GaitSettings, PlannerConfig,
                                                     DisplacementModel, ContextMap]:
        """Build settings, planner config, the models (table, map); ValueError if inconsistent."""
        if v['planner'] not in PLANNERS:
            raise ValueError(f'planner {v["planner"]!r}: expected one of {", ".join(PLANNERS)}')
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
                               obstacle_margin=v['obstacle_margin'],
                               overshoot_sigmas=v['overshoot_sigmas'])
        table = load_table(v['displacement_table'] or default_table_path())
        gaits = {r: make_gait(r, settings) for r in STEER_REGIMES}
        model = DisplacementModel(table, gaits, v['model_prior_weight'], v['model_memory'],
                                  prior_sigma=v['model_prior_sigma'])
        shaped = ContextMap(load_map(v['displacement_map'] or default_map_path()),
                            v['model_prior_weight'], v['model_memory'])
        return settings, config, model, shaped

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        try:
            values = self._values(params)
            built = self._build(values)
            timing = self._timing(values)
        except (GaitError, PulseError, PlanError, TableError, ValueError) as err:
            return SetParametersResult(successful=False, reason=str(err))
        with self.runner.lock:
            self.settings, self.planner_config = built[:2]
            if {p.name for p in params} & RESEED:  # otherwise keep what was learnt
                self.model = self.runner.model = built[2]
                self.shaped_map = built[3]
            self.runner.timing = timing
            self.runner.learn_from_poses = values['model_source'] == 'head_pose'
        return SetParametersResult(successful=True)

    # ---- subscriptions: store only ------------------------------------------------------------
    def _on_status(self, msg: PulseStatus) -> None:
        self._saw_backend_stamp(_seconds(msg.header.stamp))
        end = PULSE_ENDS.get(msg.state)
        if end is not None:
            self.runner.on_pulse_end(msg.id, end, msg.reason, _seconds(msg.header.stamp))
            self._tick()  # the next pulse goes out now, not at the next housekeeping tick

    def _on_poses(self, batch: Path) -> None:
        if batch.header.frame_id and batch.header.frame_id != names.FRAME_WALL:
            self.get_logger().warning(
                f'head poses in frame {batch.header.frame_id!r} ignored: expected '
                f'{names.FRAME_WALL!r}', throttle_duration_sec=5.0)
            return
        now, steady = self._now(), self._steady.now().nanoseconds * 1e-9
        for msg in batch.poses:
            stamp = _seconds(msg.header.stamp)
            if not self.runner.add_pose(stamp, msg.pose.position.x, msg.pose.position.y,
                                        now, steady):
                self.get_logger().warning('non-finite head pose ignored',
                                          throttle_duration_sec=5.0)
                continue
            if self._pose is None or stamp >= _seconds(self._pose.header.stamp):
                self._pose = msg
        if batch.poses:
            self._saw_backend_stamp(_seconds(batch.poses[-1].header.stamp))
            self._tick()

    def _on_backend(self, msg: BackendState) -> None:
        self._backend = msg
        self._backend_received = self._steady.now().nanoseconds * 1e-9
        self._saw_backend_stamp(_seconds(msg.header.stamp))
        waiters, self._backend_waiters = self._backend_waiters, []
        for future in waiters:
            if not future.done():
                future.set_result(msg)
        self._tick()

    def _on_cancel(self, goal: ServerGoalHandle) -> CancelResponse:
        # the goal's own coroutine reports the end once the pulse in flight is done
        for job, handle in list(self._goals.items()):
            if handle is goal:
                job.request_stop(Outcome.CANCELED, 'canceled by the client')
        return CancelResponse.ACCEPT

    def _saw_backend_stamp(self, stamp: float) -> None:
        self._backend_stamp = max(self._backend_stamp, stamp)

    def _on_metrics(self, msg: JumpMetrics) -> None:
        self._metrics.append(msg)

    # ---- helpers ------------------------------------------------------------------------------
    def _now(self) -> float:
        """Return the backend's clock [s]: ROS time (/clock under use_sim_time), or later.

        A sim publishes /clock 10 times a second of wall time, so at real_time_factor 5 the
        node's clock can be 0.5 s behind the stamps the backend sends; a pulse sent on a DONE
        is never stamped before that DONE.
        """
        return max(self.get_clock().now().nanoseconds * 1e-9, self._backend_stamp)

    def position(self) -> Point | None:
        """Return the newest head position [m] in the wall frame, None when stale."""
        newest = self.runner.poses.newest
        if newest is None or self._now() - newest.t > self._p('mocap_timeout'):
            return None
        return newest.xy

    def _backend_problem(self) -> str | None:
        silent = self._steady.now().nanoseconds * 1e-9 - self._backend_received
        topic = self.resolve_topic_name(names.BACKEND_STATE)
        if self._backend is None:
            return f'no backend state on {topic} yet'
        if silent > self._p('backend_timeout'):
            return f'last backend state on {topic} {silent:.1f} s ago'
        if not self._backend.ready:
            return f'backend not ready: {self._backend.state}'
        return None

    def _motors_problem(self) -> str | None:
        state = self._backend
        if state is None:
            topic = self.resolve_topic_name(names.BACKEND_STATE)
            return f'motor state unknown: nothing received on {topic}'
        if state.estop:
            return f'emergency stop latched: call {self.resolve_service_name(names.ENABLE)}'
        if not state.enabled:
            return f'motors disabled: call {self.resolve_service_name(names.ENABLE)}'
        return None

    def _first_backend_state(self, timeout: float) -> Future:
        """Return a future done with the first backend state, or with None after ``timeout`` s."""
        future = Future()
        if self._backend is not None:
            future.set_result(self._backend)
            return future
        self._backend_waiters.append(future)

        def expire() -> None:
            timer.cancel()
            self.destroy_timer(timer)
            if not future.done():
                future.set_result(None)

        timer = self.create_timer(max(timeout, 1e-3), expire, clock=self._steady)
        return future

    # ---- the timer: all computing happens here ------------------------------------------------
    def _follow_poses(self, steady: float) -> None:
        """Take the head poses while a job runs or a pulse awaits its measurement."""
        r = self.runner
        if (r.job is not None and r.job.running) or r.in_flight is not None or r.unmeasured:
            self._idle_since = math.inf
            if self._pose_sub is None:
                self._pose_sub = self.create_subscription(
                    Path, names.HEAD_POSE_BATCH, self._on_poses, qos.BATCH_LISTENER)
        elif self._idle_since == math.inf:
            self._idle_since = steady
        elif self._pose_sub is not None and steady - self._idle_since > POSE_LINGER:
            self.destroy_subscription(self._pose_sub)
            self._pose_sub = None

    def _tick(self) -> None:
        now = self._now()
        steady = self._steady.now().nanoseconds * 1e-9
        self._follow_poses(steady)
        for job, handle in list(self._goals.items()):
            if handle.is_cancel_requested:
                job.request_stop(Outcome.CANCELED, 'canceled by the client')
        metrics, self._metrics = self._metrics, []
        for m in metrics:
            last = self.runner.last_flight
            if self._p('model_source') == 'jump_metrics' and m.valid and last is not None:
                self.runner.learn(last.regime, last.pulse,
                                  Displacement(m.lateral_displacement, m.net_rise), last.repeat)
        jumps = self.runner.jumps_total
        pulse = self.runner.poll(now, self._backend_problem(), steady)
        if pulse is not None:
            msg = pulse_to_msg(pulse)
            msg.header.stamp = stamp_from_seconds(now)
            self.pulse_pub.publish(msg)
            self._last_pulse_msg = msg
        for job, handle in list(self._goals.items()):
            self._maybe_feedback(job, handle)
        if pulse is not None or jumps != self.runner.jumps_total or \
                steady - self._last_state > 1.0 / self._p('state_rate'):
            self._publish_state(steady)

    def _maybe_feedback(self, job: SteerJob, handle: ServerGoalHandle) -> None:
        # what is awaited, not how long: a growing age is no news (the client times the wait)
        seen = (len(job.jumps) + job.pulses_sent, job.waiting.split(':')[0])
        if self._feedback_seen.get(job) != seen and job.running:
            if self._feedback_seen.get(job, (None,))[0] != seen[0]:
                self._publish_plan(job, handle.request)  # a pulse went out: a new plan
            self._feedback_seen[job] = seen
            handle.publish_feedback(self._feedback(job))

    def _publish_plan(self, job: SteerJob | None, goal: Steer.Goal) -> None:
        """Publish the goal being followed and its plan; inactive once ``job`` is None."""
        msg = SteerPlan(active=job is not None)
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = names.FRAME_WALL
        if job is not None and job.session is not None:
            msg.target = PointMsg(x=goal.target.x, y=goal.target.y, z=0.0)
            msg.tolerance = job.session.config.tolerance
            msg.obstacles = list(goal.obstacles)
            plan = job.session.plan
            for seg in plan.segments if plan is not None else ():
                msg.waypoints.append(PointMsg(x=seg.end[0], y=seg.end[1], z=0.0))
                msg.segments.append(seg.label)
        self.plan_pub.publish(msg)

    def _publish_state(self, steady: float) -> None:
        self._last_state = steady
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
        if self._last_pulse_msg is not None:
            msg.last_pulse = self._last_pulse_msg
        self.state_pub.publish(msg)

    # ---- SetGait ------------------------------------------------------------------------------
    async def _on_set_gait(self, request: SetGait.Request,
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
        await self._first_backend_state(self._p('input_wait'))  # a node that just started
        problem = self._motors_problem()
        if problem is not None:
            response.accepted, response.message = False, problem
            return response
        self.runner.start(GaitJob(spec, request.pulses), f'preempted by SetGait {regime.label}')
        self._tick()
        response.accepted = True
        count = f'{request.pulses} pulses' if request.pulses else 'until stopped'
        response.message = f'{spec.describe()}, {count}'
        response.effective_pulse = pulse_to_msg(spec.pulse(0, self.runner.next_id))
        self.get_logger().info(f'SetGait: {response.message}')
        return response

    # ---- Steer --------------------------------------------------------------------------------
    def _steer_job(self, goal: Steer.Goal) -> SteerJob:
        """Make a job for a goal; PlanError names a goal that is malformed whatever the head."""
        cfg = self.planner_config
        if goal.tolerance != 0.0:
            if not (math.isfinite(goal.tolerance) and goal.tolerance > 0.0):
                raise PlanError(f'tolerance {goal.tolerance} m must be a positive number')
            cfg = dataclasses.replace(cfg, tolerance=goal.tolerance)
        target = (goal.target.x, goal.target.y)
        if not all(math.isfinite(v) for v in target):
            raise PlanError(f'goal {target} is not finite')
        obstacles = [Rect(o.x_min, o.y_min, o.x_max, o.y_max) for o in goal.obstacles]
        gaits = Gaits({r: make_gait(r, self.settings) for r in STEER_REGIMES})
        budget = goal.max_pulses or cfg.max_pulses
        shaped = self._p('planner') == 'shaped'

        def make_session(start: Point) -> SteerSession | ShapedSession:
            if shaped:
                # what the body did last carries over (its swing, its lean on the wall), from
                # the last pulse of any job
                last = self.runner.last_flight
                last_sign = math.copysign(1.0, last.pulse.omega_c) \
                    if last is not None and last.pulse.omega_c != 0.0 else None
                session = ShapedSession(target, start, self.shaped_map, obstacles, cfg, budget,
                                        self.settings, last_sign=last_sign)
            else:
                session = SteerSession(target, start, gaits, self.model, obstacles, cfg, budget)
            self.get_logger().info(f'steering from ({start[0]:.3f}, {start[1]:.3f}) to '
                                   f'({target[0]:.3f}, {target[1]:.3f}) m: '
                                   f'{session.plan.describe()}')
            return session

        return SteerJob(make_session, check=self._motors_problem)

    def _feedback(self, job: SteerJob) -> Steer.Feedback:
        fb = Steer.Feedback()
        newest = self.runner.poses.newest
        if self._pose is not None:
            fb.head_pose = self._pose
        fb.distance_remaining = job.distance(newest.xy) if newest is not None else math.nan
        fb.pulses_sent = job.pulses_sent
        fb.regime = int(job.regime)
        fb.segment = job.segment
        last = job.jumps[-1].displacement if job.jumps else None
        fb.last_rise = last.dy if last is not None else math.nan
        fb.status = job.waiting
        fb.pulses_measured = len(job.jumps)
        plan = job.session.plan if job.session is not None else None
        fb.pulses_left = max(plan.pulses - 1, 0) if plan is not None else 0
        fb.last_dx = last.dx if last is not None else math.nan
        fb.last_dy = fb.last_rise
        fb.last_shape = pulse_shape(job.jumps[-1].pulse) if job.jumps else ''
        flight = self.runner.last_flight
        period = pulse_duration(flight.pulse) if flight is not None else math.nan
        fb.eta = (fb.pulses_left + (job.pulses_sent - len(job.jumps))) * period
        shapes = getattr(job.session, 'shapes', {})  # a shaped session's planned steps
        planned = shapes.get(job.jumps[-1].pulse.id) if job.jumps else None
        fb.planned_dx, fb.planned_dy = planned.step if planned is not None else (math.nan,
                                                                               math.nan)
        return fb

    async def _execute(self, goal_handle: ServerGoalHandle) -> Steer.Result:
        started = self._steady.now().nanoseconds * 1e-9
        goal = goal_handle.request
        try:
            job = self._steer_job(goal)
        except (PlanError, GaitError, PulseError) as err:
            self.get_logger().warning(f'steer goal aborted: {err}')
            goal_handle.abort()
            return self._result(goal, None, started, str(err))
        ended = Future()
        job.add_done_callback(lambda _job: ended.done() or ended.set_result(True))
        self._goals[job] = goal_handle
        self.runner.start(job, 'preempted by a newer steer goal')
        self._tick()
        try:
            await ended
        finally:
            self._goals.pop(job, None)
            self._feedback_seen.pop(job, None)
        goal_handle.publish_feedback(self._feedback(job))
        self._publish_plan(None, goal)
        result = self._result(goal, job, started, job.message)
        if job.outcome is Outcome.REACHED:
            goal_handle.succeed()
        elif job.outcome is Outcome.CANCELED and goal_handle.status == GoalStatus.STATUS_CANCELING:
            goal_handle.canceled()
        else:
            goal_handle.abort()
        self.get_logger().info(f'steer goal {job.outcome.value}: {job.message}')
        return result

    def _result(self, goal: Steer.Goal, job: SteerJob | None, started: float,
                message: str) -> Steer.Result:
        """Report where the head really is (NaN when it was never seen), whatever the outcome."""
        result = Steer.Result(message=message)
        newest = self.runner.poses.newest
        if newest is not None:
            result.final_position = PointMsg(x=newest.x, y=newest.y, z=0.0)
            result.error = math.dist(newest.xy, (goal.target.x, goal.target.y))
        else:
            result.final_position = PointMsg(x=math.nan, y=math.nan, z=math.nan)
            result.error = math.nan
        result.reached = job is not None and job.outcome is Outcome.REACHED
        result.pulses = job.pulses_sent if job is not None else 0
        result.elapsed = self._steady.now().nanoseconds * 1e-9 - started
        return result

    def shut_down(self, executor: Executor) -> None:
        """End the running job with no further pulse and let its goal report that it ended."""
        self.runner.abandon(Outcome.CANCELED, 'canceled: the gait node is shutting down')
        deadline = time.monotonic() + SHUTDOWN_WAIT
        while self._goals and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        # The action server answers result requests from tasks that run after the execute
        # coroutine has returned, and a client's request may still be on its way: linger a
        # moment to deliver the goals' ends.
        linger = time.monotonic() + RESULT_LINGER
        while time.monotonic() < linger:
            executor.spin_once(timeout_sec=0.02)


def _seconds(stamp: object) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def main(args: list[str] | None = None) -> int:
    """Run the gait node until Ctrl-C or SIGTERM (a running goal is ended first)."""
    return spin_node(GaitNode, args, before_destroy=GaitNode.shut_down)


if __name__ == '__main__':
    main()
