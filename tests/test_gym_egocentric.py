"""The ``-v1`` observations (egocentric, with backward slip), the single environment on the
ODE engine, and the ground keyword with its slip in the observations and the info."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import mjworm  # noqa: F401 -- registers the ids
from mjworm.errors import ParameterError
from mjworm.suite.gym import WormEnv, WormVectorEnv

SHORT = {"time_limit": 0.3}  # s
COULOMB = {"model": "coulomb", "mu_forward": 0.1, "mu_backward": 3.0}


def episode(env, seed, actions):
    """Observations (T+1, D), rewards (T,) and infos of one episode of the given actions."""
    observation, info = env.reset(seed=seed)
    observations, rewards, infos = [observation], [], [info]
    for action in actions:
        observation, reward, terminated, truncated, info = env.step(action)
        observations.append(observation)
        rewards.append(reward)
        infos.append(info)
        if terminated or truncated:
            break
    return np.array(observations), np.array(rewards), infos


@pytest.mark.parametrize("task", ["example3", "gait"])
def test_v1_observes_the_v0_state_relative_to_the_centre_without_time(task):
    absolute = WormEnv(task, **SHORT)
    egocentric = WormEnv(task, egocentric=True, **SHORT)
    actions = np.random.default_rng(1).uniform(
        -1, 1, (12,) + absolute.action_space.shape).astype(np.float32)
    old, old_rewards, _ = episode(absolute, 7, actions)
    new, new_rewards, _ = episode(egocentric, 7, actions)
    np.testing.assert_array_equal(old_rewards, new_rewards)  # the same episode
    was, now = absolute.observation_slices, egocentric.observation_slices
    assert "time" not in now and "positions" not in now
    x = old[:, was["positions"]]
    np.testing.assert_allclose(new[:, now["relative_positions"]],
                               x - x.mean(axis=1, keepdims=True), atol=1e-12)
    for name in set(was) - {"time", "positions"}:
        np.testing.assert_array_equal(new[:, now[name]], old[:, was[name]], err_msg=name)
    np.testing.assert_array_equal(new[:, now["backward_slip"]], 0.0)  # ideal spikes
    if task == "gait":
        phase = new[:, now["interval_phase"]].ravel()
        assert np.all((0 <= phase) & (phase <= 1)) and np.any(np.diff(phase) > 0)


def test_v1_observation_does_not_change_when_the_worm_is_moved_along_the_ramp():
    env = WormVectorEnv(2, "gait", egocentric=True, exact_start=True, **SHORT)
    env.reset(seed=0)
    engine = env.worms.engine
    shift = 37.5  # m
    engine.x[1] = engine.x[0] + shift
    env.worms.x_before[1] = env.worms.x_before[0] + shift
    observation = env.task.observe_flat(env.worms)
    np.testing.assert_allclose(observation[1], observation[0], atol=1e-12)


@pytest.mark.parametrize("env_id", ["mjworm/WormGait-v0", "mjworm/WormGait-v1",
                                    "mjworm/WormExample1-v1"])
def test_single_env_on_the_ode_engine_passes_the_checker(env_id):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        env = gym.make(env_id, backend="ode", **SHORT)
    assert env.unwrapped.backend == "ode" and env.unwrapped.dm_env is None
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    assert all("infinity" in str(w.message) for w in caught), [str(w.message) for w in caught]


def test_single_env_on_the_ode_engine_runs_the_mujoco_episode():
    """The same seed and actions on both engines: the same episode to rounding, through the
    end of the episode (whose last observation is the episode's, not the next start's)."""
    ode, mujoco = (WormEnv("gait", backend=b, egocentric=True, **SHORT)
                   for b in ("ode", "mujoco"))
    actions = np.random.default_rng(3).uniform(-1, 1, (20, 2)).astype(np.float32)
    first, first_rewards, first_infos = episode(ode, 4, actions)
    second, second_rewards, second_infos = episode(mujoco, 4, actions)
    assert len(first) == len(second) == 16  # 0.3 s of 0.02 s, and the reset
    np.testing.assert_allclose(first, second, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(first_rewards, second_rewards, rtol=1e-9, atol=1e-12)
    for mine, theirs in zip(first_infos, second_infos, strict=True):
        assert mine.keys() == theirs.keys()
        assert mine["time"] == pytest.approx(theirs["time"])
    with pytest.raises(ParameterError, match="backend"):
        WormEnv("gait", backend="bullet")


def test_ground_keyword_and_overrides_give_the_friction_ground():
    by_keyword = WormEnv("gait", backend="ode", ground=COULOMB, **SHORT).scenario.ground
    by_overrides = WormEnv("gait", backend="ode", overrides=[
        'ground.model="coulomb"', "ground.mu_forward=0.1", "ground.mu_backward=3"],
        **SHORT).scenario.ground
    assert by_keyword == by_overrides and by_keyword.model == "coulomb"
    assert WormEnv("example1", ground="coulomb", **SHORT).scenario.ground.model == "coulomb"
    with pytest.raises(ParameterError, match="ground"):
        WormEnv("gait", ground=3.0)


def test_backward_slip_on_a_friction_ground_in_observation_and_info():
    """On Coulomb friction at 60 deg a fast gait slides back: the observed slip is each
    point's drop over the step (from the positions of the -v0 observations) and the info
    holds its largest value and the episode's largest drop below a point's highest position."""
    kwargs = {"ground": COULOMB, "slope_deg": 60.0, "exact_start": True, "time_limit": 4.0}
    slipping = WormEnv("gait", backend="ode", egocentric=True, **kwargs)
    absolute = WormEnv("gait", backend="ode", **kwargs)
    actions = np.tile(np.array([-1.0, 1.0], dtype=np.float32), (200, 1))  # a = 1, fastest
    new, _, infos = episode(slipping, 0, actions)
    old, _, _ = episode(absolute, 0, actions)
    x = old[:, absolute.observation_slices["positions"]]
    drop = np.maximum(x[:-1] - x[1:], 0.0)
    slip = new[1:, slipping.observation_slices["backward_slip"]]
    np.testing.assert_allclose(slip, drop, atol=1e-12)
    assert slip.max() > 1e-3  # m: it slides
    step_slip = np.array([info["backward_slip"] for info in infos[1:]])
    np.testing.assert_allclose(step_slip, drop.max(axis=1), atol=1e-12)
    highest = np.maximum.accumulate(x, axis=0)
    assert infos[-1]["max_backward_slip"] >= (highest - x).max() - 1e-12
    assert infos[-1]["max_backward_slip"] >= step_slip.max()
