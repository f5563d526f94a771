from __future__ import annotations

import io
import math
from types import SimpleNamespace

from trident_common.pulse import Pulse
from trident_gait.progress import Progress, pulse_line, pulse_shape, status_line
from trident_gait.steer_cli import terminal_progress


def fb(**kw):
    base = dict(pulses_sent=0, pulses_measured=0, pulses_left=0, last_dx=math.nan,
                last_dy=math.nan, last_shape='', distance_remaining=0.4, eta=math.nan,
                status='')
    base.update(kw)
    return SimpleNamespace(**base)


class Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


def test_pulse_shape_is_in_degrees_for_people():
    p = Pulse(gamma_max=math.radians(85.0), omega_c=math.radians(-1050.0),
              omega_e=math.radians(900.0))
    assert pulse_shape(p) == '85.0 deg, -1050 deg/s, e 900 deg/s'


def test_pulse_line_says_which_pulse_of_how_many_its_shape_step_and_distance_left():
    line = pulse_line(fb(pulses_sent=4, pulses_measured=3, pulses_left=2, last_dx=-0.048,
                         last_dy=0.0621, last_shape='85.0 deg, +1050 deg/s, e 900 deg/s',
                         distance_remaining=0.2124))
    # pulse 4 is in flight, 2 more planned: 6 in all
    assert line == ('pulse 3 of ~6 | 85.0 deg, +1050 deg/s, e 900 deg/s | rise +62.1 mm, '
                    'sideways -48.0 mm | 0.212 m left')


def test_status_line_has_a_bar_the_pulses_distance_and_eta_and_names_a_stall():
    line = status_line(fb(pulses_sent=4, pulses_measured=3, pulses_left=2, eta=2.3,
                          distance_remaining=0.2124))
    assert line == '[##########----------] 3/6 pulses | 0.212 m left | ETA 2 s'
    stalled = status_line(fb(pulses_sent=4, pulses_measured=3, pulses_left=2, eta=2.3,
                             status='waiting for mocap: last pose 2.4 s old'), waited=2.5)
    assert stalled.endswith('| waiting for mocap for 2.5 s')
    # the normal wait for the landing's poses is no stall
    assert 'waiting' not in status_line(fb(status='waiting for mocap: last pose 0.1 s old'),
                                        waited=0.2)


def test_one_line_per_pulse_and_one_per_stall_not_per_feedback():
    lines, clock = [], Clock()
    progress = Progress(lines.append, None, clock)
    for i in range(1, 4):
        progress.feedback(fb(pulses_sent=i, pulses_measured=i - 1, pulses_left=3 - i))
        for age in (0.1, 0.2, 0.3):  # the normal wait after each pulse: nothing printed
            clock.t += 0.1
            progress.feedback(fb(pulses_sent=i, pulses_measured=i - 1,
                                 status=f'waiting for mocap: last pose {age:.1f} s old'))
        clock.t += 0.1
        progress.feedback(fb(pulses_sent=i, pulses_measured=i, pulses_left=3 - i,
                             last_dx=0.01, last_dy=0.05, last_shape='s'))
    assert [line.split(' |')[0] for line in lines] == ['pulse 1 of ~3', 'pulse 2 of ~3',
                                                       'pulse 3 of ~3']
    # a stall of 3 s: one line, when it ends, with what was awaited and how long
    progress.feedback(fb(pulses_sent=4, pulses_measured=3, status='waiting for mocap: last '
                         'pose 0.1 s old'))
    for _ in range(30):
        clock.t += 0.1
        progress.feedback(fb(pulses_sent=4, pulses_measured=3,
                             status=f'waiting for mocap: last pose {clock.t:.1f} s old'))
    progress.feedback(fb(pulses_sent=4, pulses_measured=3))
    assert len(lines) == 4
    assert lines[-1].startswith('stalled 3.0 s: waiting for mocap: last pose')


def test_on_a_terminal_the_status_line_is_redrawn_in_place():
    out = io.StringIO()
    out.isatty = lambda: True
    progress = terminal_progress(out)
    progress.feedback(fb(pulses_sent=1, pulses_left=4, eta=4.0))
    progress.feedback(fb(pulses_sent=1, pulses_measured=1, pulses_left=4, last_dy=0.05,
                         last_dx=0.0, last_shape='s', eta=3.0))
    text = out.getvalue()
    assert text.startswith('\r\x1b[K[')  # redrawn, not a new line
    assert '\r\x1b[Kpulse 1 of ~5 |' in text and text.count('\n') == 1
    plain = io.StringIO()
    plain.isatty = lambda: False
    progress = terminal_progress(plain)
    progress.feedback(fb(pulses_sent=1, pulses_left=4, eta=4.0))
    assert plain.getvalue() == ''  # a log gets the pulse lines only
