"""The Gymnasium environments: registration, Gymnasium's own env checker, seeding, actions,
rendering, and the vector environment against single worms run alone."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import mjworm
from mjworm import _gymnasium, suite
from mjworm.errors import ParameterError
from mjworm.suite.gym import WormEnv, WormVectorEnv, gym_id

TASKS = list(suite.TASKS_BY_DOMAIN["worm"])  # the snake ids: tests/test_snake_suite.py
SHORT = {"time_limit": 0.3}  # s: short episodes (15 gait or 30 force control steps)


def test_import_mjworm_registers_two_versions_per_task():
    assert mjworm.__version__
    assert _gymnasium.TASKS == tuple(TASKS)
    ids = {gym_id(task) for task in TASKS}
    assert ids == {"mjworm/WormExample1-v0", "mjworm/WormExample2-v0", "mjworm/WormExample3-v0",
                   "mjworm/WormExample4-v0", "mjworm/WormExample5-v0", "mjworm/WormGait-v0"}
    egocentric = {gym_id(task, 1) for task in TASKS}
    assert egocentric == {i.replace("-v0", "-v1") for i in ids}
    assert ids | egocentric <= set(gym.envs.registry)
    for env_id in egocentric:
        assert gym.envs.registry[env_id].kwargs["egocentric"] is True
    with pytest.raises(ValueError, match="version = 2"):
        gym_id("gait", 2)


def test_make_passes_task_keywords():
    env = gym.make("mjworm/WormGait-v0", n=7, slope_deg=40, overrides=["duration=3"])
    sc = env.unwrapped.scenario
    assert sc.worm.n == 7 and sc.ramp.slope_deg == 40.0 and sc.duration == 3.0
    assert env.observation_space.shape == (sum(
        s.stop - s.start for s in env.unwrapped.observation_slices.values()),)
    with pytest.raises(ParameterError, match="n = 1"):
        gym.make("mjworm/WormExample1-v0", n=1)


@pytest.mark.parametrize("version", [0, 1])
@pytest.mark.parametrize("task", TASKS)
def test_gymnasium_env_checker_passes(task, version):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # "-v0 is out of date"
        env = gym.make(gym_id(task, version), **SHORT)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    messages = [str(w.message) for w in caught]
    assert all("infinity" in m for m in messages), messages


def test_gymnasium_env_checker_passes_with_rendering():
    env = gym.make("mjworm/WormExample1-v0", render_mode="rgb_array", width=160, height=96,
                   **SHORT)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    assert all("infinity" in str(w.message) for w in caught)


def test_render_rgb_array_headless_follows_the_worm():
    env = WormEnv("gait", render_mode="rgb_array", width=160, height=96, **SHORT)
    env.reset(seed=0)
    first = env.render()
    assert first.shape == (96, 160, 3) and first.dtype == np.uint8 and first.std() > 5
    for _ in range(10):
        env.step(np.array([1.0, 1.0], dtype=np.float32))
    assert not np.array_equal(env.render(), first)
    env.close()
    with pytest.warns(UserWarning, match="without specifying any render mode"):
        assert WormEnv("gait").render() is None


@pytest.mark.parametrize("task", ["example3", "gait"])
def test_reset_with_a_seed_is_deterministic(task):
    env = WormEnv(task, **SHORT)
    actions = np.random.default_rng(0).uniform(-1, 1, (12,) + env.action_space.shape)

    def episode(seed):
        observations = [env.reset(seed=seed)[0]]
        rewards = []
        for action in actions:
            observation, reward, *_ = env.step(action.astype(np.float32))
            observations.append(observation)
            rewards.append(reward)
        return np.array(observations), rewards

    first, again, other = episode(3), episode(3), episode(4)
    np.testing.assert_array_equal(first[0], again[0])
    assert first[1] == again[1]
    assert not np.array_equal(first[0][0], other[0][0])


def test_actions_are_normalised_and_the_physical_action_is_reported():
    env = WormEnv("example1", **SHORT)
    assert np.all(env.action_space.low == -1) and np.all(env.action_space.high == 1)
    bound = env.physical_action_space.high
    assert np.all(bound == 2 * env.scenario.transition.actuator_force_max)  # N
    env.reset(seed=0)
    action = np.linspace(-1.5, 1.5, env.action_space.shape[0]).astype(np.float32)
    *_, info = env.step(action)
    np.testing.assert_allclose(info["physical_action"], bound * np.clip(action, -1, 1))
    np.testing.assert_allclose(env.dm_env.physics.actuator_forces(), info["physical_action"])
    physical = WormEnv("example1", physical_actions=True, **SHORT)
    assert np.all(physical.action_space.high == bound)


def test_gait_actions_map_onto_a_and_frequency():
    env = WormEnv("gait", **SHORT)
    low, high = env.physical_action_space.low, env.physical_action_space.high
    assert low[0] == min(env.task.allowed) and high[0] == max(env.task.allowed)
    assert low[1] == 0.0 and high[1] == env.task.frequency_max
    env.reset(seed=0)
    *_, info = env.step(np.array([-1.0, 1.0], dtype=np.float32))
    np.testing.assert_allclose(info["physical_action"], [low[0], high[1]])


def test_episodes_end_by_truncation_at_the_time_limit():
    env = WormEnv("gait", **SHORT)
    env.reset(seed=1)
    steps, done = 0, False
    while not done:
        _, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert 0.0 <= reward <= 1.0 and not terminated
        steps, done = steps + 1, truncated
    assert steps == round(0.3 / env.dm_env.control_timestep())
    assert info["time"] == pytest.approx(0.3)


# -- the vector environment ---------------------------------------------------------------

def rollout(env, seed, actions):
    """Observations, rewards, dones of each step (actions (T, B, A)); one reset first."""
    observation, _ = env.reset(seed=seed)
    observations, rewards, dones = [observation], [], []
    for action in actions:
        observation, reward, terminated, truncated, _ = env.step(action)
        observations.append(observation)
        rewards.append(reward)
        dones.append(terminated | truncated)
    return np.array(observations), np.array(rewards), np.array(dones)


@pytest.mark.parametrize("task", ["example3", "gait"])
def test_each_worm_of_the_vector_env_equals_its_seed_run_alone_ode(task):
    """Three worms in one batch, through two autoresets, against each worm's seed alone."""
    worms, steps = 3, 2 * round(0.3 / (0.02 if task == "gait" else 0.01)) + 4
    together = WormVectorEnv(worms, task, backend="ode", **SHORT)
    actions = np.random.default_rng(5).uniform(
        -1, 1, (steps,) + together.action_space.shape).astype(np.float32)
    batch = rollout(together, 10, actions)
    assert batch[2].sum(axis=0).tolist() == [2] * worms  # two episodes ended for each worm
    for worm in range(worms):
        alone = rollout(WormVectorEnv(1, task, backend="ode", **SHORT), 10 + worm,
                        actions[:, worm:worm + 1])
        for mine, theirs in zip(batch, alone, strict=True):
            np.testing.assert_array_equal(mine[:, worm], theirs[:, 0])


def test_each_worm_of_the_mujoco_vector_env_equals_the_single_env():
    worms, steps = 2, 20
    together = WormVectorEnv(worms, "gait", backend="mujoco", **SHORT)
    actions = np.random.default_rng(6).uniform(
        -1, 1, (steps,) + together.action_space.shape).astype(np.float32)
    observations, rewards, dones = rollout(together, 20, actions)
    for worm in range(worms):
        single = WormEnv("gait", **SHORT)
        mine = [single.reset(seed=20 + worm)[0]]
        theirs_rewards = []
        for action in actions[:, worm]:
            observation, reward, terminated, truncated, _ = single.step(action)
            if terminated or truncated:  # the vector env shows the next start instead
                break
            mine.append(observation)
            theirs_rewards.append(reward)
        count = len(mine)
        np.testing.assert_allclose(observations[:count, worm], np.array(mine), rtol=1e-9,
                                   atol=1e-9)
        np.testing.assert_allclose(rewards[:count - 1, worm], theirs_rewards, rtol=1e-9,
                                   atol=1e-12)


def test_vector_env_resets_in_the_same_step_and_keeps_the_final_observation():
    env = WormVectorEnv(2, "example1", backend="ode", **SHORT)
    observation, _ = env.reset(seed=0)
    time_slice = env.observation_slices["time"]
    action = np.zeros(env.action_space.shape, dtype=np.float32)
    for step in range(1, 31):
        previous = observation
        observation, reward, terminated, truncated, info = env.step(action)
        assert not terminated.any()
        if step < 30:
            assert not truncated.any() and "final_obs" not in info
    assert truncated.all()
    assert info["final_obs"][:, time_slice].ravel() == pytest.approx([0.3, 0.3])
    assert observation[:, time_slice].ravel().tolist() == [0.0, 0.0]
    assert not np.array_equal(info["final_obs"], previous)


def test_make_vec_builds_the_vector_env_on_either_backend():
    for backend in ("ode", "mujoco"):
        envs = gym.make_vec("mjworm/WormExample3-v0", num_envs=3,
                            vectorization_mode="vector_entry_point", backend=backend, **SHORT)
        observation, _ = envs.reset(seed=0)
        assert observation.shape == (3,) + envs.single_observation_space.shape
        assert envs.single_observation_space.contains(observation[0])
        observation, reward, *_ = envs.step(envs.action_space.sample())
        assert reward.shape == (3,) and np.all((0 <= reward) & (reward <= 1))
        assert envs.unwrapped.worms.engine.__class__.__name__.lower().startswith(
            "ode" if backend == "ode" else "mujoco")


def test_vector_env_partial_reset_and_bad_input():
    env = WormVectorEnv(3, "gait", backend="ode", **SHORT)
    env.reset(seed=0)
    for _ in range(5):
        env.step(np.zeros(env.action_space.shape, dtype=np.float32))
    observation, _ = env.reset(options={"reset_mask": [False, True, False]})
    times = observation[:, env.observation_slices["time"]].ravel()
    assert times[1] == 0.0 and times[0] == times[2] == pytest.approx(0.1)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros((2, 2)))
    with pytest.raises(ValueError, match="finite"):
        env.step(np.full(env.action_space.shape, np.nan))
    with pytest.raises(ParameterError, match="num_envs"):
        WormVectorEnv(0, "gait")
    with pytest.raises(ParameterError, match="seed"):
        env.reset(seed=[1, 2])


def test_environment_bench_timers_and_table():
    from mjworm.suite import speed

    assert speed.gym_timer(WormVectorEnv(2, "gait", **SHORT), 3)() > 0
    assert speed.gym_timer(WormEnv("example1", **SHORT), 3)() > 0
    results = {"measurements": {"env": {"unit": "physics steps", "rate": 1.5e5,
                                        "best_s": 1.0, "seconds": [1.0]}},
               "control_steps_per_s": {"env": 3000.0}, "ratios": {"env / runner": 0.98}}
    table = speed.format_environments(results)
    assert "150,000  physics steps/s" in table and "0.98" in table


def test_vector_env_renders_one_frame_per_worm():
    env = WormVectorEnv(2, "example3", render_mode="rgb_array", width=64, height=48, **SHORT)
    env.reset(seed=0)
    frames = env.render()
    assert len(frames) == 2 and all(f.shape == (48, 64, 3) for f in frames)
    env.close()
    with pytest.warns(UserWarning, match="without specifying any render mode"):
        assert WormVectorEnv(1, "example3", **SHORT).render() is None
