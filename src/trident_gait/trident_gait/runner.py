"""Pulse life cycle and gait/steer jobs, independent of ROS (pure core).

The node feeds the runner what it heard (pulse status and head poses, with their stamps) and the
backend's clock, and publishes the pulse the runner returns. One pulse is in flight at a time:
the next goes out only after the backend reports the last one DONE, and one never reported done
times out.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
import enum
import math
import threading

from trident_common import names
from trident_common.pulse import Pulse
from trident_gait.displacement import Displacement, DisplacementModel, pulse_key
from trident_gait.planner import PlanError, Point
from trident_gait.poses import PoseHistory, StampedPoint
from trident_gait.regimes import GaitSpec, Regime, pulse_duration
from trident_gait.steering import ShapedSession, SteerSession

CLOCK_MISMATCH = 3600.0  # [s] a pose this far from now is stamped in another clock


class Outcome(enum.Enum):
    """How a job ended."""

    RUNNING = 'running'
    REACHED = 'reached'  # steer goal reached / requested pulse count done
    STOPPED = 'stopped'  # STOP request
    CANCELED = 'canceled'
    PREEMPTED = 'preempted'
    FAILED = 'failed'


class PulseEnd(enum.Enum):
    """Terminal pulse states reported by a backend (PulseStatus DONE/ABORTED/REJECTED)."""

    DONE = 'done'
    ABORTED = 'aborted'
    REJECTED = 'rejected'


@dataclass(frozen=True)
class Jump:
    """A completed pulse with the head displacement measured over it."""

    pulse: Pulse
    regime: Regime
    displacement: Displacement | None  # None without head poses
    repeat: bool = True  # the previous pulse ran the same regime


class Job:
    """A run of pulses; subclasses choose the next pulse."""

    mode = 'idle'
    needs_pose = False  # the next pulse depends on where the head is

    def __init__(self) -> None:
        self.outcome = Outcome.RUNNING
        self.message = ''
        self.regime = Regime.STOP
        self.pulses_sent = 0
        self.jumps: list[Jump] = []
        self.done = threading.Event()
        self.waiting = ''  # why no pulse is going out now, for feedback ('' = not waiting)
        self.wait_since: float | None = None  # [s] backend clock
        self.wait_since_steady: float | None = None  # [s] monotonic, the same moment
        self._stop: tuple[Outcome, str] | None = None
        self._on_done: list[Callable[[Job], None]] = []

    def add_done_callback(self, callback: Callable[[Job], None]) -> None:
        """Call ``callback(job)`` when the job ends (at once if it has)."""
        if self.running:
            self._on_done.append(callback)
        else:
            callback(self)

    @property
    def running(self) -> bool:
        """Return True until the job has ended."""
        return self.outcome is Outcome.RUNNING

    @property
    def pulses_remaining(self) -> int:
        """Return the pulses still planned (0 = open-ended)."""
        return 0

    @property
    def segment(self) -> str:
        """Return the current plan segment label."""
        return ''

    def request_stop(self, outcome: Outcome, message: str) -> None:
        """Stop after the pulse in flight (none is sent after it)."""
        if self.running and self._stop is None:
            self._stop = (outcome, message)

    def finish(self, outcome: Outcome, message: str) -> None:
        """End the job now."""
        if self.running:
            self.outcome, self.message = outcome, message
            self.regime = Regime.STOP
            self.waiting = ''
            self.done.set()
            callbacks, self._on_done = self._on_done, []
            for callback in callbacks:
                callback(self)

    def next_pulse(self, position: Point | None, pulse_id: int) -> tuple[Pulse, Regime] | None:
        """Return the next pulse, or finish the job and return None."""
        if self._stop is not None:
            self.finish(*self._stop)
            return None
        chosen = self._choose(position, pulse_id)
        if chosen is not None:
            self.pulses_sent += 1
            self.regime = chosen[1]
        return chosen

    def _choose(self, position: Point | None, pulse_id: int) -> tuple[Pulse, Regime] | None:
        raise NotImplementedError

    def observe(self, jump: Jump) -> None:
        """Learn from a measured jump of this job's pulse (a shaped session adapts its map)."""


class GaitJob(Job):
    """Feed-forward gait: ``count`` pulses of one regime (0 = until stopped)."""

    mode = 'gait'

    def __init__(self, spec: GaitSpec, count: int = 0) -> None:
        super().__init__()
        self.spec = spec
        self.count = count

    @property
    def pulses_remaining(self) -> int:
        """Return the pulses still to send (0 = open-ended)."""
        return max(self.count - self.pulses_sent, 0) if self.count else 0

    @property
    def segment(self) -> str:
        """Return e.g. ``'vertical x10'``."""
        return f'{self.spec.regime.label} x{self.count}' if self.count else \
            f'{self.spec.regime.label} (until stopped)'

    def _choose(self, position: Point | None, pulse_id: int) -> tuple[Pulse, Regime] | None:
        if self.count and self.pulses_sent >= self.count:
            self.finish(Outcome.REACHED, f'{self.count} pulses done')
            return None
        return self.spec.pulse(self.pulses_sent, pulse_id), self.spec.regime


class SteerJob(Job):
    """Closed-loop steering towards a goal, replanning from the head position every jump.

    The session (and its first plan) is made from the first head pose that is ready, so a goal
    sent while mocap is still catching up waits instead of being refused.
    """

    mode = 'steer'
    needs_pose = True

    def __init__(self, make_session: Callable[[Point], SteerSession | ShapedSession],
                 check: Callable[[], str | None] = lambda: None) -> None:
        """Make a job that plans once the head is seen.

        :param make_session: plan from the start position; raises PlanError if infeasible
        :param check: called before the first pulse; a returned reason fails the job
        """
        super().__init__()
        self.make_session = make_session
        self.check = check
        self.session: SteerSession | ShapedSession | None = None

    @property
    def segment(self) -> str:
        """Return the plan from here, e.g. ``'lateral_left x3 > vertical x20'``."""
        plan = self.session.plan if self.session is not None else None
        return plan.describe() if plan is not None else ''

    @property
    def pulses_remaining(self) -> int:
        """Return the pulses left in the current plan."""
        plan = self.session.plan if self.session is not None else None
        return plan.pulses if plan is not None else 0

    def distance(self, position: Point) -> float:
        """Return the distance from ``position`` to the goal [m] (NaN before the first plan)."""
        return self.session.distance(position) if self.session is not None else math.nan

    @property
    def estimated_total(self) -> int:
        """Return the pulses sent plus those the current plan still needs."""
        return self.pulses_sent + self.pulses_remaining

    def observe(self, jump: Jump) -> None:
        """Pass a measured jump to a session that adapts its own model."""
        observe = getattr(self.session, 'observe', None)
        if observe is not None and jump.displacement is not None:
            observe(jump.pulse, jump.displacement)

    def _choose(self, position: Point | None, pulse_id: int) -> tuple[Pulse, Regime] | None:
        if position is None:
            raise ValueError('a steer job needs a head position')
        if self.session is None:
            problem = self.check()
            if problem is not None:
                self.finish(Outcome.FAILED, problem)
                return None
            try:
                self.session = self.make_session(position)
            except PlanError as err:
                self.finish(Outcome.FAILED, str(err))
                return None
        decision = self.session.decide(position, pulse_id)
        if decision.pulse is None:
            self.finish(Outcome.REACHED if decision.reached else Outcome.FAILED,
                        decision.message)
            return None
        return decision.pulse, decision.regime


@dataclass(frozen=True)
class Timing:
    """How long the runner waits, in the backend's clock unless named otherwise [s]."""

    # A pulse not reported done by factor * duration + margin after it was sent, in the backend
    # clock and in real time, has timed out. Both: a status sample lost in a loaded reader is
    # repaired at the writer's next heartbeat (Fast DDS: 3 s of real time), which a sim at
    # real_time_factor 5 turns into 15 s of its clock.
    timeout_factor: float = 3.0
    timeout_margin: float = 1.0
    settle: float = 0.05  # after DONE, the head pose counts as the pulse's end from here on
    mocap_timeout: float = 0.5  # a head pose older than this is stale (data age)
    mocap_grace: float = 5.0  # no new pose this long, in both clocks, aborts a steer goal
    backend_grace: float = 5.0  # a backend silent this long (steady clock) aborts the job

    def __post_init__(self) -> None:
        for name in ('timeout_factor', 'timeout_margin', 'settle', 'mocap_timeout',
                     'mocap_grace', 'backend_grace'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f'{name} = {value!r} s must be a finite number >= 0')


@dataclass
class Flight:
    """One pulse sent to the backend, and the stamps that bound its measurement [s]."""

    pulse: Pulse
    regime: Regime
    job: Job
    sent: float  # when it was published
    deadline: float  # not reported done by then: timed out
    repeat: bool = True  # the previous pulse ran the same regime
    start_after: float = -math.inf  # a start pose older than this may predate the last landing
    start: StampedPoint | None = None  # the head at rest before the pulse
    ended: float | None = None  # stamp of its DONE
    ended_steady: float | None = None  # [s] monotonic, when the runner first saw it DONE
    overdue: bool = False  # past its deadline at the last poll
    steady_deadline: float = math.inf  # [s] monotonic: the same timeout in real time
    ceiling: float = math.inf  # the next pulse's send time: the head moves again after it


class Runner:
    """Sends one pulse at a time for the current job and measures each from stamped poses.

    Time is the backend's clock throughout (``/clock`` with ``use_sim_time``): a pulse's
    displacement is the head pose stamped after its DONE (plus ``settle``) minus the pose
    stamped before it was sent, so late, bursty or reordered poses never hide a jump or merge
    two. A steer job decides its next pulse only from a pose stamped after the last pulse
    settled; until one arrives it waits, and only after ``mocap_grace`` does it give up.
    """

    def __init__(self, model: DisplacementModel | None = None, timing: Timing = Timing(),
                 first_id: int = 1, learn_from_poses: bool = True) -> None:
        self.lock = threading.RLock()
        self.model = model
        self.timing = timing
        self.learn_from_poses = learn_from_poses
        self.poses = PoseHistory()
        self.job: Job | None = None
        self.in_flight: Flight | None = None
        self.unmeasured: list[Flight] = []
        self.last_pulse: Pulse | None = None
        self.last_flight: Flight | None = None  # the pulse in flight or the last one sent
        self.last_jump: Jump | None = None
        self.last_end = -math.inf  # stamp of the last DONE
        self.pose_progress = -math.inf  # when (backend clock) the newest-stamped pose came in
        self.pose_progress_steady = -math.inf  # the same, in monotonic time
        self._steady = -math.inf  # monotonic time of the current poll
        self.next_id = first_id
        self.jumps_total = 0
        self._silent_since: float | None = None

    def start(self, job: Job, reason: str = 'preempted by a newer request') -> None:
        """Make ``job`` current; the previous job is preempted (the pulse in flight finishes)."""
        with self.lock:
            if self.job is not None and self.job is not job:
                self.job.finish(Outcome.PREEMPTED, reason)
            self.job = job

    def stop(self, outcome: Outcome, message: str) -> None:
        """Stop the current job after the pulse in flight."""
        with self.lock:
            if self.job is not None:
                self.job.request_stop(outcome, message)

    def abandon(self, outcome: Outcome, message: str) -> None:
        """End the current job now and forget the pulse in flight (the node is going away)."""
        with self.lock:
            if self.job is not None:
                self.job.finish(outcome, message)
            self.in_flight = None

    @property
    def busy(self) -> bool:
        """Return True while a pulse is in flight."""
        return self.in_flight is not None

    def add_pose(self, t: float, x: float, y: float, now: float | None = None,
                 steady: float | None = None) -> bool:
        """Record a head position [m] stamped ``t`` [s], arriving at ``now``; False if non-finite.

        A pose newer than any before marks the mocap pipeline as alive at ``now`` (backend clock)
        and ``steady`` (monotonic), however late its data is.
        """
        with self.lock:
            newest = self.poses.newest
            if not self.poses.add(t, x, y):
                return False
            if newest is None or t > newest.t:
                self.pose_progress = t if now is None else now
                self.pose_progress_steady = self.pose_progress if steady is None else steady
            return True

    def on_pulse_end(self, pulse_id: int, end: PulseEnd, reason: str, stamp: float) -> bool:
        """Handle a terminal PulseStatus stamped ``stamp``; False if not the pulse in flight.

        A DONE pulse is measured later, once poses stamped after it have arrived (``poll``).
        """
        with self.lock:
            flight = self.in_flight
            if flight is None or flight.pulse.id != pulse_id:
                return False
            self.in_flight = None
            if end is not PulseEnd.DONE:
                flight.job.finish(Outcome.FAILED, f'pulse {pulse_id} {end.value} by the backend: '
                                  f'{reason or "no reason given"}')
                return True
            flight.ended = stamp
            self.last_end = max(self.last_end, stamp)
            self.unmeasured.append(flight)
            return True

    def learn(self, regime: Regime, pulse: Pulse, measured: Displacement,
              repeat: bool = True) -> bool:
        """Fold a measured displacement into the model; False when the pulse kind is unmodelled."""
        key = pulse_key(regime, pulse, repeat)
        with self.lock:
            if self.model is None or key not in self.model.estimates:
                return False
            if not (math.isfinite(measured.dx) and math.isfinite(measured.dy)):
                return False
            self.model.update(key, measured)
            return True

    def poll(self, now: float, backend_problem: str | None = None,
             steady: float | None = None) -> Pulse | None:
        """Measure finished pulses, time out a lost one, or pick the next pulse to publish.

        :param now: the backend's clock [s] (the node's ROS clock)
        :param backend_problem: why the backend looks silent, None while it reports
        :param steady: monotonic time [s] for the backend grace period (its clock may stop)
        :return: the pulse to publish, None when there is nothing to send
        """
        with self.lock:
            self._steady = now if steady is None else steady
            self._measure(now)
            if self._backend_silent(backend_problem, self._steady):
                return None
            flight = self.in_flight
            if flight is not None:
                late = now > flight.deadline and self._steady > flight.steady_deadline
                if late and not flight.overdue:
                    # Judge it at the next poll: a node starved past the deadline reads the
                    # newer /clock and runs its timer before the DONE that waits in its queue.
                    flight.overdue = True
                elif late:
                    self.in_flight = None
                    flight.job.finish(Outcome.FAILED, f'pulse {flight.pulse.id} timed out: not '
                                      f'reported done within {self._timeout(flight.pulse):.2f} s')
                return None
            job = self.job
            if job is None or not job.running:
                return None
            pose = None
            if job.needs_pose:
                pose = self._ready_pose(job, now)
                if pose is None:
                    return None
            chosen = job.next_pulse(None if pose is None else pose.xy, self.next_id)
            if chosen is None:
                return None
            return self._send(job, chosen, now, pose)

    # ---- internals ----------------------------------------------------------------------------
    def _send(self, job: Job, chosen: tuple[Pulse, Regime], now: float,
              pose: StampedPoint | None) -> Pulse:
        pulse, regime = chosen
        self.next_id += 1
        last = self.last_flight
        if last is not None and last.ceiling == math.inf:
            last.ceiling = now
        t = self.timing
        start_after = last.ended - t.settle if last is not None and last.ended is not None \
            else now - t.mocap_timeout
        self.in_flight = Flight(pulse, regime, job, now, now + self._timeout(pulse),
                                repeat=last is not None and last.regime is regime,
                                start_after=start_after, start=pose,
                                steady_deadline=self._steady + self._timeout(pulse))
        self.last_pulse = pulse
        self.last_flight = self.in_flight
        return pulse

    def _ready_pose(self, job: Job, now: float) -> StampedPoint | None:
        """Return a pose stamped after the last pulse settled, or note why the job waits."""
        t = self.timing
        if job.wait_since is None:
            job.wait_since, job.wait_since_steady = now, self._steady
        ready_after = max(self.last_end + t.settle, job.wait_since - t.mocap_timeout)
        newest = self.poses.newest
        if newest is not None and newest.t >= ready_after and not self.unmeasured:
            job.wait_since = job.wait_since_steady = None
            job.waiting = ''
            return newest
        age = self.poses.age(now)
        job.waiting = ('waiting for mocap: ' + (f'last pose {age:.1f} s old' if math.isfinite(age)
                                                else 'no head pose yet'))
        if math.isfinite(age) and abs(age) > CLOCK_MISMATCH:
            job.waiting += (" (its stamps are in another clock than this node's: with a sim "
                            'publishing /clock, run every node with use_sim_time)')
        # Late data is waited for as long as it keeps coming (a loaded mocap node, a sim faster
        # than real time); only a stream that has stopped (Vicon lost the head) ends the goal.
        silent = self._pose_silence(now, job.wait_since, job.wait_since_steady)
        if silent > t.mocap_grace:
            pose = names.absolute(names.HEAD_POSE)
            job.finish(Outcome.FAILED, f'mocap stale: no new head pose on {pose} for '
                       f'{silent:.1f} s' + (f' (the last is {age:.1f} s old)'
                                             if math.isfinite(age) else '')
                       + f', longer than the grace period mocap_grace = {t.mocap_grace:.1f} s')
        return None

    def _pose_silence(self, now: float, since: float, since_steady: float | None) -> float:
        """Return how long [s] no newer pose has come in since ``since``, in the shorter clock.

        The stream must be silent for the grace period in the backend's clock *and* in real time
        before a goal gives up: a sim at real_time_factor 5 runs 5 s in 1 s of wall time, too
        short for a loaded or stalled mocap process to catch up, and a sim slower than real time
        must not have its own dropouts cut short either.
        """
        backend = now - max(since, self.pose_progress)
        if since_steady is None:
            return backend
        return min(backend, self._steady - max(since_steady, self.pose_progress_steady))

    def _backend_silent(self, problem: str | None, steady: float) -> bool:
        """Pause while the backend is silent; past ``backend_grace`` the job fails."""
        job = self.job
        if problem is None:
            if self._silent_since is not None:
                paused = steady - self._silent_since
                if self.in_flight is not None:
                    self.in_flight.deadline += paused  # a silent backend did not lose the pulse
                    self.in_flight.steady_deadline += paused
                self._silent_since = None
                if job is not None:
                    job.waiting = ''
            return False
        if self._silent_since is None:
            self._silent_since = steady
        if job is not None and job.running:
            job.waiting = f'waiting for the backend: {problem}'
            if steady - self._silent_since > self.timing.backend_grace:
                self.in_flight = None
                job.finish(Outcome.FAILED, f'backend silent: {problem}, longer than the grace '
                           f'period backend_grace = {self.timing.backend_grace:.1f} s')
        return True

    def _measure(self, now: float) -> None:
        """Turn DONE pulses into jumps once poses stamped around them have arrived."""
        t = self.timing
        newest = self.poses.newest
        for flight in list(self.unmeasured):
            assert flight.ended is not None
            # as for a waiting goal: late poses are waited for, a stopped stream is not
            if flight.ended_steady is None:
                flight.ended_steady = self._steady
            expired = self._pose_silence(now, flight.ended, flight.ended_steady) > t.mocap_grace
            end = self.poses.at_or_after(flight.ended + t.settle)
            if end is not None and end.t > flight.ceiling:
                end = None  # the next pulse had started: not the head at rest
            if end is None:
                closed = newest is not None and newest.t >= flight.ceiling
                if not (closed or expired):
                    continue  # the poses after this pulse have not arrived yet
                # Feed-forward gaits send the next pulse at once: the last pose before it,
                # if it is from the rest after this pulse, is the end.
                last = self.poses.at_or_before(flight.ceiling)
                end = last if last is not None and last.t >= flight.ended - t.settle else None
            start = flight.start
            if start is None:
                before = self.poses.at_or_before(flight.sent)
                start = before if before is not None and before.t >= flight.start_after else None
            self.unmeasured.remove(flight)
            self._complete(flight, start, end)

    def _complete(self, flight: Flight, start: StampedPoint | None,
                  end: StampedPoint | None) -> None:
        disp = None
        if start is not None and end is not None:
            disp = Displacement(end.x - start.x, end.y - start.y)
        jump = Jump(flight.pulse, flight.regime, disp, flight.repeat)
        flight.job.jumps.append(jump)
        self.jumps_total += 1
        self.last_jump = jump
        if disp is not None and self.learn_from_poses:
            self.learn(flight.regime, flight.pulse, disp, flight.repeat)
            flight.job.observe(jump)

    def _timeout(self, pulse: Pulse) -> float:
        return self.timing.timeout_factor * pulse_duration(pulse) + self.timing.timeout_margin
