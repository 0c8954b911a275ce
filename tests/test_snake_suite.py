"""The snake domain (``mjworm.suite.snake``) and its Gymnasium ids: specs, reset and step,
rewards in [0, 1], seeding, the two engines against each other, the display model, Gymnasium's
env checker, and behaviour: a travelling wave crawls forward (zero torques do not, the
reversed wave backs off), and a policy steering by the target observation reaches the target.

dm_control's own suite test also runs on both tasks (``tests/test_dm_control_suite.py``).
"""

from __future__ import annotations

import math
import warnings

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from dm_control.rl import control
from gymnasium.utils.env_checker import check_env

import mjworm  # noqa: F401 -- registers the ids
from mjworm import _gymnasium, suite
from mjworm.engines.mujoco.planar import point_positions
from mjworm.errors import ParameterError
from mjworm.suite import snake
from mjworm.suite.gym import SnakeEnv, gym_id

TASKS = ("crawl", "reach")
BACKENDS = ("mujoco", "ode")
N = 21  # points of the elastica snake
AMPLITUDE = 3.5e-3  # N m, of the travelling wave (PyElastica's torques: 2.6e-3 to 4.2e-3)
FREQUENCY = 0.5  # Hz


def wave_action(t: float, n: int = N, amplitude: float = AMPLITUDE, *, ramp: bool = False,
                direction: int = 1) -> np.ndarray:
    """The normalised travelling-wave torques ``-A sin(2 pi f t - 2 pi s_i)`` (s_i = i/(N-1);
    ``direction=-1``: the wave running the other way; ``ramp``: its amplitude ramped up over
    the first period, as PyElastica's muscle torques)."""
    arc = np.arange(1, n - 1) / (n - 1)
    scale = min(1.0, t * FREQUENCY) if ramp else 1.0
    torque = -amplitude * scale * np.sin(2 * np.pi * FREQUENCY * t - direction * 2 * np.pi * arc)
    return torque / snake.TORQUE_BOUND


def episode(env, policy, steps: int | None = None):
    """Observations, rewards and the last time step of an episode of ``policy(time_step, t)``."""
    time_step = env.reset()
    observations, rewards = [time_step.observation], []
    while not time_step.last() and (steps is None or len(rewards) < steps):
        time_step = env.step(policy(time_step, env.physics.time()))
        observations.append(time_step.observation)
        rewards.append(time_step.reward)
    return observations, np.array(rewards), time_step


def random_policy(seed: int, size: int = N - 2):
    random = np.random.RandomState(seed)
    return lambda time_step, t: random.uniform(-1, 1, size)


# -- the registry and the specs -------------------------------------------------------------

def test_registry_and_ids():
    assert suite.TASKS_BY_DOMAIN["snake"] == TASKS == _gymnasium.SNAKE_TASKS
    assert {("snake", t) for t in TASKS} <= set(suite.BENCHMARKING)
    assert [gym_id(t) for t in TASKS] == ["mjworm/SnakeCrawl-v0", "mjworm/SnakeReach-v0"]
    assert gym_id("crawl", 0, "snake") == "mjworm/SnakeCrawl-v0"
    assert gym_id("gait", 1) == "mjworm/WormGait-v1"  # the worm's ids as they were
    for env_id in ("mjworm/SnakeCrawl-v0", "mjworm/SnakeReach-v0"):
        assert gym.envs.registry[env_id].entry_point == "mjworm.suite.gym:SnakeEnv"
    with pytest.raises(ValueError, match="version = 1"):
        gym_id("crawl", 1)
    with pytest.raises(ValueError, match="domain"):
        gym_id("crawl", 0, "fish")


@pytest.mark.parametrize("task", TASKS)
def test_specs_of_the_elastica_snake(task):
    env = suite.load("snake", task)
    spec = env.observation_spec()
    shapes = {"positions": (N, 2), "velocities": (N, 2), "bending_angles": (N - 2,),
              "bending_rates": (N - 2,), "com_velocity": (2,)}
    if task == "reach":
        shapes["target"] = (2,)
    assert {k: s.shape for k, s in spec.items()} == shapes
    assert all(s.dtype == np.float64 for s in spec.values())
    action = env.action_spec()
    assert action.shape == (N - 2,) and np.all(action.minimum == -1) and np.all(action.maximum == 1)
    physical = env.task.physical_action_spec()
    assert np.all(physical.maximum == snake.TORQUE_BOUND) and np.all(physical.minimum == -5e-3)
    assert env.control_timestep() == pytest.approx(0.02)
    sc = env.task.scenario
    assert sc.worm.body == "planar" and not sc.controller.enabled
    assert sc.gait.reference == "serpenoid"
    assert sc.worm.bending_damping == pytest.approx(snake.critical_bending_damping(sc))
    model = env.physics.model
    cameras = {model.id2name(i, "camera") for i in range(model.ncam)}
    assert {"top", "side", "overview"} <= cameras
    assert (model.nsite and mujoco.mj_name2id(model.ptr, mujoco.mjtObj.mjOBJ_SITE, "target")
            >= 0) == (task == "reach")


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("task", TASKS)
def test_reset_and_steps_match_the_spec_with_rewards_in_the_unit_interval(task, backend):
    env = suite.load("snake", task, task_kwargs={"random": 0, "backend": backend})
    spec = env.observation_spec()
    observations, rewards, _ = episode(env, random_policy(1), steps=30)
    for observation in observations:
        assert list(observation) == list(spec)
        for name, array_spec in spec.items():
            array_spec.validate(observation[name])
            assert np.all(np.isfinite(observation[name])), name
    assert np.all((0 <= rewards) & (rewards <= 1)) and len(rewards) == 30
    assert env.physics.time() == pytest.approx(30 * 0.02)
    np.testing.assert_allclose(observations[-1]["positions"].mean(axis=0), 0, atol=1e-15)


def test_n_resizes_the_rod_and_the_action_bound_and_axial_forces_are_options():
    env = suite.load("snake", "crawl", task_kwargs={
        "n": 11, "torque_bound": 2e-3, "axial_force_bound": 0.1, "backend": "ode"})
    sc, big = env.task.scenario, snake.snake_scenario()
    assert sc.worm.n == 11
    assert sc.worm.n * sc.worm.mass == pytest.approx(big.worm.n * big.worm.mass)  # kg, the rod
    assert 10 * sc.worm.rest_length == pytest.approx(20 * big.worm.rest_length)
    physical = env.task.physical_action_spec()
    assert physical.shape == (9 + 10,)
    np.testing.assert_array_equal(physical.maximum, [2e-3] * 9 + [0.1] * 10)
    env.reset()
    action = np.linspace(-1.5, 1.5, 19)
    env.step(action)
    np.testing.assert_allclose(env.physics.bending_torques(), 2e-3 * np.clip(action[:9], -1, 1))
    np.testing.assert_allclose(env.physics.axial_forces(), 0.1 * np.clip(action[9:], -1, 1))
    np.testing.assert_allclose(env.physics.data.ctrl, -np.concatenate(
        [env.physics.axial_forces(), env.physics.bending_torques()]))  # the motors' sign
    assert env.observation_spec()["positions"].shape == (11, 2)


def test_bad_inputs_are_named():
    with pytest.raises(ParameterError, match="backend"):
        suite.load("snake", "crawl", task_kwargs={"backend": "bullet"})
    with pytest.raises(ParameterError, match="controller.enabled"):
        suite.load("snake", "crawl", task_kwargs={"overrides": ["controller.enabled=true"]})
    with pytest.raises(ParameterError, match="gait.reference"):
        suite.load("snake", "crawl",
                   task_kwargs={"overrides": ['gait.reference="muscle_torque"']})
    with pytest.raises(ParameterError, match="planar"):
        suite.load("snake", "crawl", task_kwargs={"scenario": "example1"})
    with pytest.raises(ParameterError, match="n = 2"):
        suite.load("snake", "crawl", task_kwargs={"n": 2})
    with pytest.raises(ParameterError, match="torque_bound"):
        suite.load("snake", "crawl", task_kwargs={"torque_bound": -1.0})
    with pytest.raises(ParameterError, match="worm.bending_damping"):
        suite.load("snake", "crawl", task_kwargs={"bending_damping": 1.0})
    with pytest.raises(ParameterError, match="time_limit"):
        suite.load("snake", "reach", task_kwargs={"time_limit": 0})


# -- seeding, the engines, the display ------------------------------------------------------

@pytest.mark.parametrize("task", TASKS)
def test_a_seed_repeats_the_episode_and_another_seed_starts_elsewhere(task):
    def run(seed):
        env = suite.load("snake", task, task_kwargs={"random": seed, "backend": "ode"})
        return episode(env, random_policy(7), steps=15)

    (first, first_rewards, _), (again, again_rewards, _) = run(3), run(3)
    np.testing.assert_array_equal(first_rewards, again_rewards)
    for mine, theirs in zip(first, again, strict=True):
        for name in mine:
            np.testing.assert_array_equal(mine[name], theirs[name])
    other, _, _ = run(4)
    assert not np.array_equal(first[0]["bending_angles"], other[0]["bending_angles"])
    assert np.abs(first[0]["bending_angles"]).max() <= snake.START_NOISE
    if task == "reach":
        assert not np.array_equal(first[0]["target"], other[0]["target"])


@pytest.mark.parametrize("task", TASKS)
def test_both_engines_run_the_same_episode(task):
    """The ramped travelling wave (smooth torques) over 25 control steps: the MuJoCo and the
    ODE engine agree to a few micrometres. (Abrupt torques ring the stiff bending modes,
    whose discretisations differ: with random actions the velocities differ by percents.)"""
    runs = [episode(suite.load("snake", task, task_kwargs={"random": 4, "backend": b}),
                    lambda _, t: wave_action(t, ramp=True), steps=25) for b in BACKENDS]
    (mine, mine_rewards, _), (theirs, theirs_rewards, _) = runs
    tolerance = {"positions": 1e-5, "velocities": 5e-4, "bending_angles": 5e-5,
                 "bending_rates": 5e-3, "com_velocity": 2e-4, "target": 1e-5}
    for a, b in zip(mine, theirs, strict=True):
        for name in a:
            np.testing.assert_allclose(a[name], b[name], rtol=0, atol=tolerance[name],
                                       err_msg=name)
    np.testing.assert_allclose(mine_rewards, theirs_rewards, rtol=0, atol=1e-2)


@pytest.mark.parametrize("backend", BACKENDS)
def test_the_display_model_shows_the_engines_chain_and_renders(backend):
    env = suite.load("snake", "reach", task_kwargs={"random": 2, "backend": backend})
    episode(env, lambda _, t: wave_action(t), steps=40)
    physics = env.physics
    shown = point_positions(physics.model.ptr, physics.data.ptr, N)
    np.testing.assert_allclose(shown, physics.positions(), rtol=0, atol=1e-12)
    site = mujoco.mj_name2id(physics.model.ptr, mujoco.mjtObj.mjOBJ_SITE, "target")
    np.testing.assert_allclose(physics.data.site_xpos[site][:2], env.task.target)
    assert physics.data.time == physics.time() == pytest.approx(0.8)
    frame = physics.render(96, 128, camera_id="top")
    assert frame.shape == (96, 128, 3) and frame.std() > 5
    with pytest.raises(NotImplementedError, match="cannot be copied"):
        physics.copy()


def test_observations_are_egocentric():
    """The chain moved and the target with it: the same observation."""
    env = suite.load("snake", "reach", task_kwargs={"random": 5, "backend": "ode"})
    env.reset()
    physics, task = env.physics, env.task
    x0 = physics.positions()
    first = task.get_observation(physics)
    shift = np.array([3.0, -2.0])  # m
    physics.start_at(x0 + shift)
    task.target = task.target + shift
    moved = task.get_observation(physics)
    for name in first:
        np.testing.assert_allclose(moved[name], first[name], rtol=0, atol=1e-12, err_msg=name)
    np.testing.assert_allclose(first["target"], task.target - shift - x0.mean(axis=0),
                               atol=1e-15)


# -- rewards ----------------------------------------------------------------------------------

def test_crawl_reward_is_the_forward_speed_against_the_reference_times_the_control_cost():
    env = suite.load("snake", "crawl", task_kwargs={"random": 0, "backend": "ode"})
    env.reset()
    for t in range(60):
        action = wave_action(t * 0.02)
        step = env.step(action)
    speed = env.physics.step_displacement()[0] / 0.02
    expected = min(1.0, max(0.0, speed / 0.03)) * (1 - 0.1 * np.mean(action ** 2))
    assert step.reward == pytest.approx(expected, rel=1e-12)
    assert 0 < step.reward < 1


def test_reach_reward_saturates_at_the_target_and_can_end_the_episode():
    env = suite.load("snake", "reach", task_kwargs={"random": 1, "backend": "ode",
                                                     "terminate_at_target": True})
    step = env.reset()
    task, physics = env.task, env.physics
    radius, margin = 0.2 * 0.35, 3 * 0.35  # m
    assert task.target_radius == pytest.approx(radius) and task.margin == pytest.approx(margin)
    distance = np.linalg.norm(step.observation["target"])
    assert 0.35 - 1e-9 <= distance <= 2.5 * 0.35 + 1e-9
    assert task.get_reward(physics) == pytest.approx(1 - (distance - radius) / margin)
    step = env.step(np.zeros(N - 2))
    assert step.mid()
    task.target = physics.centre_of_mass() + [0.5 * radius, 0.0]  # as if it had got there
    assert task.get_reward(physics) == 1.0
    step = env.step(np.zeros(N - 2))
    assert step.last() and step.discount == 0.0 and step.reward == 1.0


# -- behaviour --------------------------------------------------------------------------------

def test_a_travelling_wave_crawls_forward_and_earns_the_reward():
    """The travelling wave (A = 3.5e-3 N m, 0.5 Hz, one body length) against zero torques and
    the wave running the other way, 10 s on the ODE engine."""
    results = {}
    for name, policy in (("wave", lambda _, t: wave_action(t)),
                         ("zero", lambda _, t: np.zeros(N - 2)),
                         ("reversed", lambda _, t: wave_action(t, direction=-1))):
        env = suite.load("snake", "crawl", task_kwargs={"random": 0, "backend": "ode",
                                                         "time_limit": 10.0})
        _, rewards, _ = episode(env, policy)
        assert len(rewards) == 500
        results[name] = (rewards.mean(), env.physics.displacement()[0])
    wave, zero, reversed_wave = results.values()
    assert wave[1] > 0.15  # m in 10 s, 0.025 m/s (PyElastica's snake: 0.028 m/s)
    assert abs(zero[1]) < 1e-4 and zero[0] < 1e-3
    assert reversed_wave[1] < 0
    assert wave[0] > 0.5 > 0.1 > reversed_wave[0] > zero[0]


def steering_policy(gain: float):
    """The ramped travelling wave plus a torque bias that turns the body towards the target:
    the bearing of the ``target`` observation against the body's heading (tail to head)."""
    def policy(time_step, t):
        observation = time_step.observation
        body = observation["positions"][0] - observation["positions"][-1]
        target = observation["target"]
        error = math.remainder(math.atan2(target[1], target[0])
                               - math.atan2(body[1], body[0]), 2 * math.pi)
        # a negative torque bends the chain to the left (towards theta = -tau / k_b > 0)
        return np.clip(wave_action(t, ramp=True) - np.clip(gain * error, -0.3, 0.3), -1, 1)
    return policy


@pytest.mark.parametrize("seed", [0, 3])  # targets 57 deg to the left, 26 deg to the right
def test_steering_by_the_target_observation_reaches_the_target(seed):
    def run(gain):
        env = suite.load("snake", "reach", task_kwargs={"random": seed, "backend": "ode",
                                                         "time_limit": 30.0})
        _, rewards, _ = episode(env, steering_policy(gain))
        return rewards.mean(), env.task.target_distance_of(env.physics), env.task

    steered, distance, task = run(0.5)
    straight, straight_distance, _ = run(0.0)
    assert distance < task.target_radius < straight_distance
    assert steered > straight + 0.05


# -- Gymnasium --------------------------------------------------------------------------------

@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("task", TASKS)
def test_gymnasium_env_checker_passes(task, backend):
    env = gym.make(gym_id(task), backend=backend, time_limit=0.4)
    assert env.unwrapped.dm_env.physics.engine.__class__.__name__.lower().startswith(
        "planar" + backend)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    assert all("infinity" in str(w.message) for w in caught), [str(w.message) for w in caught]


def test_gymnasium_env_checker_passes_with_rendering():
    env = gym.make("mjworm/SnakeReach-v0", render_mode="rgb_array", width=96, height=64,
                   backend="ode", time_limit=0.4)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    assert all("infinity" in str(w.message) for w in caught)
    env.reset(seed=0)
    assert env.render().shape == (64, 96, 3)
    env.close()
    with pytest.warns(UserWarning, match="without specifying any render mode"):
        assert SnakeEnv("crawl", backend="ode").render() is None


def test_gymnasium_episode_info_and_truncation():
    env = SnakeEnv("reach", backend="ode", time_limit=0.2)
    observation, info = env.reset(seed=0)
    target = observation[env.observation_slices["target"]]
    assert info["target_distance"] == pytest.approx(np.linalg.norm(target))
    assert np.all(env.action_space.low == -1) and env.action_space.dtype == np.float32
    done, steps = False, 0
    while not done:
        observation, reward, terminated, truncated, info = env.step(
            np.full(N - 2, 2.0, dtype=np.float32))
        assert 0 <= reward <= 1 and not terminated
        done, steps = truncated, steps + 1
    assert steps == 10 and info["time"] == pytest.approx(0.2)
    np.testing.assert_allclose(info["physical_action"], snake.TORQUE_BOUND)  # clipped
    with pytest.raises(gym.error.ResetNeeded):
        env.step(np.zeros(N - 2, dtype=np.float32))


def test_gymnasium_ends_a_failing_physics_step_as_terminated():
    """Without the bending damping random torques tear the chain apart; MuJoCo warns."""
    env = SnakeEnv("crawl", overrides=["worm.bending_damping=0"], time_limit=2.0)
    env.reset(seed=0)
    random = np.random.RandomState(0)
    for _ in range(100):
        _, reward, terminated, truncated, info = env.step(
            random.uniform(-1, 1, N - 2).astype(np.float32))
        if terminated:
            break
    assert terminated and not truncated and reward == 0.0
    assert "MuJoCo warning" in info["diverged"]
    with pytest.raises(gym.error.ResetNeeded):
        env.step(np.zeros(N - 2, dtype=np.float32))
    dm_env = suite.load("snake", "crawl", task_kwargs={
        "overrides": ["worm.bending_damping=0"], "random": 0})
    with pytest.raises(control.PhysicsError, match="MuJoCo warning"):
        episode(dm_env, random_policy(0), steps=100)


def test_a_time_limit_of_none_is_the_scenarios_duration_as_in_the_worm_tasks():
    """Both domains build their environments alike (domain.make_environment): None is the
    scenario's duration (the snake's tasks refused it)."""
    for domain, task in (("snake", "crawl"), ("worm", "example1")):
        env = suite.load(domain, task, task_kwargs={"time_limit": None, "random": 0})
        steps = env._step_limit  # noqa: SLF001 -- dm_control's episode length in control steps
        assert steps == pytest.approx(env.task.scenario.duration / env.control_timestep())
