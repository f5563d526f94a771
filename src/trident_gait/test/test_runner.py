"""The runner's pulse life cycle and its measurement from stamped poses (pure core, no ROS).

A scripted robot stands still, then jumps by a known step during each pulse. Its head poses are
delivered to the runner late, in bursts or shuffled, as a loaded laptop or a stalled mocap node
would; every pulse must still be measured once, with its own displacement.
"""
from __future__ import annotations

import math
import random

import pytest

from trident_gait.displacement import (
    Displacement,
    DisplacementModel,
    default_table_path,
    load_table,
)
from trident_gait.planner import PlannerConfig
from trident_gait.regimes import Regime, make_gait, pulse_duration
from trident_gait.runner import GaitJob, Outcome, PulseEnd, Runner, SteerJob, Timing
from trident_gait.steering import STEER_REGIMES, Gaits, SteerSession

SPECS = {r: make_gait(r) for r in (Regime.VERTICAL, Regime.LATERAL_LEFT, Regime.LATERAL_RIGHT)}
TABLE = load_table(default_table_path())
DT = 0.01  # [s] 100 Hz mocap
T0 = 1.0  # [s] the robot has been seen for a second when the job starts
TIMING = Timing(timeout_factor=2.0, timeout_margin=0.5, settle=0.05, mocap_timeout=0.5,
                mocap_grace=3.0, backend_grace=2.0)


def runner(timing: Timing = TIMING) -> Runner:
    return Runner(DisplacementModel(load_table(default_table_path()), SPECS), timing)


class World:
    """A robot that jumps by ``steps[k]`` during pulse k, and a mocap feed with lag.

    The pulse runs from its send time to ``duration`` later, when the backend reports DONE; the
    head moves at mid-pulse. ``deliver(now)`` hands the runner every pose captured up to
    ``now - lag`` (in ``order``), which is how a late pipeline looks to the gait node.
    """

    def __init__(self, r: Runner, steps, lag=0.0, burst=0.0, shuffle=False, duration=0.5,
                 gap=None, rtf=1.0) -> None:
        self.r, self.steps, self.lag, self.burst = r, list(steps), lag, burst
        self.rtf = rtf  # backend seconds per real second: steady time is now / rtf
        self.shuffle = shuffle
        self.duration, self.gap = duration, gap
        self.head = (0.0, 0.3)
        self.moves: list[tuple[float, tuple[float, float]]] = []  # (t, position after t)
        self.captured = 0.0
        self.pending: list[tuple[float, float, float]] = []
        self.sent: list[tuple[int, float]] = []
        self.rng = random.Random(4)
        self.released = 0.0
        self.now = T0
        self.done_at: dict[int, float] = {}
        self.reasons: list[str] = []

    def position_at(self, t: float) -> tuple[float, float]:
        pos = self.head
        for when, p in self.moves:
            if t >= when:
                pos = p
        return pos

    def advance(self, now: float) -> None:
        while self.captured + DT <= now:
            self.captured += DT
            if self.gap is not None and self.gap[0] <= self.captured < self.gap[1]:
                continue  # Vicon lost the head
            x, y = self.position_at(self.captured)
            self.pending.append((self.captured, x, y))
        if self.burst and now - self.released < self.burst:
            return  # the mocap node is stalled: poses pile up
        self.released = now
        due = [p for p in self.pending if p[0] <= now - self.lag]
        self.pending = [p for p in self.pending if p[0] > now - self.lag]
        if self.shuffle:
            self.rng.shuffle(due)
        for t, x, y in due:
            self.r.add_pose(t, x, y, now, now / self.rtf)

    def run(self, job, until: float, backend=lambda now: None) -> None:
        r = self.r
        r.start(job)
        now = self.now
        done_at = self.done_at
        while now < until and job.running:
            now = round(now + 0.005, 6)
            self.advance(now)
            for pid, t in list(done_at.items()):
                if now >= t and backend(now) is None:
                    r.on_pulse_end(pid, PulseEnd.DONE, '', t)
                    del done_at[pid]
            pulse = r.poll(now, backend(now), now / self.rtf)
            self.reasons.append(job.waiting)
            if pulse is not None:
                k = len(self.sent)
                self.sent.append((pulse.id, now))
                step = self.steps[k] if k < len(self.steps) else (0.0, 0.0)
                last = self.moves[-1][1] if self.moves else self.head
                self.moves.append((now + self.duration / 2, (last[0] + step[0],
                                                             last[1] + step[1])))
                done_at[pulse.id] = now + self.duration
        self.now = now


STEPS = [(0.03, 0.07), (-0.03, 0.07), (0.0, 0.0), (0.02, 0.01), (-0.05, 0.08)]


@pytest.mark.parametrize('lag, burst, shuffle', [(0.0, 0.0, False), (0.3, 0.0, False),
                                                 (0.3, 0.7, False), (0.4, 0.0, True),
                                                 (0.15, 0.5, True)])
def test_every_pulse_is_measured_once_from_its_own_stamps(lag, burst, shuffle):
    """Late (300-400 ms), bursty (0.7 s stalls) or shuffled poses: each jump keeps its step.

    Expected displacements are the scripted steps themselves; a pulse measured before its
    poses arrived would read (0, 0), and two merged jumps would read the sum of two steps.
    """
    r = runner()
    world = World(r, STEPS, lag=lag, burst=burst, shuffle=shuffle)
    job = GaitJob(SPECS[Regime.VERTICAL], count=len(STEPS))
    world.run(job, until=20.0)
    for _ in range(400):  # the poses after the last pulse arrive later still
        world.now += 0.005
        world.advance(world.now)
        r.poll(world.now, None, world.now)
    assert job.outcome is Outcome.REACHED
    measured = [(j.displacement.dx, j.displacement.dy) for j in job.jumps]
    assert measured == [pytest.approx(s, abs=1e-12) for s in STEPS]


def test_a_steer_job_waits_for_the_pose_after_the_pulse_before_deciding():
    """With 400 ms of lag, the next pulse waits for a pose stamped after the last DONE."""
    r = runner()
    world = World(r, [(0.0, 0.07)] * 3, lag=0.4)
    job = steer_job(r, goal=(0.0, 0.3 + 0.21))
    world.run(job, until=15.0)
    assert job.outcome is Outcome.REACHED, job.message
    for (_, sent), (_, nxt) in zip(world.sent, world.sent[1:], strict=False):
        assert nxt >= sent + world.duration + TIMING.settle + 0.4 - 1e-9
    assert [j.displacement.dy for j in job.jumps] == [pytest.approx(0.07)] * len(job.jumps)


def steer_job(r: Runner, goal, tolerance=0.03, check=lambda: None) -> SteerJob:
    gaits = Gaits({reg: SPECS[reg] for reg in STEER_REGIMES})
    cfg = PlannerConfig(tolerance=tolerance)
    return SteerJob(lambda start: SteerSession(goal, start, gaits, r.model, (), cfg, 50), check)


def test_stale_mocap_pauses_the_goal_and_it_resumes_by_itself():
    """A 1.5 s Vicon gap after the first pulse: the goal waits (and says why), then goes on."""
    r = runner()
    world = World(r, [(0.0, 0.07)] * 4, gap=(T0 + 0.3, T0 + 1.8))
    job = steer_job(r, goal=(0.0, 0.3 + 0.28))
    world.run(job, until=T0 + 1.7)
    assert job.running and len(world.sent) == 1
    assert world.reasons[-1] == 'waiting for mocap: last pose 1.4 s old'
    world.run(job, until=20.0)
    assert job.outcome is Outcome.REACHED, job.message
    assert world.reasons[-1] == ''


def test_mocap_stale_beyond_the_grace_period_aborts_and_names_it():
    r = runner()
    world = World(r, [(0.0, 0.07)] * 4, gap=(T0 + 0.3, 100.0))
    job = steer_job(r, goal=(0.0, 0.3 + 0.28))
    world.run(job, until=20.0)
    assert job.outcome is Outcome.FAILED
    assert job.message.startswith('mocap stale: no new head pose on /trident/head_pose for 3.')
    assert 'mocap_grace = 3.0 s' in job.message
    assert len(world.sent) == 1  # no pulse went out blind


def test_a_sim_faster_than_real_time_gets_the_grace_period_in_real_time_too():
    """At real_time_factor 5 a 1.2 s mocap stall is 6 s of sim time, twice the 3 s grace.

    The goal must wait it out (the grace counts in both clocks), and a stream that stops for good
    still aborts once 3 s of real time (15 s of sim time) have passed without a new pose.
    """
    r = runner()
    world = World(r, [(0.0, 0.07)] * 4, gap=(T0 + 0.3, T0 + 6.3), rtf=5.0)
    job = steer_job(r, goal=(0.0, 0.3 + 0.28))
    world.run(job, until=40.0)
    assert job.outcome is Outcome.REACHED, job.message
    r = runner()
    world = World(r, [(0.0, 0.07)] * 4, gap=(T0 + 0.3, 1000.0), rtf=5.0)
    job = steer_job(r, goal=(0.0, 0.3 + 0.28))
    world.run(job, until=40.0)
    assert job.outcome is Outcome.FAILED
    assert 'no new head pose on /trident/head_pose for 3.0 s' in job.message, job.message
    assert len(world.sent) == 1


def test_late_poses_that_keep_coming_are_waited_for_past_the_grace_period():
    """Poses 4 s late (a sim 5x faster than a loaded mocap node): slow, but never aborted."""
    r = runner()
    world = World(r, [(0.0, 0.07)] * 3, lag=4.0)
    for k in range(1, 101):  # the late stream has been flowing for a while
        world.now = T0 + 0.05 * k
        world.advance(world.now)
    job = steer_job(r, goal=(0.0, 0.3 + 0.21))
    world.run(job, until=60.0)
    assert job.outcome is Outcome.REACHED, job.message
    assert [j.displacement.dy for j in job.jumps] == [pytest.approx(0.07)] * len(job.jumps)
    assert any(w == 'waiting for mocap: last pose 4.0 s old' for w in world.reasons)


def test_a_silent_backend_pauses_then_aborts_after_its_grace_period():
    """The backend goes quiet for 1 s (resumes), then for good (aborts after 2 s)."""
    r = runner()
    world = World(r, [(0.0, 0.07)] * 8, duration=0.3)
    job = GaitJob(SPECS[Regime.VERTICAL], count=8)

    def backend(now):
        if T0 + 0.6 <= now < T0 + 1.6 or now >= T0 + 3.0:
            return 'last motor state 0.6 s ago'
        return None

    world.run(job, until=20.0, backend=backend)
    assert job.outcome is Outcome.FAILED
    assert job.message.startswith('backend silent: last motor state 0.6 s ago')
    assert 'backend_grace = 2.0 s' in job.message
    assert T0 + 5.0 - 0.01 <= world.now <= T0 + 5.0 + 0.02
    sent_during_silence = [t for _, t in world.sent if T0 + 0.6 <= t < T0 + 1.6]
    assert not sent_during_silence and len(world.sent) >= 3  # paused, then resumed


def test_pulse_not_reported_done_times_out_in_the_backend_clock():
    r = runner()
    job = GaitJob(SPECS[Regime.VERTICAL])
    r.start(job)
    p = r.poll(100.0)
    limit = 2.0 * pulse_duration(p) + 0.5
    assert r.poll(100.0 + limit - 0.01) is None and job.running
    r.poll(100.0 + limit + 0.01)
    assert job.running  # judged at the next poll, after what was queued has been read
    r.poll(100.0 + limit + 0.02)
    assert job.outcome is Outcome.FAILED
    assert job.message == f'pulse {p.id} timed out: not reported done within {limit:.2f} s'


def test_a_sim_faster_than_real_time_times_a_pulse_out_only_when_real_time_agrees():
    """At real_time_factor 5 a DONE repaired 3 s late (a lost sample) is 15 s of sim time."""
    r = runner()
    job = GaitJob(SPECS[Regime.VERTICAL], count=2)
    r.start(job)
    p = r.poll(100.0, None, 20.0)
    limit = 2.0 * pulse_duration(p) + 0.5
    for k in range(1, 4):  # well past the deadline in the sim's clock, not in real time
        assert r.poll(100.0 + 5 * (limit - 0.1) * k / 3, None, 20.0 + (limit - 0.1) * k / 3) \
            is None and job.running
    assert r.on_pulse_end(p.id, PulseEnd.DONE, '', 100.0 + pulse_duration(p))
    assert r.poll(100.0 + 5 * limit, None, 20.0 + limit - 0.05) is not None and job.running
    p2 = r.last_pulse
    r.poll(200.0, None, 20.0 + 2 * limit)
    r.poll(200.01, None, 20.0 + 2 * limit + 0.01)
    assert job.outcome is Outcome.FAILED, job.message  # lost in both clocks: timed out
    assert job.message.startswith(f'pulse {p2.id} timed out')


def test_a_done_read_after_a_starved_poll_saw_the_deadline_pass_is_not_a_timeout():
    """The node slept past the deadline: on waking, its timer ran before the waiting DONE."""
    r = runner()
    job = GaitJob(SPECS[Regime.VERTICAL], count=2)
    r.start(job)
    p = r.poll(100.0)
    late = 100.0 + 2.0 * pulse_duration(p) + 5.0
    assert r.poll(late) is None and job.running
    assert r.on_pulse_end(p.id, PulseEnd.DONE, '', 100.0 + pulse_duration(p))
    assert r.poll(late + 0.01) is not None and job.running  # the second pulse goes out


def test_rejected_pulse_fails_the_job_with_the_backend_reason():
    r = runner()
    job = GaitJob(SPECS[Regime.VERTICAL])
    r.start(job)
    p = r.poll(0.0)
    r.on_pulse_end(p.id, PulseEnd.REJECTED, 'motors disabled: call /trident/enable', 0.1)
    assert job.outcome is Outcome.FAILED
    assert job.message == ('pulse 1 rejected by the backend: motors disabled: call '
                           '/trident/enable')


def test_a_goal_that_cannot_start_fails_with_the_check_or_plan_reason():
    r = runner()
    r.add_pose(0.0, 0.0, 0.5)
    disabled = steer_job(r, goal=(0.0, 0.8), check=lambda: 'motors disabled: call X')
    r.start(disabled)
    assert r.poll(0.01) is None
    assert disabled.outcome is Outcome.FAILED and disabled.message == 'motors disabled: call X'
    below = steer_job(r, goal=(0.0, 0.3))
    r.start(below)
    r.poll(0.02)
    assert below.outcome is Outcome.FAILED and 'the robot can only climb' in below.message


def test_status_of_another_pulse_is_ignored():
    r = runner()
    r.start(GaitJob(SPECS[Regime.LATERAL_LEFT]))
    p = r.poll(0.0)
    assert not r.on_pulse_end(p.id + 7, PulseEnd.DONE, '', 0.1)
    assert r.busy


def test_stop_lets_the_pulse_in_flight_finish():
    r = runner()
    job = GaitJob(SPECS[Regime.VERTICAL])
    r.start(job)
    p = r.poll(0.0)
    r.stop(Outcome.STOPPED, 'stopped by SetGait STOP')
    assert job.running and r.busy
    r.on_pulse_end(p.id, PulseEnd.DONE, '', 0.5)
    assert r.poll(0.6) is None
    assert job.outcome is Outcome.STOPPED


def test_new_job_preempts_and_waits_for_the_pulse_in_flight():
    r = runner()
    old = GaitJob(SPECS[Regime.VERTICAL])
    r.start(old)
    p = r.poll(0.0)
    new = GaitJob(SPECS[Regime.LATERAL_RIGHT], count=1)
    r.start(new, 'preempted by SetGait lateral_right')
    assert old.outcome is Outcome.PREEMPTED and 'lateral_right' in old.message
    assert r.poll(0.1) is None  # old pulse still in flight
    r.on_pulse_end(p.id, PulseEnd.DONE, '', 0.5)
    nxt = r.poll(0.6)
    assert nxt.omega_c < 0 and new.pulses_sent == 1


def test_abandon_ends_the_job_with_no_pulse_left():
    r = runner()
    job = GaitJob(SPECS[Regime.VERTICAL])
    ended = []
    job.add_done_callback(ended.append)
    r.start(job)
    r.poll(0.0)
    r.abandon(Outcome.CANCELED, 'canceled: the gait node is shutting down')
    assert ended == [job] and not r.busy and r.poll(0.1) is None


def test_learn_updates_modelled_kinds_only():
    r = runner()
    lat = SPECS[Regime.LATERAL_LEFT].pulse(0)
    before = r.model.expected((Regime.LATERAL_LEFT, 1, True))
    assert r.learn(Regime.LATERAL_LEFT, lat, Displacement(0.0, 0.0))
    assert r.model.expected((Regime.LATERAL_LEFT, 1, True)).dy < before.dy
    custom = make_gait(Regime.CUSTOM).pulse(0)
    assert not r.learn(Regime.CUSTOM, custom, Displacement(0.0, 0.0))
    assert not r.learn(Regime.LATERAL_LEFT, lat, Displacement(math.nan, 0.0))
