"""The dm-control task suite, in the style of dm_control's ``suite/domains_test.py``.

Every task of the registry: named elements, cameras, observation and action specs, finiteness,
determinism, flat observations, 1000-step rollouts with random and zero actions. Then the
physics against analytic statics and the ODE backend, the slope changes, the gait task's
gearbox against eq. 12, and the paper's controller and transition as policies against the
runner.
"""

from __future__ import annotations

import collections
import dataclasses
import math

import mujoco
import numpy as np
import pytest
from dm_control.rl import control
from hypothesis import given
from hypothesis import strategies as st

from mjworm import suite
from mjworm.engines.ode import OdePhysics
from mjworm.errors import ParameterError
from mjworm.sim import run as runner
from mjworm.sim import scenario as scenarios
from mjworm.suite import worm

TASKS = tuple((domain, task) for domain, task in suite.ALL_TASKS if domain == "worm")
OBJECT_TYPES = (("body", "nbody"), ("joint", "njnt"), ("geom", "ngeom"), ("site", "nsite"),
                ("camera", "ncam"), ("light", "nlight"), ("mesh", "nmesh"),
                ("hfield", "nhfield"), ("texture", "ntex"), ("material", "nmat"),
                ("equality", "neq"), ("tendon", "ntendon"), ("actuator", "nu"),
                ("sensor", "nsensor"), ("numeric", "nnumeric"), ("text", "ntext"),
                ("tuple", "ntuple"))


def random_actions(spec, steps: int, seed: int) -> np.ndarray:
    rng = np.random.RandomState(seed)
    return rng.uniform(spec.minimum, spec.maximum, size=(steps,) + spec.shape)


def zero_action(spec) -> np.ndarray:
    """Zeros, moved into the spec where it excludes 0 (the gait task's a >= 1)."""
    return np.clip(np.zeros(spec.shape), spec.minimum, spec.maximum)


def rollout(env, actions):
    """Observations and rewards of an episode under ``actions`` (the reset included)."""
    step = env.reset()
    observations, rewards = [step.observation], []
    for action in actions:
        step = env.step(action)
        observations.append(step.observation)
        rewards.append(step.reward)
    return observations, rewards


def assert_matches_spec(observation, spec) -> None:
    assert list(observation) == list(spec)
    for name, array_spec in spec.items():
        value = observation[name]
        array_spec.validate(value)
        assert np.all(np.isfinite(value)), f"{name} is not finite: {value}"


# -- the registry ---------------------------------------------------------------------------

def test_registry_holds_the_five_paper_examples_and_the_gait_task():
    names = {task for _, task in TASKS}
    assert names == {"example1", "example2", "example3", "example4", "example5", "gait"}
    assert set(suite.PAPER) == {("worm", f"example{i}") for i in range(1, 6)}
    assert set(suite.BENCHMARKING) <= set(suite.ALL_TASKS)
    assert set(suite.EXTRA) == set(suite.ALL_TASKS) - set(suite.BENCHMARKING)
    assert suite.TASKS_BY_DOMAIN["worm"] == tuple(task for _, task in TASKS)
    assert set(suite.ALL_TASKS) - set(TASKS) == {("snake", "crawl"), ("snake", "reach")}


def test_unknown_domain_or_task_is_named():
    with pytest.raises(ValueError, match="'fish'"):
        suite.load("fish", "example1")
    with pytest.raises(ValueError, match="'example9'"):
        suite.load("worm", "example9")


def test_example1_task_is_the_papers_example1(example1):
    ours = scenarios.to_dict(worm.task_scenario("example1"))
    paper = scenarios.to_dict(example1)
    for key in ("name", "description"):
        ours.pop(key), paper.pop(key)
    assert ours == paper


@pytest.mark.parametrize("domain,task", TASKS)
def test_components_have_names(domain, task):
    model = suite.load(domain, task).physics.model
    for object_type, size_field in OBJECT_TYPES:
        for index in range(getattr(model, size_field)):
            assert model.id2name(index, object_type), f"unnamed {object_type} {index}"
    names = [model.id2name(i, "joint") for i in range(model.njnt)]
    assert names == [f"slide_{i}" for i in range(model.njnt)]


@pytest.mark.parametrize("domain,task", TASKS)
def test_model_has_at_least_two_cameras(domain, task):
    assert suite.load(domain, task).physics.model.ncam >= 2


@pytest.mark.parametrize("domain,task", TASKS)
def test_observations_match_spec_and_are_finite(domain, task):
    env = suite.load(domain, task)
    spec = env.observation_spec()
    model = env.physics.model
    assert spec["positions"].shape == (model.njnt,)
    assert spec["link_lengths"].shape == (model.ntendon,)
    assert spec["actuator_forces"].shape == (model.nu,)
    observations, rewards = rollout(env, random_actions(env.action_spec(), 30, seed=1))
    for observation in observations:
        assert_matches_spec(observation, spec)
    assert all(0.0 <= r <= 1.0 for r in rewards)


@pytest.mark.parametrize("domain,task", TASKS)
def test_observation_arrays_do_not_share_memory(domain, task):
    env = suite.load(domain, task)
    first = env.reset().observation
    before = {k: np.array(v, copy=True) for k, v in first.items()}
    env.step(random_actions(env.action_spec(), 1, seed=2)[0])
    for name, value in first.items():
        np.testing.assert_array_equal(value, before[name], err_msg=name)


@pytest.mark.parametrize("domain,task", TASKS)
def test_actions_stay_within_action_spec(domain, task):
    env = suite.load(domain, task)
    spec = env.action_spec()
    assert np.all(np.isfinite(spec.minimum)) and np.all(np.isfinite(spec.maximum))
    env.reset()
    physics = env.physics
    for action in (spec.maximum * 3.0, spec.minimum - 3.0 * np.abs(spec.minimum) - 1.0):
        for _ in range(30):
            env.step(action)
        if task == "gait":
            loop = physics.closed_loop
            assert int(loop.gait_a[0]) in env.task.allowed
            assert spec.minimum[1] <= loop.frequency[0] <= spec.maximum[1]
        else:
            applied = physics.actuator_forces()
            bound = env.task.physical_action_spec().maximum
            assert np.all(-bound <= applied) and np.all(applied <= bound)
            np.testing.assert_array_equal(applied, bound * np.clip(action, -1.0, 1.0))
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(spec.shape[0] + 1))
    with pytest.raises(ValueError, match="finite"):
        env.step(np.full(spec.shape, np.nan))


@pytest.mark.parametrize("domain,task", TASKS)
def test_environment_is_deterministic(domain, task):
    envs = [suite.load(domain, task, task_kwargs={"random": 7}) for _ in range(2)]
    actions = random_actions(envs[0].action_spec(), 40, seed=3)
    first, second = (rollout(env, actions) for env in envs)
    for obs_a, obs_b in zip(first[0], second[0], strict=True):
        for name in obs_a:
            np.testing.assert_array_equal(obs_a[name], obs_b[name], err_msg=name)
    assert first[1] == second[1]
    again = rollout(envs[0], actions)  # the next episode starts elsewhere
    assert not np.array_equal(again[0][0]["positions"], first[0][0]["positions"])


@pytest.mark.parametrize("domain,task", TASKS)
def test_exact_start_is_the_papers_start_every_episode(domain, task):
    env = suite.load(domain, task, task_kwargs={"exact_start": True, "random": 3})
    sc = env.task.scenario
    for _ in range(2):
        obs = env.reset().observation
        np.testing.assert_array_equal(obs["positions"],
                                      -sc.worm.rest_length * np.arange(sc.worm.n))
        assert env.physics.slope_deg() == sc.ramp.slope_deg
        env.step(random_actions(env.action_spec(), 1, seed=1)[0])


@pytest.mark.parametrize("domain,task", TASKS)
def test_random_start_stays_within_its_bounds(domain, task):
    env = suite.load(domain, task, task_kwargs={"random": 5})
    sc, task_ = env.task.scenario, env.task
    nominal = -sc.worm.rest_length * np.arange(sc.worm.n)
    for _ in range(3):
        obs = env.reset().observation
        offset = obs["positions"] - nominal
        assert np.all(np.abs(offset) <= task_.start_noise * sc.worm.rest_length)
        assert np.any(offset != 0.0)
        tilt = env.physics.slope_deg() - sc.ramp.slope_deg
        assert abs(tilt) <= (task_.slope_noise_deg if sc.ramp.changes else 0.0)
        assert ("slope" in obs) == bool(sc.ramp.changes)


@pytest.mark.parametrize("domain,task", TASKS)
def test_normalised_actions_map_onto_the_physical_bounds(domain, task):
    env = suite.load(domain, task)
    spec, physical = env.action_spec(), env.task.physical_action_spec()
    assert np.all(spec.minimum == -1.0) and np.all(spec.maximum == 1.0)
    np.testing.assert_array_equal(env.task.to_physical(spec.minimum), physical.minimum)
    np.testing.assert_array_equal(env.task.to_physical(spec.maximum), physical.maximum)
    middle = env.task.to_physical(np.zeros(spec.shape))
    np.testing.assert_allclose(middle, (physical.minimum + physical.maximum) / 2, rtol=1e-15)
    raw = suite.load(domain, task, task_kwargs={"physical_actions": True})
    assert raw.action_spec() == physical


@pytest.mark.parametrize("domain,task", TASKS)
def test_flat_observation(domain, task):
    flat = suite.load(domain, task, task_kwargs={"random": 4},
                      environment_kwargs={"flat_observation": True})
    nested = suite.load(domain, task, task_kwargs={"random": 4})
    spec = flat.observation_spec()
    assert list(spec) == [control.FLAT_OBSERVATION_KEY]
    actions = random_actions(flat.action_spec(), 10, seed=4)
    for obs_flat, obs in zip(rollout(flat, actions)[0], rollout(nested, actions)[0],
                             strict=True):
        assert_matches_spec(obs_flat, spec)
        np.testing.assert_array_equal(obs_flat[control.FLAT_OBSERVATION_KEY],
                                      np.concatenate([v.ravel() for v in obs.values()]))


@pytest.mark.parametrize("domain,task", TASKS)
def test_n_is_set_through_task_kwargs(domain, task):
    env = suite.load(domain, task, task_kwargs={"n": 4})
    model = env.physics.model
    assert model.njnt == 4 and model.nu == 3 and model.ntendon == 3
    step = env.reset()
    assert step.observation["positions"].shape == (4,)
    for action in random_actions(env.action_spec(), 20, seed=5):
        step = env.step(action)
    assert_matches_spec(step.observation, env.observation_spec())


def test_bad_n_is_named():
    with pytest.raises(ParameterError, match="n = 1"):
        suite.load("worm", "example3", task_kwargs={"n": 1})
    with pytest.raises(ParameterError, match="'7'"):
        suite.load("worm", "example1", task_kwargs={"n": "7"})


# -- robustness -----------------------------------------------------------------------------

@pytest.mark.slow
@pytest.mark.parametrize("domain,task", TASKS)
@pytest.mark.parametrize("kind", ["random", "zero"])
def test_thousand_steps_without_error(domain, task, kind):
    env = suite.load(domain, task)
    spec = env.action_spec()
    if kind == "random":
        actions = random_actions(spec, 1000, seed=11)
    else:
        actions = np.tile(zero_action(spec), (1000, 1))
    step = env.reset()
    for action in actions:
        step = env.step(action)
        assert 0.0 <= step.reward <= 1.0
    assert_matches_spec(step.observation, env.observation_spec())
    assert env.physics.time() == pytest.approx(1000 * env.control_timestep())


# -- the physics ------------------------------------------------------------------------------

def test_spikes_hold_the_unactuated_worm_at_every_physics_step():
    """With u = 0 on 30 deg, each point rests and its spike carries m g sin(alpha)."""
    env = suite.load("worm", "example1", task_kwargs={"exact_start": True})
    sc = env.task.scenario
    step = env.reset()
    x0 = step.observation["positions"]
    for _ in range(50):
        step = env.step(np.zeros(sc.worm.n - 1))
    weight = sc.worm.mass * sc.ramp.gravity * math.sin(math.radians(sc.ramp.slope_deg))
    np.testing.assert_allclose(step.observation["positions"], x0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(env.physics.spike_forces(), weight, rtol=1e-9)
    np.testing.assert_allclose(step.observation["spike_forces"], weight, rtol=1e-9)


def test_held_forces_over_substeps_match_the_ode_backend():
    env = suite.load("worm", "example3", task_kwargs={"physical_actions": True,
                                                      "exact_start": True},
                     environment_kwargs={"n_sub_steps": 25})
    sc = env.task.scenario
    actions = random_actions(env.action_spec(), 80, seed=6) * 0.4
    env.reset()
    ode = OdePhysics(sc.worm, dt=sc.integration.dt, gravity=sc.ramp.gravity,
                     x0=env.physics.positions()[None, :])
    slope = np.radians([sc.ramp.slope_deg])
    for action in actions:
        env.step(action)
        for _ in range(25):
            ode.step(action[None, :], slope)
    np.testing.assert_allclose(env.physics.positions(), ode.x[0], atol=1e-8)
    np.testing.assert_allclose(env.physics.velocities(), ode.v[0], atol=1e-7)


def test_slope_changes_when_the_mean_advance_passes_the_thresholds():
    changes = "ramp.changes=[{at_mean_distance=1.0, slope_deg=60.0}, " \
              "{at_mean_distance=2.0, slope_deg=45.0}]"
    env = suite.load("worm", "example3",
                     task_kwargs={"overrides": [changes], "exact_start": True})
    step = env.reset()
    mean0 = float(np.mean(step.observation["positions"]))
    seen = set()
    for action in random_actions(env.action_spec(), 300, seed=8):
        step = env.step(action)
        advance = float(np.mean(step.observation["positions"])) - mean0
        expected = 30.0 if advance < 1.0 else 60.0 if advance < 2.0 else 45.0
        assert step.observation["slope"] == pytest.approx(math.radians(expected))
        seen.add(expected)
        ramp = env.physics.named.model.body_quat["ramp"]
        np.testing.assert_allclose(ramp, [math.cos(math.radians(expected) / 2), 0,
                                          -math.sin(math.radians(expected) / 2), 0])
    assert seen == {30.0, 60.0, 45.0}


def test_reset_restores_the_starting_slope_and_state():
    """A reset (which keeps the model) gives the state of a new build, and the episode after
    it repeats the first one bitwise."""
    changes = "ramp.changes=[{at_mean_distance=0.5, slope_deg=60.0}]"
    env = suite.load("worm", "example3",
                     task_kwargs={"overrides": [changes], "exact_start": True})
    actions = random_actions(env.action_spec(), 200, seed=9)
    episodes = []
    for _ in range(2):
        steps = [env.reset().observation]
        steps += [env.step(action).observation for action in actions]
        assert env.physics.slope_deg() == 60.0
        episodes.append(steps)
    for first, again in zip(*episodes, strict=True):
        for name in first:
            np.testing.assert_array_equal(first[name], again[name], err_msg=name)
    env.reset()
    assert env.physics.slope_deg() == 30.0 and env.physics.time() == 0.0
    fresh = worm.Physics.from_scenario(env.task.scenario)
    for model_array in ("body_pos", "body_quat", "jnt_range"):
        np.testing.assert_array_equal(getattr(env.physics.model, model_array),
                                      getattr(fresh.model, model_array), err_msg=model_array)
    for data_array in ("qpos", "qvel", "ctrl", "qfrc_applied", "qacc_warmstart", "xpos"):
        np.testing.assert_array_equal(getattr(env.physics.data, data_array),
                                      getattr(fresh.data, data_array), err_msg=data_array)


# -- the reward -----------------------------------------------------------------------------

def test_reward_formula_values():
    limits = {"reference_speed": 0.5, "spike_force_max": 100.0, "actuator_force_max": 90.0}
    assert worm.crawl_reward(0.25, 50.0, 45.0, **limits) == pytest.approx(0.5)
    assert worm.crawl_reward(1.0, 100.0, 90.0, **limits) == pytest.approx(1.0)
    assert worm.crawl_reward(1.0, 125.0, 90.0, **limits) == pytest.approx(0.5)
    assert worm.crawl_reward(0.5, 125.0, 112.5, **limits) == pytest.approx(0.25)
    assert worm.crawl_reward(0.5, 150.0, 10.0, **limits) == 0.0


@given(st.floats(0, 1e3), st.floats(0, 1e4), st.floats(0, 1e4))
def test_reward_lies_in_unit_interval(speed, spike, force):
    r = worm.crawl_reward(speed, spike, force, reference_speed=0.53, spike_force_max=100.0,
                          actuator_force_max=90.0)
    assert 0.0 <= r <= 1.0


def test_reward_is_computed_from_the_step():
    env = suite.load("worm", "example1", task_kwargs={"physical_actions": True})
    sc = env.task.scenario
    v_ref = (sc.worm.n - 1) * sc.gait.epsilon * sc.worm.rest_length * math.sqrt(
        sc.ramp.gravity * 0.5 / (2 * math.pi * sc.gait.epsilon * sc.worm.n * (sc.worm.n - 1)))
    assert env.task.reference_speed == pytest.approx(v_ref)
    step = env.reset()
    for action in random_actions(env.action_spec(), 20, seed=10) * 0.6:
        before = step.observation
        step = env.step(action)
        obs = step.observation
        speed = (np.mean(obs["positions"]) - np.mean(before["positions"])) \
            / env.control_timestep()
        expected = worm.crawl_reward(speed, obs["spike_forces"].max(),
                                     np.abs(action).max(), reference_speed=v_ref,
                                     spike_force_max=100.0, actuator_force_max=90.0)
        assert step.reward == pytest.approx(expected, rel=1e-9, abs=1e-12)


# -- the gait task --------------------------------------------------------------------------

def test_gait_task_applies_the_requested_gait_and_frequency():
    env = suite.load("worm", "gait", task_kwargs={"physical_actions": True,
                                                  "exact_start": True})
    sc = env.task.scenario
    env.reset()
    for _ in range(400):
        env.step(np.array([3.4, 10.0]))
    loop = env.physics.closed_loop
    n, eps, l0, g = sc.worm.n, sc.gait.epsilon, sc.worm.rest_length, sc.ramp.gravity
    f_max_3 = math.sqrt(g * math.sin(math.radians(30.0)) / (2 * math.pi * eps * l0 * n * (n - 3)))
    assert int(loop.gait_a[0]) == 3
    assert loop.frequency[0] == pytest.approx(f_max_3, rel=1e-12)
    for _ in range(200):
        env.step(np.array([3.0, 0.0]))
    assert loop.frequency[0] == pytest.approx(sc.transition.frequency_floor)
    changes = [(c["a"]) for c in loop.gait_changes[0]]
    assert changes[0] == 9 and changes[-1] == 3


@pytest.fixture(scope="module")
def example2_short():
    return worm.task_scenario("example2", overrides=["duration=10"])


@pytest.mark.slow
def test_transition_policy_reproduces_the_runner(example2_short):
    env = suite.load("worm", "gait", task_kwargs={"scenario": "example2",
                                                  "overrides": ["duration=10"],
                                                  "physical_actions": True,
                                                  "exact_start": True},
                     environment_kwargs={"n_sub_steps": 1})
    policy = suite.TransitionPolicy(example2_short)
    step = env.reset()
    while not step.last():
        step = env.step(policy(step))
    ours = env.physics.closed_loop.gait_changes[0]
    reference = runner.simulate(example2_short, "mujoco", record=False).summary
    theirs = reference["gait_changes"]
    assert len(theirs) >= 3
    assert [c["a"] for c in ours] == [c["a"] for c in theirs]
    np.testing.assert_allclose([c["t"] for c in ours], [c["t"] for c in theirs], rtol=1e-9)
    np.testing.assert_allclose([c["f"] for c in ours], [c["f"] for c in theirs], rtol=1e-9)
    assert env.physics.head_position() == pytest.approx(reference["head_distance"], rel=5e-3)


# -- the paper's controller as a policy -----------------------------------------------------

Outcome = collections.namedtuple("Outcome", "head_distance max_spike_force max_actuator_force")


@pytest.fixture(scope="module")
def example1_policy_run():
    env = suite.load("worm", "example1", task_kwargs={"physical_actions": True,
                                                      "exact_start": True},
                     environment_kwargs={"n_sub_steps": 1})
    sc = env.task.scenario
    assert env.control_timestep() == sc.integration.dt
    policy = suite.PaperPolicy(sc)
    step = env.reset()
    x0 = step.observation["positions"][0]
    max_spike = max_force = 0.0
    rewards = []
    while not step.last():
        step = env.step(policy(step))
        max_spike = max(max_spike, float(step.observation["spike_forces"].max()))
        max_force = max(max_force, float(np.abs(step.observation["actuator_forces"]).max()))
        rewards.append(step.reward)
    assert env.physics.time() == pytest.approx(sc.duration)
    outcome = Outcome(float(step.observation["positions"][0] - x0), max_spike, max_force)
    return sc, outcome, np.array(rewards)


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["mujoco", "ode"])
def test_paper_policy_reproduces_the_runner_on_example1(example1_policy_run, backend):
    sc, ours, _ = example1_policy_run
    summary = runner.simulate(sc, backend, record=False).summary
    assert ours.head_distance == pytest.approx(summary["head_distance"], rel=5e-3)
    assert ours.max_spike_force == pytest.approx(summary["max_spike_force"], rel=5e-3)
    assert ours.max_actuator_force == pytest.approx(summary["max_abs_actuator_force"], rel=5e-3)


@pytest.mark.slow
def test_paper_policy_meets_the_papers_example1(example1_policy_run):
    _, ours, rewards = example1_policy_run
    assert ours.head_distance == pytest.approx(18.0, rel=0.02)
    assert ours.max_spike_force == pytest.approx(98.3, rel=0.01)
    assert ours.max_actuator_force == pytest.approx(90.3, rel=0.01)
    assert np.all((0.0 <= rewards) & (rewards <= 1.0))
    assert rewards.mean() > 0.3


def test_paper_policy_with_the_exact_start_reproduces_the_runner_bitwise():
    """1 s of Example 1 at the scenario's dt: the same positions to the last bit."""
    env = suite.load("worm", "example1", task_kwargs={"physical_actions": True,
                                                      "exact_start": True, "random": 1,
                                                      "overrides": ["duration=1"]},
                     environment_kwargs={"n_sub_steps": 1})
    sc = env.task.scenario
    policy = suite.PaperPolicy(sc)
    step = env.reset()
    while not step.last():
        step = env.step(policy(step))
    reference = runner.simulate(sc, "mujoco", record=True).trajectory
    assert reference["t"][-1] == env.physics.time() == 1.0
    np.testing.assert_array_equal(env.physics.positions(), reference["x"][-1])
    np.testing.assert_array_equal(env.physics.velocities(), reference["v"][-1])


def test_physics_copy_is_refused_clearly():
    physics = suite.load("worm", "example1").physics
    with pytest.raises(NotImplementedError, match="copied"):
        physics.copy()


def test_physics_names_quantities():
    env = suite.load("worm", "example1")
    physics = env.physics
    sc = env.task.scenario
    n, l0 = sc.worm.n, sc.worm.rest_length
    np.testing.assert_array_equal(physics.positions(), -l0 * np.arange(n))
    np.testing.assert_array_equal(physics.link_lengths(), np.full(n - 1, l0))
    np.testing.assert_array_equal(physics.velocities(), np.zeros(n))
    assert physics.head_velocity() == 0.0 and physics.slope_deg() == 30.0
    data = physics.named.data
    np.testing.assert_allclose(data.qpos[[f"slide_{i}" for i in range(n)]],
                               physics.positions())
    mujoco.mj_forward(physics.model.ptr, physics.data.ptr)
    np.testing.assert_allclose(data.ten_length[[f"link_{j}" for j in range(1, n)]],
                               physics.link_lengths())
    replaced = dataclasses.replace(sc, duration=1.0)
    assert worm.Physics.from_scenario(replaced).time() == 0.0


def test_a_worm_task_refuses_a_planar_scenario_naming_the_body():
    """The worm's tasks take the line body only (on a planar scenario the gait task died in the
    engine: 'x0 must have shape (batch, 21), got (1, 21, 2)'); the snake's the planar body only."""
    with pytest.raises(ParameterError) as info:
        suite.load("worm", "gait", {"scenario": "elastica_snake"})
    assert info.value.key == "worm.body" and "'line'" in str(info.value)
    with pytest.raises(ParameterError) as info:
        worm.task_scenario("elastica_snake")
    assert info.value.key == "worm.body"
    with pytest.raises(ParameterError):  # the snake's preset gait is a planar one
        suite.load("snake", "crawl", {"scenario": "example1"})
    from mjworm.suite import snake

    line, planar = scenarios.load("example1"), scenarios.load("elastica_snake")
    for physics, scenario in ((worm.Physics, planar), (snake.Physics, line)):
        with pytest.raises(ParameterError) as info:
            physics.from_scenario(scenario)
        assert info.value.key == "worm.body" and physics.body.name in str(info.value)


@pytest.mark.parametrize("domain, task, key, value", [
    ("worm", "example1", "reference_speed", math.inf), ("worm", "example1", "force_bound", True),
    ("worm", "gait", "frequency_max", True), ("worm", "example1", "start_noise", False),
    ("snake", "crawl", "control_cost", True), ("snake", "reach", "target_angle_deg", True)])
def test_task_numbers_refuse_bools_and_infinite_bounds(domain, task, key, value):
    """Both domains check their numbers alike (domain.checked_number): a bool is no number
    and a bound must be finite (these were taken: True as 1, inf as a reference speed)."""
    with pytest.raises(ParameterError) as info:
        suite.load(domain, task, {key: value})
    assert info.value.key == key
