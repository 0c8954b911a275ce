"""The compiled pieces of a control step (``mjworm.suite.kernels``) against the numpy
expressions they stand for, bitwise, NaN included; and the flat observation behind the
dm-control observation and the Gymnasium one."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from mjworm import suite
from mjworm.core.loop import Maxima, interval_actuator_load
from mjworm.suite import kernels, worm
from mjworm.suite.gym import WormEnv

SHAPES = [(1, 2), (1, 10), (3, 7), (64, 10), (2, 129), (1, 300), (4, 1000)]


def bits(values) -> np.ndarray:
    return np.asarray(values, dtype=np.float64).view(np.uint64)


@pytest.mark.parametrize("shape", SHAPES)
def test_mean_positions_are_numpys_pairwise_mean(shape):
    x = np.random.default_rng(shape[1]).normal(-3.0, 5.0, shape)
    out = np.empty(shape[0])
    kernels.mean_positions_into(x, out)
    np.testing.assert_array_equal(bits(out), bits(x.sum(axis=1) / shape[1]))


def test_reward_matches_the_numpy_formula_bitwise_with_nan_and_bounds():
    rng = np.random.default_rng(0)
    speed = np.concatenate([rng.uniform(-1, 2, 500), [np.nan, 0.0, -0.0, np.inf, -np.inf]])
    spike = np.concatenate([rng.uniform(0, 200, 500), [120.0, np.nan, 50.0, 99.0, 0.0]])
    force = np.concatenate([rng.uniform(0, 200, 500), [80.0, 70.0, np.nan, 1e9, 0.0]])
    limits = {"reference_speed": 0.53, "spike_force_max": 100.0, "actuator_force_max": 90.0,
              "margin": 0.5}

    def unit(value):
        return np.minimum(np.maximum(value, 0.0), 1.0)

    expected = unit(speed / 0.53) * unit(1.0 - (spike / 100.0 - 1.0) / 0.5) \
        * unit(1.0 - (force / 90.0 - 1.0) / 0.5)
    np.testing.assert_array_equal(bits(worm.crawl_reward(speed, spike, force, **limits)),
                                  bits(expected))
    assert isinstance(worm.crawl_reward(0.25, 50.0, 45.0, **limits), float)


def test_rewards_of_a_batch_take_each_worms_peaks():
    rng = np.random.default_rng(1)
    x, before = rng.normal(size=(5, 10)), rng.normal(size=5)
    spike, actuator = rng.uniform(0, 150, (5, 10)), rng.uniform(0, 150, (5, 9))
    spike[2, 3] = np.nan
    out = np.empty(5)
    kernels.rewards_into(x, before, 0.02, spike, actuator, 0.5, 100.0, 90.0, 0.5, out)
    expected = worm.crawl_reward((x.sum(axis=1) / 10 - before) / 0.02, spike.max(axis=1),
                                 actuator.max(axis=1), reference_speed=0.5,
                                 spike_force_max=100.0, actuator_force_max=90.0)
    np.testing.assert_array_equal(bits(out), bits(expected))


@pytest.mark.parametrize("normalised", [True, False])
def test_physical_actions_clip_and_map_as_numpy(normalised):
    rng = np.random.default_rng(2)
    actions = rng.uniform(-3, 3, (50, 4))
    actions[0, 1] = np.nan
    low, high = np.array([-1.0, -2.0, 0.0, 1.0]), np.array([1.0, 2.0, 0.5, 9.0])
    centre, half = (high + low) / 2, (high - low) / 2
    out = np.empty_like(actions)
    kernels.physical_into(actions, low, high, centre, half, normalised, out)
    clipped = np.minimum(np.maximum(actions, low), high)
    np.testing.assert_array_equal(bits(out), bits(centre + half * clipped if normalised
                                                  else clipped))


def test_nearest_allowed_gait_takes_the_first_of_a_tie():
    allowed = np.array([1, 3, 5, 8])
    a = np.array([0.0, 1.4, 2.0, 2.01, 4.0, 6.5, 7.0, 20.0])
    np.testing.assert_array_equal(worm.nearest_allowed(allowed, a),
                                  [1, 1, 1, 3, 3, 5, 8, 8])


@pytest.mark.parametrize("task", ["example3", "gait"])
def test_observations_are_views_of_one_flat_row_in_spec_order(task):
    env = suite.load("worm", task, task_kwargs={"random": 0})
    env.reset()
    step = env.step(np.zeros(env.action_spec().shape))
    flat = env.task.flat_observation
    assert list(step.observation) == list(env.observation_spec())
    np.testing.assert_array_equal(
        np.concatenate([np.ravel(v) for v in step.observation.values()]), flat)
    assert all(np.shares_memory(v, flat) for v in step.observation.values())
    assert all(v.dtype == np.float64 and v.shape == s.shape and isinstance(v, np.ndarray)
               for v, s in zip(step.observation.values(), env.observation_spec().values(),
                               strict=True))
    batch = env.task.observe(env.physics.worms)
    for name, value in step.observation.items():
        np.testing.assert_array_equal(batch[name][0], value, err_msg=name)


def test_gymnasium_observation_is_the_flat_row_copied():
    env = WormEnv("gait")
    observation, _ = env.reset(seed=1)
    for _ in range(3):
        observation, *_ = env.step(env.action_space.sample())
        dm = env.time_step.observation
        np.testing.assert_array_equal(observation,
                                      np.concatenate([np.ravel(v) for v in dm.values()]))
        assert not np.shares_memory(observation, env.task.flat_observation)


def test_a_bad_action_is_still_named():
    env = suite.load("worm", "gait")
    env.reset()
    for bad, match in ((np.array([0.0, np.nan]), "finite"), (np.zeros(3), "shape"),
                       (np.array([1j, 0.0]), "real"), ([0.0, np.inf], "finite")):
        with pytest.raises(ValueError, match=match):
            env.step(bad)


def test_mean_positions_of_a_strided_view_are_numpys():
    x = np.random.default_rng(3).normal(size=(3, 40, 2))[:, :, 0]
    out = np.empty(3)
    kernels.mean_positions_into(x, out)
    np.testing.assert_array_equal(bits(out), bits(x.sum(axis=1) / 40))


@pytest.mark.parametrize("measure", ["peak", "mean"])
def test_gait_observations_are_the_loops_interval_state(measure):
    env = suite.load("worm", "gait", task_kwargs={
        "random": 0, "overrides": [f'transition.load_measure="{measure}"']})
    env.reset()
    actions = np.random.default_rng(4).uniform(-1, 1, (250, 2))
    actions[:, 1] = np.maximum(actions[:, 1], 0.5)  # fast enough for a few periods
    actions[100:, 0] = -1.0  # then the fastest gait, a = 1
    ends, gaits = 0, set()
    for action in actions:
        obs = env.step(action).observation
        worms = env.physics.worms
        loop = worms.loop
        last = (worms.clock + env.task.control_substeps - 1) * worms.dt
        loads = np.stack(loop.interval_load_arrays(), axis=1)[0]
        np.testing.assert_array_equal(bits(obs["interval_loads"]), bits(loads))
        held = loop.loads  # eq. 11 in numpy, as DESIGN.md reads it
        duration = held.interval_time[0]
        expected = (np.max(held.actuator_integral[0] / duration) if duration > 0 else 0.0) \
            if measure == "mean" else np.max(held.actuator_peak[0])
        assert bits(obs["interval_loads"][1]) == bits(np.float64(expected))
        assert obs["interval_ends"] == float(loop.reference.ended(last)[0])
        assert obs["gait"] == float(loop.gait_a[0]) and obs["interval"] == float(
            loop.reference.interval[0])
        assert obs["frequency"] == loop.frequency[0] and obs["gain"] == loop.gain[0]
        ends += int(obs["interval_ends"])
        gaits.add(float(obs["gait"]))
    assert ends >= 3 and len(gaits) >= 2  # the interval state moved


@given(st.lists(st.floats(allow_nan=True, allow_infinity=True, width=64), min_size=1,
                max_size=12),
       st.one_of(st.floats(min_value=-1.0, max_value=10.0), st.just(float("nan"))))
def test_interval_actuator_load_is_numpys_max(values, duration):
    """u_act of eq. 11: numpy's max of the peaks, or of the integrals over the duration (0
    before any step), NaN included."""
    def same(a: float, b: float) -> bool:  # equal, any NaN for a NaN
        # not bitwise: which of two equal zeros numpy's max returns (0.0 or -0.0) depends on
        # its reduction order (hypothesis found np.max([0.0, -0.0]) == -0.0)
        return bool(np.isnan(a) and np.isnan(b)) or a == b

    values = np.array(values)
    assert same(interval_actuator_load(values, values, duration, False), np.max(values))
    with np.errstate(all="ignore"):
        expected = np.max(values / duration) if duration > 0 else 0.0
    assert same(interval_actuator_load(values, values, duration, True), expected)


@pytest.mark.parametrize("failed", [False, True])
@pytest.mark.parametrize("bad_rows", [(), (1,), (0, 3)])
def test_step_outcome_is_the_numpy_episode_logic(failed, bad_rows):
    """The vector env's terminated, truncated, zeroed rewards and step counts, as numpy."""
    rng = np.random.default_rng(5)
    x, v = rng.normal(size=(5, 6)), rng.normal(size=(5, 6))
    for row, value in zip(bad_rows, (np.nan, np.inf), strict=False):
        (x if row % 2 else v)[row, 2] = value
    elapsed = np.array([0, 9, 10, 11, 3])
    rewards = rng.uniform(0, 1, 5)
    rewards[1] = np.nan  # a non-finite worm's reward
    bad = ~(np.isfinite(x).all(axis=1) & np.isfinite(v).all(axis=1))
    terminated_np = bad if (bad.any() or not failed) else np.ones(5, bool)
    rewards_np = np.where(terminated_np, 0.0, rewards)
    elapsed_np = elapsed + 1
    truncated_np = (elapsed_np >= 10.0) & ~terminated_np
    terminated, truncated = np.empty(5, bool), np.empty(5, bool)
    flags = kernels.step_outcome_into(x, v, failed, elapsed, 10.0, rewards, terminated,
                                      truncated)
    np.testing.assert_array_equal(terminated, terminated_np)
    np.testing.assert_array_equal(truncated, truncated_np)
    np.testing.assert_array_equal(bits(rewards), bits(rewards_np))
    np.testing.assert_array_equal(elapsed, elapsed_np)
    assert bool(flags & kernels.ANY_TERMINATED) == bool(terminated_np.any())
    assert bool(flags & kernels.ANY_DONE) == bool((terminated_np | truncated_np).any())


def test_info_arrays_are_numpys():
    rng = np.random.default_rng(6)
    steps, x, start = np.array([0, 7, 123456789]), rng.normal(size=(3, 10)), rng.normal(size=3)
    spike, actuator = rng.uniform(0, 150, (3, 10)), rng.uniform(0, 150, (3, 9))
    spike[1, 4] = np.nan
    before, episode_slip = x + rng.normal(scale=0.01, size=(3, 10)), rng.uniform(0, 1, (3, 10))
    out = np.empty((6, 3))
    peaks = Maxima(spike_force=spike, actuator_force=actuator, gain=np.zeros(3),
                   bending_torque=np.zeros((3, 0)))
    kernels.info_into(steps, 1e-3, x, start, peaks, before, episode_slip, out)
    expected = [steps * 1e-3, x.sum(axis=1) / 10 - start, spike.max(axis=1),
                actuator.max(axis=1), np.maximum(before - x, 0.0).max(axis=1),
                episode_slip.max(axis=1)]
    np.testing.assert_array_equal(bits(out), bits(np.array(expected)))


def test_gait_requests_are_the_nearest_allowed_gait_and_the_frequency():
    allowed = np.array([1, 3, 5, 8])
    physical = np.array([[0.0, 1.5], [2.0, 0.0], [2.01, 7.25], [7.0, 3.0], [20.0, 0.1]])
    requests = np.empty((5, 2))
    kernels.requests_into(allowed, physical, requests)
    np.testing.assert_array_equal(requests[:, 0], worm.nearest_allowed(allowed, physical[:, 0]))
    np.testing.assert_array_equal(bits(requests[:, 1]), bits(physical[:, 1]))


def test_a_gearbox_request_is_an_allowed_int_gait_and_a_float():
    env = suite.load("worm", "gait")
    env.reset()
    box = env.task.gearbox
    box.request(4.6, 2)
    assert box.requested_a == 5 and isinstance(box.requested_a, int)
    assert box.requested_frequency == 2.0 and isinstance(box.requested_frequency, float)
    env.step(np.array([-1.0, 0.5]))
    assert box.requested_a == min(env.task.allowed)
    assert np.shares_memory(box.requested, env.task.requests)
