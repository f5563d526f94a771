"""Make the independent reference formulations next to these tests importable."""
from __future__ import annotations

import pathlib
import sys

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
import pytest  # noqa: E402

# Simulated recordings and fits that several calibration tests check, made once per session
# (each costs seconds of integration): test_calibrate.py.


@pytest.fixture(scope='session')
def lab_raw():
    """The lab's robot (calibration_data.TRUTH), 4 jumps of the four regimes, with noise."""
    from calibration_data import TRUTH, lab_pulses

    from trident_sim.studies.synthetic import record_jumps

    return record_jumps(TRUTH, lab_pulses(4), np.random.default_rng(3))


@pytest.fixture(scope='session')
def lab_recording(lab_raw):
    from calibration_data import TRUTH

    from trident_sim.studies.synthetic import recording_from_raw

    return recording_from_raw(lab_raw, TRUTH)


@pytest.fixture(scope='session')
def lab_fit(lab_recording):
    """C_y, slip and the stall-torque scale fitted to lab_recording from the published robot."""
    from calibration_data import BASE

    from trident_sim.studies.identify import calibrate

    return calibrate(BASE, lab_recording.jumps, ('c_y', 'slip', 'stall_scale'))


@pytest.fixture(scope='session')
def lab_bag(lab_raw, tmp_path_factory):
    """lab_raw as a rosbag2 bag (MCAP) with every topic the recorder stores."""
    from calibration_data import write_bag

    path = tmp_path_factory.mktemp('bags') / 'lab'
    write_bag(path, lab_raw)
    return path
