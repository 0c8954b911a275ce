"""A 1000 s run of Example 1: finite, stationary, no backward motion; memory bounded.

The compiled ODE path runs 1000 s (5 million steps at dt = 2e-4 s) in about 15 s, so the full
1000 s run is tested here, once per session. ``bench/long_run.py`` measures its memory and
speed against a 100 s run.
"""

from __future__ import annotations

import math
import tracemalloc

import numpy as np
import pytest

from mjworm.core import gait
from mjworm.core.loop import ClosedLoop
from mjworm.core.params import GaitParams, Scenario, WormParams
from mjworm.sim import recording
from mjworm.sim import run as runner

pytestmark = pytest.mark.slow  # 1000 s of Example 1
#: m, the largest backward step of a mass between samples we accept. The exact spikes keep
#: v >= 0 at every step, so x never decreases; this only allows rounding.
BACKWARD_TOLERANCE = 1e-12


@pytest.fixture(scope="session")
def long_run(tmp_path_factory):
    sc = Scenario(name="example1-1000s", duration=1000.0, worm=WormParams(n=10),
                  gait=GaitParams(a=1, start=(1,), direction="r", frequency="max"))
    stream = tmp_path_factory.mktemp("long") / "stream"
    return runner.simulate(sc, "ode", stream_dir=stream), stream


def test_long_run_completes_and_stays_finite(long_run):
    result, _ = long_run
    assert result.error is None and not result.interrupted
    assert result.summary["t_end"] == pytest.approx(1000.0)
    for key, values in result.trajectory.items():
        assert np.all(np.isfinite(values)), key
    assert len(result.trajectory["t"]) == 100_001


def test_no_mass_moves_backward(long_run):
    result, _ = long_run
    x, v = result.trajectory["x"], result.trajectory["v"]
    assert np.diff(x, axis=0).min() >= -BACKWARD_TOLERANCE
    assert v.min() >= -BACKWARD_TOLERANCE
    assert result.trajectory["spike_force"].min() >= 0.0


def test_gait_is_stationary_over_1000_s(long_run):
    """After the start the worm runs a limit cycle: the head's advance per period T does not
    drift, and it stays below the reference stroke (N - a) eps l0 of eq. 13."""
    result, _ = long_run
    tr = result.trajectory
    period = 1.0 / float(tr["frequency"][0])
    starts = np.searchsorted(tr["t"], np.arange(0.0, 1000.0, period) - 1e-9)
    advance = np.diff(tr["x"][starts, 0])
    early, late = advance[10:20].mean(), advance[-10:].mean()
    assert late == pytest.approx(early, rel=1e-4)
    stroke = gait.mean_velocity(10, 1, 0.4, 1.0, 1.0)  # m per period
    assert np.all((advance[1:] > 0.5 * stroke) & (advance[1:] < stroke))
    gain = tr["gain"][tr["t"] > 7.0]
    assert 600.0 < gain.min() and gain.max() < 780.0  # DESIGN §1: 620-770 N/m after 7 s


def test_stream_on_disk_matches_the_trajectory(long_run):
    result, stream = long_run
    on_disk = recording.read_stream(stream)
    for key in recording.TRAJECTORY_FIELDS:
        assert np.array_equal(on_disk[key], result.trajectory[key]), key


def _peak_memory(body, duration: float, tmp_path, record_dt: float) -> tuple[int, int]:
    sc = body.scenario(f"duration={duration!r}", f"integration.record_dt={record_dt!r}")
    runner.simulate(sc, body.backend, record=False)  # compile and warm up outside the measurement
    tracemalloc.start()
    try:
        result = runner.simulate(sc, body.backend, stream_dir=tmp_path / f"s{duration:g}")
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    row = sum(a[0].nbytes for a in recording.read_stream(tmp_path / f"s{duration:g}",
                                                      worm=None).values())
    assert result.error is None
    return peak, row


def test_recording_memory_does_not_grow_with_duration(body, tmp_path):
    """4x the duration, 3 more trajectories' worth of samples: the peak stays within a small
    fraction of what holding them in memory would add."""
    short, row = _peak_memory(body, 5.0, tmp_path, record_dt=1e-3)
    long, _ = _peak_memory(body, 20.0, tmp_path, record_dt=1e-3)
    held = row * (20_000 - 5_000)  # bytes an in-memory recorder would add
    assert held > 10 * recording.CHUNK_SAMPLES * row
    assert long - short < 0.1 * held, (short, long, held)


def test_killed_stream_loses_at_most_the_last_chunk(body, tmp_path):
    """The stream files hold every complete chunk before the recorder is closed."""
    sc = body.scenario("duration=3", "integration.record_dt=0.01")
    loop = ClosedLoop(sc)
    physics = runner.make_physics(sc, body.backend, loop.initial_positions())
    recorder = recording.Recorder(round(sc.integration.record_dt / sc.integration.dt),
                               stream_dir=tmp_path, chunk_samples=64)
    runner.run_loop(sc, physics, loop, recorder=recorder)
    total = recorder.samples  # not flushed, not closed: as if the process died now
    on_disk = recording.read_stream(tmp_path)
    assert total == 301
    assert len(on_disk["t"]) == 64 * math.floor(total / 64)
    assert np.allclose(on_disk["t"], np.arange(len(on_disk["t"])) * sc.integration.record_dt)
    assert set(on_disk) == set(runner.simulate(sc, body.backend).trajectory)
    recorder.close()
    assert len(recording.read_stream(tmp_path)["t"]) == total
