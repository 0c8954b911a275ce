"""The compiled closed loop (``physics.advance``) is the step-by-step loop, bitwise."""

from __future__ import annotations

import numpy as np
import pytest

from mjworm.core.loop import ClosedLoop
from mjworm.sim import recording, results, scenario
from mjworm.sim import run as runner

OVERRIDES = [
    "duration=12.0", "worm.n=5", "gait.a=2", "gait.start=[1,2]",
    "transition.actuator_limit=0.9", "ramp.changes=[{at_mean_distance=2.0,slope_deg=45.0}]",
    'integration.scheme="explicit"', "integration.dt=4e-4", "integration.record_dt=0.02",
]


def run(sc, backend: str, hook) -> tuple[dict, results.RunStats, ClosedLoop]:
    loop = ClosedLoop(sc)
    physics = runner.make_physics(sc, backend, loop.initial_positions())
    recorder = recording.Recorder(round(sc.integration.record_dt / sc.integration.dt))
    stats = runner.run_loop(sc, physics, loop, recorder=recorder, on_step=hook)
    return recorder.arrays(0), stats, loop


@pytest.mark.slow
@pytest.mark.parametrize("transition", [True, False])
@pytest.mark.parametrize("backend, mode", [("ode", "exact"), ("mujoco", "exact"),
                                           ("mujoco", "ratchet")])
def test_compiled_loop_equals_stepping_one_step_at_a_time(backend: str, mode: str,
                                                          transition: bool) -> None:
    """With saturation, a slope change and (or not) transitions in play."""
    sc = scenario.load("example1", [*OVERRIDES, f'spikes.mode="{mode}"',
                                    f"transition.enabled={str(transition).lower()}"])
    fused, fused_stats, fused_loop = run(sc, backend, None)
    stepped, stepped_stats, stepped_loop = run(sc, backend, lambda *args: None)
    assert len(fused_loop.slope_changes[0]) == 1
    assert (len(fused_loop.gait_changes[0]) > 1) == transition
    assert fused_loop.gait_changes == stepped_loop.gait_changes
    assert fused_loop.slope_changes == stepped_loop.slope_changes
    for key in fused:
        assert np.array_equal(fused[key], stepped[key]), key
    assert np.array_equal(fused_stats.max_spike_force, stepped_stats.max_spike_force)
    assert np.array_equal(fused_stats.max_abs_actuator_force,
                          stepped_stats.max_abs_actuator_force)
    assert np.array_equal(fused_stats.gain_max, stepped_stats.gain_max)


#: steps of the batch runs (6 s of the line worm's, 0.3 s of the planar worm's)
BATCH_STEPS = 6000


def batch_of_gaits(body) -> tuple:
    """(scenario, family): the body's case for BATCH_STEPS and 24 gaits (on the line worm of
    N = 4 all 2N of every a)."""
    from mjworm.core import gait as gaits

    sc = body.scenario(f"duration={BATCH_STEPS * body.dt!r}")
    family = [g for a in range(1, 4) for g in gaits.all_gaits(sc.worm.n, a)][:24]
    return sc, family


def run_batch(sc, backend: str, family, hook) -> tuple[dict, results.RunStats]:
    """The samples of every worm and the maxima of ``family``'s batch run by run_loop."""
    loop = ClosedLoop(sc, family)
    physics = runner.make_physics(sc, backend, loop.initial_positions())
    recorder = recording.Recorder(sc.integration.record_every)
    stats = runner.run_loop(sc, physics, loop, recorder=recorder, on_step=hook)
    return recorder.arrays(None), stats


@pytest.mark.parametrize("backend", ["ode", "mujoco"])
def test_compiled_batch_equals_stepping(body, backend: str) -> None:
    """The gaits at their own f_max in one batch, as the ranking runs them."""
    sc, family = batch_of_gaits(body)
    fused, fused_stats = run_batch(sc, backend, family, None)
    stepped, stepped_stats = run_batch(sc, backend, family, lambda *args: None)
    assert fused["x"].shape[1] == len(family) == 24
    for key in fused:
        assert np.array_equal(fused[key], stepped[key]), key
    for a, b in zip(fused_stats.maxima, stepped_stats.maxima, strict=True):
        assert np.array_equal(a, b)


@pytest.mark.parametrize("backend", ["ode", "mujoco"])
def test_a_worm_of_a_batch_is_the_lone_run_of_its_gait(body, backend: str) -> None:
    """The last worm of the batch of test_compiled_batch_equals_stepping, bitwise the run of
    its gait alone (simulate), and the first worm too, with the largest gain of its own run."""
    sc, family = batch_of_gaits(body)
    batch, stats = run_batch(sc, backend, family, None)
    for worm in (0, -1):
        gait = family[worm]
        alone = runner.simulate(scenario.load(sc.name, [
            *body.overrides, f"duration={sc.duration!r}", f"gait.a={gait.a}",
            f"gait.start={list(gait.start)}", f'gait.direction="{gait.direction}"']), backend)
        assert set(alone.trajectory) == set(batch)
        # MuJoCo draws a planar batch's chains side by side, in lanes 13.5 m apart: its
        # world coordinates round otherwise than a lone chain's, to 1e-16 relative
        lanes = body.body == "planar" and backend == "mujoco"
        for key, values in alone.trajectory.items():
            expected = batch[key] if key == "t" else batch[key][:, worm]
            if lanes:
                scale = max(1.0, float(np.max(np.abs(expected))))
                np.testing.assert_allclose(values, expected, rtol=0, atol=1e-12 * scale,
                                           err_msg=f"{worm} {key}")
            else:
                assert np.array_equal(values, expected), (worm, key)
        if lanes:
            assert alone.summary["gain_max"] == pytest.approx(float(stats.maxima.gain[worm]),
                                                              rel=1e-12)
        else:
            assert alone.summary["gain_max"] == float(stats.maxima.gain[worm])


def test_compiled_call_redispatches_when_an_argument_changes() -> None:
    """CompiledCall keeps numba's entry point only while the array arguments are the same
    objects and the others keep their Python types; anything else gives the right answer too."""
    import numba

    from mjworm.core.loop import CompiledCall

    @numba.njit
    def weighted(values, bundle, factor):
        return values.sum() * factor + bundle[0].sum() + bundle[1]

    call = CompiledCall(weighted)
    a, b = np.arange(3.0), np.ones(2)
    bundle = (np.full(2, 0.5), 2.0)
    assert call(a, bundle, 2) == weighted(a, bundle, 2) == 9.0
    assert call(a, bundle, 3) == 12.0  # same objects, same types: the kept entry point
    assert call._entry is not None
    assert call(b, bundle, 3) == 9.0  # another array: dispatched again
    assert call(b, bundle, 1.5) == 6.0  # a float instead of an int
    other = (np.full(2, 0.5, dtype=np.float32), 2.0)
    assert call(b, other, 1.5) == 6.0  # another bundle of other dtypes
    assert call(a.astype(np.int64), other, 1) == 6.0
