"""The runner's stepping plan: which steps an on_step hook lets run compiled."""

from __future__ import annotations

import types

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mjworm import errors
from mjworm.core import gait
from mjworm.errors import ParameterError
from mjworm.sim import batch, scenario
from mjworm.sim import run as runner
from tests.bodies import BODIES


@settings(max_examples=300, deadline=None)
@given(dt=st.sampled_from([1e-4, 2e-4, 3e-4, 1e-3]), steps=st.integers(0, 400),
       t_first=st.floats(-0.1, 0.2), width=st.floats(-0.05, 0.2))
def test_hook_idle_steps_are_exactly_the_steps_inside_the_span(dt, steps, t_first, width):
    """Step s is idle iff t_first < (s + 1) dt < t_last; the idle steps are one block."""
    t_last = t_first + width
    hook = types.SimpleNamespace(idle_span=lambda: (t_first, t_last))
    first, end = runner.hook_idle_steps(hook, dt, steps)
    idle = [s for s in range(steps) if t_first < (s + 1) * dt < t_last]
    assert list(range(first, end)) == idle
    assert runner.hook_idle_steps(lambda *args: None, dt, steps) == (steps, steps)
    assert runner.hook_idle_steps(None, dt, steps) == (0, steps)


def test_run_batch_shards_cover_the_gaits_in_order(body):
    sc = body.scenario("duration=0.5")
    family = gait.all_gaits(sc.worm.n, 2)[:7]
    shards = batch.run_batch(sc, body.backend, family, threads=3)
    assert [len(s.gaits) for s in shards] == [2, 3, 2]
    assert [g for s in shards for g in s.gaits] == family
    single = batch.run_batch(sc, body.backend, family, threads=1)[0]
    gains = np.concatenate([s.loop.gain for s in shards])
    np.testing.assert_array_equal(gains, single.loop.gain)  # the worms are independent
    x = np.concatenate([s.physics.x for s in shards])
    np.testing.assert_array_equal(x, single.physics.x)
    # and each is the lone run of its gait: the last one's end
    last = family[-1]
    alone = runner.simulate(body.scenario("duration=0.5", f"gait.a={last.a}",
                                          f"gait.start={list(last.start)}",
                                          f'gait.direction="{last.direction}"'), body.backend)
    np.testing.assert_array_equal(x[-1], alone.trajectory["x"][-1])


@pytest.mark.parametrize("threads", [0, -1, 1.5, True])
def test_run_batch_refuses_a_bad_thread_count(threads):
    sc = scenario.load("example1", ["duration=0.1"])
    with pytest.raises(ParameterError, match="threads"):
        batch.run_batch(sc, "ode", gait.all_gaits(10, 1), threads=threads)


def test_a_failing_shard_stops_the_batch_with_its_error(body):
    """One shard's divergence is raised; the other shard is cancelled, not run to the end."""
    sc = body.scenario("duration=20")
    family = gait.all_gaits(sc.worm.n, 1)[:4]
    reached = []

    def make_hook(loop):
        shard = len(reached)
        reached.append(0.0)

        def hook(t, physics, loop_, spike, u):
            reached[shard] = t
            if shard == 0 and t > 0.05:
                physics.x[0, 0] = np.nan
        return hook

    with pytest.raises(errors.SimulationDiverged, match="position x is nan"):
        batch.run_batch(sc, body.backend, family, threads=2, make_hook=make_hook)
    assert len(reached) == 2
    assert 0.0 < reached[1] < sc.duration / 2  # cancelled at a progress report


class _PythonSampling:
    """An ``on_step`` hook that is never idle: every step returns to Python, and run_loop
    samples and checks there, as it did before the compiled loop sampled itself."""

    def __call__(self, t, physics, loop, spike_force, actuator_force) -> None:
        pass


PLANAR = BODIES["planar"]


@pytest.mark.parametrize("backend", ["ode", "mujoco"])
@pytest.mark.parametrize("name, overrides", [
    ("example1", ("duration=2.0",)),
    ("example1", ("duration=0.5", 'integration.scheme="explicit"', "integration.dt=2e-4")),
    # transitions, with slope changes soon after the start (at record steps and between them)
    ("example4", ("duration=3.0", "ramp.changes=[{at_mean_distance=0.05, slope_deg=60.0}, "
                  "{at_mean_distance=0.3, slope_deg=20.0}]")),
    (PLANAR.task, (*PLANAR.overrides, "duration=1.0")),
], ids=["implicit", "explicit", "transitions+slopes", "planar"])
def test_compiled_samples_equal_the_samples_taken_in_python(tmp_path, backend, name,
                                                            overrides):
    """The samples and checks the compiled loop makes (Samples) are bitwise those the
    runner takes in Python after each step, and the run's summary the same; both are the
    samples of :func:`simulate`."""
    sc = scenario.load(name, list(overrides))
    results = []
    for hook in (None, _PythonSampling()):
        loop = runner.ClosedLoop(sc)
        physics = runner.make_physics(sc, backend, loop.initial_positions())
        recorder = runner.Recorder(round(sc.integration.record_dt / sc.integration.dt),
                                   stream_dir=tmp_path / f"{hook is None}")
        stats = runner.run_loop(sc, physics, loop, recorder=recorder, on_step=hook)
        results.append((recorder.arrays(0), stats, loop.slope_changes[0]))
        recorder.close()
    (compiled, stats_c, slopes_c), (python, stats_p, slopes_p) = results
    assert len(compiled["t"]) == round(sc.duration / sc.integration.record_dt) + 1
    for key in compiled:
        assert np.array_equal(compiled[key], python[key]), key
    assert stats_c.steps == stats_p.steps and stats_c.t == stats_p.t
    assert stats_c.last_finite.t == stats_p.last_finite.t
    assert np.array_equal(stats_c.last_finite.x, stats_p.last_finite.x)
    for a, b in zip(stats_c.maxima, stats_p.maxima, strict=True):
        assert np.array_equal(a, b)
    assert slopes_c == slopes_p
    simulated = runner.simulate(sc, backend).trajectory
    assert set(simulated) == set(compiled)
    for key, values in simulated.items():
        assert np.array_equal(values, compiled[key]), key
    if name == "example4":
        assert len(slopes_c) == 2  # both changes happened inside the run
