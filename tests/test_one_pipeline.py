"""Issue 29, one pipeline for every body: the runner's promises hold for the line worm and the
planar chain alike (the ``body`` fixture), through the one closed loop, runner and recorder.

Each planar case failed on the twin pipeline it replaced: the planar runner held the run in
memory and ignored ``stream_dir``, took its maxima from the samples (0 without recording),
stamped a stopped run's last sample with a stale time, and summarised a diverged run at t = 0.
"""

from __future__ import annotations

import numpy as np
import pytest

import mjworm
from mjworm.core.loop import ClosedLoop
from mjworm.sim import recording, results
from mjworm.sim.run import make_physics, simulate
from tests.test_promises import interrupt_at


def test_an_interrupted_run_keeps_its_samples_in_the_stream(body, tmp_path):
    scenario, backend = body.scenario("duration=2"), body.backend
    stream = tmp_path / "trajectory.stream"
    result = simulate(scenario, backend, stream_dir=stream,
                      progress=interrupt_at(0.4 * scenario.duration))
    assert result.interrupted
    on_disk = recording.read_stream(stream)
    t = on_disk["t"]
    assert len(t) > 2 and np.all(np.diff(t) > 0), "the samples' times go back"
    assert t[-1] == result.summary["t_end"] < scenario.duration
    for name, value in result.trajectory.items():  # the result is mapped from those files
        np.testing.assert_array_equal(value, on_disk[name], err_msg=name)


def test_the_maxima_are_the_same_with_and_without_recording(body):
    scenario, backend = body.scenario("duration=2"), body.backend
    recorded = simulate(scenario, backend).summary
    unrecorded = simulate(scenario, backend, record=False).summary
    keys = [k for k in recorded if k.startswith("max") or k.startswith("gain")]
    assert {k: unrecorded[k] for k in keys} == {k: recorded[k] for k in keys}
    assert all(recorded[k] > 0 for k in keys if k.startswith("max_abs"))


def test_the_maxima_cover_every_step_not_the_samples(body):
    """The summary's largest actuator force is the largest of every step's, so at least the
    largest sampled one, and the samples every 10 steps miss some step's peak."""
    scenario, backend = body.scenario("duration=2"), body.backend
    result = simulate(scenario, backend)
    force = "axial_force" if scenario.worm.body == "planar" else "actuator_force"
    sampled = float(np.max(np.abs(result.trajectory[force])))
    assert result.summary["max_abs_actuator_force"] >= sampled
    assert result.summary["gain_max"] >= float(np.max(result.trajectory["gain"]))


def test_a_diverged_run_is_summarised_at_its_last_finite_instant(body, tmp_path):
    result = simulate(body.scenario(*body.diverging, "duration=4"), body.backend)
    assert result.error and "t = " in result.error
    t_end = result.summary["t_end"]
    t = result.trajectory["t"]
    assert 0 < t_end and np.all(np.diff(t) > 0)
    # the samples up to the last finite instant are finite, and the folder reads back
    upto = t <= t_end
    assert np.all(np.isfinite(result.trajectory["x"][upto]))
    results.write_outputs(result, tmp_path)
    summary, trajectory, _ = results.read_run(tmp_path)
    assert summary["t_end"] == t_end


def test_a_planar_run_streams_with_bounded_memory(tmp_path):
    """The planar samples go to the stream's files in chunks, as the line worm's."""
    scenario = mjworm.load_scenario("planar_worm", ["duration=1.0",
                                                    "integration.record_dt=1e-4"])
    stream = tmp_path / "s"
    result = simulate(scenario, "ode", stream_dir=stream)
    rows = len(result.trajectory["t"])
    assert rows == 1 + round(1.0 / 1e-4) > recording.CHUNK_SAMPLES
    assert (stream / "x.bin").stat().st_size == rows * scenario.worm.n * 2 * 8
    assert isinstance(result.trajectory["x"].base, np.memmap | np.ndarray)


def test_the_planar_loop_is_the_one_closed_loop():
    """A planar scenario builds the one ClosedLoop with the planar body's bundles, and the
    engines of the one factory."""
    scenario = mjworm.load_scenario("planar_worm", ["duration=1"])
    loop = ClosedLoop(scenario)
    assert loop.body.name == "planar" and loop.initial_positions().shape == (1, 10, 2)
    for backend in ("ode", "mujoco"):
        physics = make_physics(scenario, backend, loop.initial_positions())
        assert physics.x.shape == (1, 10, 2) and physics.ground_force.shape == (1, 10, 2)


def test_the_gaits_study_runs_planar_chains():
    """``mjworm gaits`` on a planar scenario steps planar chains (before, line worms): the row
    of the scenario's own gait is the speed of a planar run of that gait at f_max."""
    from mjworm.core import gait as gaits
    from mjworm.studies import gaits as study

    sc = mjworm.load_scenario("planar_worm", ["duration=8.0", "transition.gaits=[1, 5]"])
    window = 2.0
    rows = study.study_slope(sc, 30.0, "ode", window).rows
    assert [row["a"] for row in rows] == [1, 5]
    f_max = gaits.f_max(sc.worm.n, 1, sc.gait.epsilon, sc.worm.rest_length,
                        np.radians(30.0), sc.ramp.gravity)
    first = study.allowed_gaits(sc)[0]
    alone = simulate(mjworm.load_scenario("planar_worm", [
        "duration=8.0", f"gait.frequency={f_max!r}", f"gait.start={list(first.start)}",
        f'gait.direction="{first.direction}"']), "ode")
    t, x = alone.trajectory["t"], alone.trajectory["x"][:, :, 0].mean(axis=1)
    start = int(np.searchsorted(t, t[-1] - window - 1e-9))
    assert rows[0]["speed"] == pytest.approx((x[-1] - x[start]) / (t[-1] - t[start]),
                                             rel=1e-12)


def test_the_package_has_no_import_cycle():
    """No module of mjworm imports, directly or not, a module that imports it (before issue
    29 the line and planar videos imported each other)."""
    import grimp

    graph = grimp.build_graph("mjworm")
    cycles = [(module, imported) for module in sorted(graph.modules)
              for imported in graph.find_modules_directly_imported_by(module)
              if graph.chain_exists(importer=imported, imported=module)]
    assert not cycles

