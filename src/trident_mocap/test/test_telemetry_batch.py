"""TelemetryBatch: what the backends batch is what mocap_node reads back, sample by sample."""
from __future__ import annotations

import numpy as np
import pytest

from trident_common_ros.batches import TelemetryBatcher
from trident_mocap.samples import SampleError, telemetry_chunk


def test_a_batch_round_trips_every_sample_with_its_stamp() -> None:
    batcher = TelemetryBatcher()
    assert batcher.take() is None  # nothing held: nothing to publish
    t0 = 1_700_000_000_123_456_789
    for k in range(10):
        batcher.add(t0 + k * 5_000_000, (0.1 * k, -0.1 * k), (1.0, -1.0), (0.01, 0.02),
                    (0.5 + k, -0.5), (0.2, -0.2), 11.0 - 0.01 * k)
    assert len(batcher) == 10
    assert batcher.due(t0 + 50_000_000) and not batcher.due(t0 + 49_999_999)
    msg = batcher.take()
    assert len(batcher) == 0 and batcher.take() is None
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == divmod(t0 + 45_000_000,
                                                                      1_000_000_000)
    chunk = telemetry_chunk(msg)
    assert chunk.t == pytest.approx([(t0 + k * 5_000_000) * 1e-9 for k in range(10)],
                                    abs=1e-6)  # float seconds near 1.7e9 s
    assert np.allclose(chunk.gamma, [[0.1 * k, -0.1 * k] for k in range(10)])
    assert np.allclose(chunk.current[:, 0], 0.5 + np.arange(10))
    assert np.allclose(chunk.effort, [[0.01, 0.02]] * 10)


def test_a_batch_with_the_wrong_number_of_values_is_refused_by_name() -> None:
    batcher = TelemetryBatcher()
    batcher.add(0, (0.0, 0.0), (0.0, 0.0), (0.0, 0.0), (0.0, 0.0), (0.0, 0.0), 11.0)
    msg = batcher.take()
    msg.position = [0.0, 0.0, 0.0]
    with pytest.raises(SampleError, match='3 position values for 1 samples'):
        telemetry_chunk(msg)
    msg.position, msg.current = [0.0, 0.0], []
    assert np.isnan(telemetry_chunk(msg).current).all()  # no currents: unknown, not zero
