"""Issue 33, classes 6 and 7: every environment checks its own arguments (both suite domains,
every Gymnasium id), and every environment and physics refuses a copy or a pickle with a
clear TypeError instead of giving one that looks fine and is not (a deepcopy whose step
raised AttributeError, a copy.copy sharing the physics)."""

from __future__ import annotations

import copy
import math
import pickle

import gymnasium as gym
import numpy as np
import pytest

import mjworm  # noqa: F401 -- registers the Gymnasium ids
from mjworm import suite
from mjworm._gymnasium import NAMESPACE
from mjworm.errors import ParameterError
from mjworm.suite import gym as suite_gym

GYM_IDS = sorted(env_id for env_id in gym.registry if env_id.startswith(f"{NAMESPACE}/"))
COPIES = {"copy": copy.copy, "deepcopy": copy.deepcopy, "pickle": pickle.dumps}
REFUSED = r"cannot be (copied|pickled): it holds a MuJoCo physics"


def test_every_task_and_id_is_covered() -> None:
    assert {domain for domain, _ in suite.ALL_TASKS} == {"worm", "snake"}
    assert len(GYM_IDS) == 2 * 6 + 2  # every worm task in two versions, the snake's two


# -- class 7: copies ---------------------------------------------------------------------

@pytest.mark.parametrize(("domain", "task"), suite.ALL_TASKS)
def test_every_suite_environment_and_physics_refuses_copies(domain, task) -> None:
    env = suite.load(domain, task)
    for action in COPIES.values():
        with pytest.raises(TypeError, match=f"{REFUSED}.*suite.load"):
            action(env)
        with pytest.raises(TypeError, match=f"{REFUSED}.*Physics.from_scenario"):
            action(env.physics)
    env.reset()  # the original is untouched
    env.step(np.zeros(env.action_spec().shape))


@pytest.mark.parametrize("env_id", GYM_IDS)
def test_every_gymnasium_environment_refuses_copies(env_id) -> None:
    """copy.copy(gymnasium.make(id)) gave a wrapper sharing the environment, for every id."""
    env = gym.make(env_id)
    for action in COPIES.values():
        with pytest.raises(TypeError, match=f"{REFUSED}.*gymnasium.make"):
            action(env)
    with pytest.raises(gym.error.ResetNeeded):  # what Gymnasium's order enforcer did
        env.step(env.action_space.sample())
    env.reset(seed=0)
    env.step(env.action_space.sample())
    env.close()


@pytest.mark.parametrize("env_id", [i for i in GYM_IDS if i.endswith("-v0")])
def test_every_vector_environment_refuses_copies(env_id) -> None:
    envs = gym.make_vec(env_id, num_envs=2)
    for action in COPIES.values():
        with pytest.raises(TypeError, match=REFUSED):
            action(envs)
    envs.close()


# -- class 6: the environments' own arguments ---------------------------------------------

BAD_ENVIRONMENT_KWARGS = [
    ({"n_sub_steps": 0}, "n_sub_steps"), ({"n_sub_steps": 2.5}, "n_sub_steps"),
    ({"n_sub_steps": True}, "n_sub_steps"), ({"n_sub_steps": -3}, "n_sub_steps"),
    ({"control_timestep": math.nan}, "control_timestep"),
    ({"control_timestep": math.inf}, "control_timestep"),
    ({"control_timestep": 0.0}, "control_timestep"),
    ({"control_timestep": "0.1"}, "control_timestep"),
]


@pytest.mark.parametrize(("domain", "task"), [("worm", "example1"), ("snake", "crawl")])
@pytest.mark.parametrize(("kwargs", "key"), BAD_ENVIRONMENT_KWARGS, ids=str)
def test_each_domain_checks_its_environment_kwargs(domain, task, kwargs, key) -> None:
    """Issue 33: the snake's n_sub_steps = 0 was a ZeroDivisionError in dm_control,
    control_timestep = nan 'cannot convert float NaN to integer', 2.5 accepted."""
    with pytest.raises(ParameterError, match=f"^environment_kwargs.{key} = "):
        suite.load(domain, task, environment_kwargs=kwargs)


@pytest.mark.parametrize(("domain", "task"), suite.ALL_TASKS)
@pytest.mark.parametrize("time_limit", [math.nan, 0.0, -1.0, "10", True])
def test_every_task_checks_its_time_limit(domain, task, time_limit) -> None:
    with pytest.raises(ParameterError, match="^time_limit = "):
        suite.load(domain, task, task_kwargs={"time_limit": time_limit})


@pytest.mark.parametrize(("domain", "task"), suite.ALL_TASKS)
def test_every_task_checks_n_sub_steps(domain, task) -> None:
    with pytest.raises(ParameterError, match="^environment_kwargs.n_sub_steps = 0"):
        suite.load(domain, task, environment_kwargs={"n_sub_steps": 0})


@pytest.mark.parametrize("env_id", GYM_IDS)
@pytest.mark.parametrize(("size", "key"), [({"width": 0}, "width"), ({"height": -1}, "height"),
                                           ({"width": 2.5}, "width")], ids=str)
def test_every_gymnasium_id_checks_its_frame_size(env_id, size, key) -> None:
    """Issue 33: the snake's render with width = 0 gave a (360, 0, 3) image."""
    with pytest.raises(ParameterError, match=f"^{key} = "):
        gym.make(env_id, render_mode="rgb_array", **size)


@pytest.mark.parametrize("env_id", GYM_IDS)
def test_every_gymnasium_id_checks_its_environment_kwargs(env_id) -> None:
    with pytest.raises(ParameterError, match="^environment_kwargs.n_sub_steps = 0"):
        gym.make(env_id, environment_kwargs={"n_sub_steps": 0})


@pytest.mark.parametrize("env_id", [i for i in GYM_IDS if i.endswith("-v0")])
def test_every_vector_id_checks_num_envs_against_its_chains(env_id, monkeypatch) -> None:
    """Issue 33: make_vec(..., num_envs=10**9) refused "for worms of N = 2" for N = 10, and
    the snake ids built as many as asked. Here the machine has 100 KiB free."""
    monkeypatch.setattr(suite_gym, "available_memory", lambda: 100 * 2**10)
    n = gym.make(env_id).unwrapped.scenario.worm.n
    with pytest.raises(ParameterError, match=f"^num_envs = 2: needs about .* of N = {n}, "):
        gym.make_vec(env_id, num_envs=2)
    for bad in (0, 2.5, True, "3"):
        with pytest.raises(ParameterError, match="^num_envs = .*must be an integer >= 1"):
            gym.make_vec(env_id, num_envs=bad)


@pytest.mark.parametrize(("domain", "task"), [("worm", "example1"), ("snake", "crawl")])
@pytest.mark.parametrize(("size", "key"), [({"width": 0}, "width"), ({"height": 0}, "height"),
                                           ({"width": 1.5}, "width")], ids=str)
def test_each_domains_physics_checks_its_frame_size(domain, task, size, key) -> None:
    """dm_control's Physics.render drew a width of 0 as a (240, 0, 3) image."""
    physics = suite.load(domain, task).physics
    with pytest.raises(ParameterError, match=f"^{key} = "):
        physics.render(**size)
    assert physics.render(height=24, width=32).shape == (24, 32, 3)
