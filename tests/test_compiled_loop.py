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


@pytest.mark.parametrize("backend", ["ode", "mujoco"])
def test_compiled_batch_equals_stepping(backend: str) -> None:
    """All 2N gaits of every a at their own f_max in one batch, as the ranking runs them."""
    from mjworm.core import gait as gaits

    sc = scenario.load("example1", ["duration=6.0", "worm.n=4", "gait.start=[1]"])
    family = [g for a in range(1, 4) for g in gaits.all_gaits(4, a)]
    results = []
    for hook in (None, lambda *args: None):
        loop = ClosedLoop(sc, family)
        physics = runner.make_physics(sc, backend, loop.initial_positions())
        recorder = recording.Recorder(50)
        stats = runner.run_loop(sc, physics, loop, recorder=recorder, on_step=hook)
        results.append((recorder.arrays(None), stats))
    (fused, fused_stats), (stepped, stepped_stats) = results
    assert fused["x"].shape[1] == len(family) == 24
    for key in fused:
        assert np.array_equal(fused[key], stepped[key]), key
    assert np.array_equal(fused_stats.max_spike_force, stepped_stats.max_spike_force)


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
