"""Issue 25, "the Python API and the environments answer like the command line": bad
arguments raise the project's errors (ParameterError, or a TypeError/ValueError naming the
argument), never a deep AttributeError; environments refuse what they cannot do."""

from __future__ import annotations

import copy
import pickle

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import mjworm
from mjworm import suite
from mjworm.errors import ParameterError
from mjworm.suite import gym as worm_gym

NOT_A_SCENARIO = ["example1", None, {"duration": 10}, 3, b"example1", ["example1"]]


@pytest.mark.parametrize("value", NOT_A_SCENARIO, ids=repr)
@pytest.mark.parametrize("entry", ["simulate", "PaperPolicy", "TransitionPolicy"])
def test_entry_points_that_take_a_scenario_name_it(entry, value) -> None:
    call = {"simulate": mjworm.simulate, "PaperPolicy": suite.PaperPolicy,
            "TransitionPolicy": suite.TransitionPolicy}[entry]
    with pytest.raises(TypeError, match=r"^scenario = .*must be a mjworm.Scenario"):
        call(value)


@pytest.mark.parametrize(("name", "overrides", "error", "word"), [
    ("example1", "duration=10", ParameterError, "overrides"),
    ("example1", b"duration=10", ParameterError, "overrides"),
    ("example1", ["duration=10", 3], ParameterError, "overrides"),
    ("example1", 7, ParameterError, "overrides"),
    (None, (), TypeError, "scenario"),
    (b"example1", (), TypeError, "scenario"),
    (3.5, (), TypeError, "scenario"),
])
def test_load_scenario_names_a_bad_argument(name, overrides, error, word) -> None:
    with pytest.raises(error, match=rf"^{word} = "):
        mjworm.load_scenario(name, overrides)


def test_load_scenario_takes_none_for_no_overrides() -> None:
    assert mjworm.load_scenario("example1", None) == mjworm.load_scenario("example1")


@pytest.mark.parametrize(("task_kwargs", "error", "word"), [
    ("random=0", TypeError, "task_kwargs"),
    (["n", 4], TypeError, "task_kwargs"),
    ({"random": "abc"}, ParameterError, "random"),
    ({"random": 1.5}, ParameterError, "random"),
    ({"random": -1}, ParameterError, "random"),
    ({"random": True}, ParameterError, "random"),
    ({"overrides": ["worm.n=4"], "n": 7}, ParameterError, "n"),
    ({"overrides": ["ramp.slope_deg=40"], "slope_deg": 20}, ParameterError, "slope_deg"),
    ({"overrides": ["transition.gaits=[]"]}, ParameterError, "transition.gaits"),
    ({"overrides": "worm.n=4"}, ParameterError, "overrides"),
    ({"overrides": 5}, ParameterError, "overrides"),
    ({"overrides": [b"worm.n=4"]}, ParameterError, "overrides"),
])
def test_bad_task_kwargs_are_named(task_kwargs, error, word) -> None:
    with pytest.raises(error, match=rf"^{word} = "):
        suite.load("worm", "gait", task_kwargs=task_kwargs)


def test_environment_kwargs_must_be_a_dict() -> None:
    with pytest.raises(TypeError, match="^environment_kwargs = "):
        suite.load("worm", "gait", environment_kwargs="n_sub_steps=2")


@pytest.fixture(scope="module")
def env():
    env = gym.make("mjworm/WormExample1-v0", time_limit=0.02)
    yield env
    env.close()


@pytest.mark.parametrize("action", [np.full(9, 1j), np.full(9, 1 + 0j), [0j] * 9,
                                    np.full(9, np.nan), np.zeros(8), "abc", None],
                         ids=["complex", "complex-real", "list", "nan", "shape", "str", "none"])
def test_the_single_env_checks_its_actions_as_the_suite(env, action) -> None:
    env.reset(seed=0)
    with pytest.raises(ValueError, match="^action = "):
        env.step(action)


def test_a_step_after_the_episode_ended_asks_for_a_reset(env) -> None:
    env.reset(seed=0)
    ended = False
    while not ended:
        _, _, terminated, truncated, _ = env.step(np.zeros(9))
        ended = terminated or truncated
    with pytest.raises(gym.error.ResetNeeded, match="reset"):
        env.step(np.zeros(9))
    env.reset(seed=0)
    env.step(np.zeros(9))  # a reset makes it steppable again


@pytest.mark.parametrize("how", ["copy", "deepcopy", "pickle"])
@pytest.mark.parametrize("kind", ["single", "vector"])
def test_copies_and_pickles_are_refused_clearly(how, kind) -> None:
    made = (gym.make("mjworm/WormGait-v0").unwrapped if kind == "single" else
            gym.make_vec("mjworm/WormGait-v0", num_envs=2,
                         vectorization_mode="vector_entry_point"))
    action = {"copy": copy.copy, "deepcopy": copy.deepcopy, "pickle": pickle.dumps}[how]
    with pytest.raises(TypeError, match="cannot be (copied|pickled).*gymnasium.make"):
        action(made)  # before any reset, too


@pytest.fixture(scope="module")
def vector():
    envs = gym.make_vec("mjworm/WormGait-v0", num_envs=4,
                        vectorization_mode="vector_entry_point")
    yield envs
    envs.close()


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_every_valid_seed_resets_the_vector_env(vector, seed) -> None:
    first, _ = vector.reset(seed=seed)
    again, _ = vector.reset(seed=seed)
    np.testing.assert_array_equal(first, again)


def test_the_last_worms_seeds_wrap_around() -> None:
    assert worm_gym.check_seed(2**32 - 2, 4) == [2**32 - 2, 2**32 - 1, 0, 1]
    assert worm_gym.check_seed(5, 3) == [5, 6, 7]  # as before below the top


@pytest.mark.parametrize("seed", [1.5, -1, 2**32, True, "1", [1, 2], [1, 2, 3, 2**32],
                                  [0.5] * 4])
def test_a_bad_seed_is_named(vector, seed) -> None:
    with pytest.raises(ParameterError, match="^seed = "):
        vector.reset(seed=seed)


def test_more_worms_than_memory_holds_are_refused(monkeypatch) -> None:
    monkeypatch.setattr(worm_gym, "available_memory", lambda: 2**30)
    with pytest.raises(ParameterError, match=r"^num_envs = 100000: needs about .* GiB"):
        gym.make_vec("mjworm/WormGait-v0", num_envs=100_000,
                     vectorization_mode="vector_entry_point")
    for bad in (0, 2.5, True, "8"):
        with pytest.raises(ParameterError, match="^num_envs = "):
            worm_gym.check_num_envs(bad, 10)


def test_reset_of_many_worms_updates_the_slopes_once(monkeypatch) -> None:
    """Linear reset: the O(B) slope update runs once per reset, not once per worm."""
    from mjworm.core.loop import ClosedLoop
    envs = gym.make_vec("mjworm/WormExample3-v0", num_envs=64,
                        vectorization_mode="vector_entry_point")
    calls = []
    original = ClosedLoop._slope_deg_changed
    monkeypatch.setattr(ClosedLoop, "_slope_deg_changed",
                        lambda self: (calls.append(1), original(self))[1])
    envs.reset(seed=3)
    assert len(calls) == 1
    single = gym.make("mjworm/WormExample3-v0")
    for worm in (0, 63):  # each worm still starts as a single environment seeded s + b
        observation, _ = single.reset(seed=3 + worm)
        np.testing.assert_array_equal(envs.reset(seed=3)[0][worm], observation)


CONTACT = ['ground.model="coulomb"', 'ground.solver="contact"', "ground.mu_forward=0.3",
           "ground.mu_backward=0.3", 'integration.scheme="explicit"', "integration.dt=2e-4"]


def test_mujoco_contacts_reset_in_every_environment() -> None:
    suite.load("worm", "example1", task_kwargs={"overrides": CONTACT}).reset()
    single = gym.make("mjworm/WormGait-v0", overrides=CONTACT, time_limit=0.2)
    start, _ = single.reset(seed=1)
    for _ in range(5):
        single.step(single.action_space.sample())
    np.testing.assert_array_equal(single.reset(seed=1)[0], start)  # back where it began
    envs = gym.make_vec("mjworm/WormGait-v0", num_envs=2, backend="mujoco",
                        vectorization_mode="vector_entry_point", overrides=CONTACT)
    envs.reset(seed=1)
    envs.step(envs.action_space.sample())
    np.testing.assert_array_equal(envs.reset(seed=1)[0][0], start)


def test_an_unreachable_dask_scheduler_is_one_parameter_error(monkeypatch) -> None:
    pytest.importorskip("dask.distributed")
    from mjworm.studies import sweep
    monkeypatch.setattr(sweep, "SCHEDULER_TIMEOUT", 0.5)
    with pytest.raises(ParameterError, match=r"^scheduler = 'tcp://127.0.0.1:1': no dask"):
        sweep.dask_client("tcp://127.0.0.1:1")
    with pytest.raises(ParameterError, match="not a dask scheduler address"):
        sweep.dask_client("nonsense://x")
    with pytest.raises(ParameterError, match="^scheduler = 42"):
        sweep.dask_client(42)


@pytest.mark.parametrize(("kwargs", "word"), [
    ({"grid": "worm.n=4,7"}, "grid"), ({"grid": []}, "grid"), ({"grid": None}, "grid"),
    ({"grid": ["worm.n=4"], "backend": "bullet"}, "--backend"),
])
def test_run_sweep_names_a_bad_argument(tmp_path, kwargs, word) -> None:
    from mjworm.errors import ScenarioError
    from mjworm.studies import sweep
    with pytest.raises(ScenarioError, match=rf"^{word} = "):
        sweep.run_sweep("example1", out=tmp_path / "s", **kwargs)
    assert not (tmp_path / "s").exists()
