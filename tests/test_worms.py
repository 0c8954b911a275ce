"""Resetting one worm of a batch: ClosedLoop.reset_worm, the engines' reset_worm and Worms.

Checked against independent runs: a worm reset inside a batch goes on exactly like the same
worm in a loop of its own, and the other worms of the batch do not notice.
"""

from __future__ import annotations

import numpy as np
import pytest

from mjworm.core.gait import default_gait
from mjworm.core.loop import ClosedLoop
from mjworm.sim.run import make_physics
from mjworm.sim.scenario import load
from mjworm.suite.worm import task_scenario
from mjworm.suite.worms import Worms


@pytest.fixture(scope="module")
def example3():
    return task_scenario("example3", n=6, overrides=["duration=2"])


def batch(scenario, backend, gaits, controlled=True):
    loop = ClosedLoop(scenario, gaits)
    worms = Worms(make_physics(scenario, backend, loop.initial_positions()), loop,
                  builtin_controller=controlled)
    return worms


def state_of(worms: Worms, worm: int) -> dict:
    loop, engine = worms.loop, worms.engine
    return {"x": engine.x[worm].copy(), "v": engine.v[worm].copy(),
            "gain": float(loop.gain[worm]), "frequency": float(loop.frequency[worm]),
            "a": int(loop.gait_a[worm]), "u": loop.actuator_force[worm].copy()}


@pytest.mark.parametrize("backend", ["ode", "mujoco"])
def test_a_worm_reset_at_t0_runs_as_a_worm_alone(example3, backend):
    """Reset worm 1 (moved start) after a stretch, with the clock back at 0: bitwise alone."""
    gaits = [default_gait(6, 2), default_gait(6, 3)]
    together = batch(example3, backend, gaits)
    together.step(700)
    x0 = -np.arange(6) * example3.worm.rest_length + np.linspace(0.0, 0.01, 6)
    together.clock = 0
    for worm in range(2):
        together.reset_worm(worm, x0 if worm == 1 else together.loop.initial_positions()[0])
    alone = batch(example3, backend, gaits[1:])
    alone.reset_worm(0, x0)
    for _ in range(9):
        together.step(111)
        alone.step(111)
    mine, theirs = state_of(together, 1), state_of(alone, 0)
    for key in mine:
        if backend == "ode":
            np.testing.assert_array_equal(mine[key], theirs[key], err_msg=key)
        else:  # one model of two chains against one of one: equal to rounding
            np.testing.assert_allclose(mine[key], theirs[key], rtol=1e-9, atol=1e-9,
                                       err_msg=key)
    assert together.loop.slope_deg[1] == example3.ramp.slope_deg
    assert together.loop.mean_start[1] == pytest.approx(np.mean(x0), abs=1e-15)


def test_resetting_one_worm_leaves_the_others_alone(example3):
    gaits = [default_gait(6, 2), default_gait(6, 3), default_gait(6, 1)]
    reference = batch(example3, "ode", gaits)
    other = batch(example3, "ode", gaits)
    for worms in (reference, other):
        worms.step(500)
    other.reset_worm(1, -np.arange(6) * example3.worm.rest_length)
    assert other.steps[1] == 0 and other.steps[0] == 500
    for worms in (reference, other):
        worms.step(900)
    for worm in (0, 2):
        for key, value in state_of(reference, worm).items():
            np.testing.assert_array_equal(value, state_of(other, worm)[key], err_msg=key)
    assert other.time()[1] == pytest.approx(900 * example3.integration.dt)


def test_a_worm_reset_later_counts_its_intervals_from_then(example3):
    """Reset at t > 0, a worm follows its lone twin up to the rounding of t - t0."""
    gaits = [default_gait(6, 2)]
    late = batch(example3, "ode", gaits)
    late.step(1234)
    late.reset_worm(0, -np.arange(6) * example3.worm.rest_length)
    fresh = batch(example3, "ode", gaits)
    for _ in range(6):
        late.step(250)
        fresh.step(250)
    np.testing.assert_allclose(late.engine.x[0], fresh.engine.x[0], rtol=0, atol=1e-9)
    assert late.loop.gait_changes[0][0]["t"] == pytest.approx(1234 * example3.integration.dt)
    assert late.loop.reference.interval[0] == fresh.loop.reference.interval[0]


def test_reset_worm_restores_the_slope_and_the_mujoco_ramp():
    sc = load("example3", ["duration=5", "ramp.changes=[{at_mean_distance=0.05, "
                           "slope_deg=60.0}]"])
    worms = batch(sc, "mujoco", [default_gait(sc.worm.n, 1)] * 2)
    model = worms.engine.model
    quat0 = model.body_quat.copy()
    worms.step(8000)
    assert list(worms.loop.slope_deg) == [60.0, 60.0]
    worms.reset_worm(0, worms.loop.initial_positions()[0], slope_deg=30.0)
    assert worms.loop.slope_deg[0] == 30.0 and worms.loop.slope_deg[1] == 60.0
    assert worms.loop.slope_changes[0] == [] and len(worms.loop.slope_changes[1]) == 1
    assert worms.engine.slope_rad[0] == pytest.approx(np.radians(30.0))
    ramp = worms.engine._ramp_ids[0]
    np.testing.assert_array_equal(model.body_quat[ramp], quat0[ramp])


def test_reset_worm_names_a_bad_index(example3):
    loop = ClosedLoop(example3)
    with pytest.raises(IndexError, match="worm = 3"):
        loop.reset_worm(3)


def test_sinusoid_reference_resets_too():
    sc = load("example1", ["duration=1", 'gait.reference="sinusoid"', "gait.frequency=0.5"])
    worms = batch(sc, "ode", [None, None])
    worms.step(400)
    worms.clock = 0
    worms.reset_worm(0, worms.loop.initial_positions()[0])
    worms.reset_worm(1, worms.loop.initial_positions()[0])
    worms.step(300)
    np.testing.assert_array_equal(worms.engine.x[0], worms.engine.x[1])
    alone = batch(sc, "ode", [None])
    alone.step(300)
    np.testing.assert_array_equal(worms.engine.x[0], alone.engine.x[0])


@pytest.mark.parametrize("backend", ["ode", "mujoco"])
def test_requested_gears_in_the_compiled_loop_equal_the_gearboxes_in_python(backend):
    """The gait task's interval ends run compiled (ClosedLoop.follow_requests); the same
    episodes with every interval end decided by the gearboxes in Python are bitwise equal."""
    from mjworm.suite.gym import WormVectorEnv

    envs = [WormVectorEnv(4, "gait", backend=backend, slope_deg=40.0) for _ in range(2)]
    envs[1].worms.loop.follow_requests(None)  # every interval end in Python
    python_ends = {}
    for which, env in enumerate(envs):
        loop = env.worms.loop
        calls = python_ends.setdefault(which, [0])

        def counted(worm, t, x=None, _original=loop._end_intervals, _calls=calls):
            _calls[0] += 1
            return _original(worm, t, x)

        loop._end_intervals = counted
    rng = np.random.default_rng(7)
    actions = rng.uniform(-1.0, 1.0, size=(400, *envs[0].action_space.shape))
    outputs = []
    for env in envs:
        observation, _ = env.reset(seed=3)
        steps = [observation]
        for action in actions:
            observation, reward, terminated, truncated, info = env.step(action)
            steps += [observation, reward, terminated, truncated, info["distance"]]
        outputs.append((steps, [list(c) for c in env.worms.loop.gait_changes],
                        env.worms.loop.frequency.copy()))
    (compiled, changes, frequency), (python, python_changes, python_frequency) = outputs
    for a, b in zip(compiled, python, strict=True):
        np.testing.assert_array_equal(a, b)
    assert changes == python_changes and (frequency == python_frequency).all()
    assert sum(len(c) for c in changes) > 4 + 2  # gear shifts happened (4 starting entries)
    assert python_ends[0][0] < python_ends[1][0] / 5  # compiled: Python only for the shifts
