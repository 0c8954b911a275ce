"""The base's fingerprints: hashes of every trajectory array and summary of the bundled tasks on
both engines, of full Example 1 and ``elastica_snake``, and of seeded rollouts of the dm-control
tasks and the Gymnasium vector env (``tests/test_golden.py`` compares them with
``tests/golden_hashes.json``).

A refactoring must leave these bitwise unchanged; a change of a number on purpose rewrites the
file (``python -m tests.golden --write``) in a commit that says which cases changed and why.
Summaries are hashed field by field, without their timings and without the scenario dict (the
input, which gains keys as the project grows).
"""

from __future__ import annotations

import hashlib
import json
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

HASHES = Path(__file__).with_name("golden_hashes.json")
#: summary keys that are not results: timings, and the input
UNHASHED = frozenset({"wall_time_s", "compile_time_s", "simulation_time_s", "scenario"})
#: s, the simulated time of each bundled task in the short cases
SHORT_DURATION = 2.0
BACKENDS = ("ode", "mujoco")
#: The key of the stack's versions in golden_hashes.json.
VERSIONS = "_versions"


def array_digest(value: Any) -> str:
    """sha256 of an array's dtype, shape and bytes."""
    array = np.ascontiguousarray(value)
    digest = hashlib.sha256(f"{array.dtype.str}{array.shape}".encode())
    digest.update(array.tobytes())
    return digest.hexdigest()


def value_digest(value: Any) -> str:
    """sha256 of one summary value (floats exactly, by repr)."""
    return hashlib.sha256(json.dumps(value, sort_keys=True, default=repr).encode()).hexdigest()


def run_digests(result: Any) -> dict[str, str]:
    """The digests of one :class:`mjworm.sim.results.RunResult`: each trajectory array's and
    each summary field's (timings and scenario aside), so that a field added on purpose shows
    as a new key while every old one keeps its digest."""
    digests = {f"trajectory.{name}": array_digest(value)
               for name, value in sorted(result.trajectory.items())}
    digests.update({f"summary.{key}": value_digest(value)
                    for key, value in sorted(result.summary.items()) if key not in UNHASHED})
    return digests


def bundled_tasks() -> list[str]:
    """The names of the scenario files in ``tasks/``."""
    return sorted(path.stem for path in (Path(__file__).parents[1] / "tasks").glob("*.toml"))


def _simulate(task: str, backend: str, overrides: list[str], record: bool = True
              ) -> dict[str, str]:
    import mjworm

    scenario = mjworm.load_scenario(task, overrides)
    return run_digests(mjworm.simulate(scenario, backend=backend, record=record))


def _rollout(env: Any, steps: int, seed: int) -> dict[str, str]:
    """Digests of a dm-control environment's observations and rewards under seeded actions."""
    spec = env.action_spec()
    rng = np.random.default_rng(seed)
    timestep = env.reset()
    observations, rewards = [], []
    for _ in range(steps):
        action = rng.uniform(spec.minimum, spec.maximum, size=spec.shape)
        timestep = env.step(action)
        observations.append(np.concatenate([np.ravel(v) for _, v in
                                            sorted(timestep.observation.items())]))
        rewards.append(timestep.reward if timestep.reward is not None else np.nan)
    return {"observations": array_digest(np.array(observations)),
            "rewards": array_digest(np.array(rewards, dtype=float))}


def _suite_rollout(domain: str, task: str) -> dict[str, str]:
    from mjworm import suite

    return _rollout(suite.load(domain, task, task_kwargs={"random": 3}), steps=40, seed=5)


def _vector_rollout() -> dict[str, str]:
    import gymnasium as gym

    import mjworm  # noqa: F401  (registers the ids)

    envs = gym.make_vec("mjworm/WormGait-v1", num_envs=3,
                        vectorization_mode="vector_entry_point")
    envs.action_space.seed(7)
    observations, info = envs.reset(seed=11)
    rows = [observations]
    rewards = []
    for _ in range(30):
        observations, reward, terminated, truncated, info = envs.step(envs.action_space.sample())
        rows.append(observations)
        rewards.append(np.concatenate([reward, terminated, truncated]).astype(float))
    envs.close()
    return {"observations": array_digest(np.array(rows)),
            "rewards": array_digest(np.array(rewards))}


def cases() -> Iterator[tuple[str, Callable[[], dict[str, str]]]]:
    """(name, function computing the case's digests) for every case of the base."""
    for task in bundled_tasks():
        for backend in BACKENDS:
            yield (f"{task}-{backend}",
                   lambda t=task, b=backend: _simulate(t, b, [f"duration={SHORT_DURATION}"]))
        yield (f"{task}-ode-norecord",
               lambda t=task: _simulate(t, "ode", [f"duration={SHORT_DURATION}"], record=False))
    yield "example1-full-ode", lambda: _simulate("example1", "ode", [])
    for backend in BACKENDS:
        yield f"elastica_snake-full-{backend}", lambda b=backend: _simulate("elastica_snake", b, [])
    from mjworm import suite

    for domain, task in suite.ALL_TASKS:
        yield f"suite-{domain}-{task}", lambda d=domain, t=task: _suite_rollout(d, t)
    yield "gym-WormGait-v1-vector", _vector_rollout


def stack_versions() -> dict[str, str]:
    """The versions the digests depend on: a new MuJoCo, numba or numpy may round otherwise."""
    import mujoco
    import numba

    return {"mujoco": mujoco.__version__, "numba": numba.__version__, "numpy": np.__version__}


def compute() -> dict[str, dict[str, str]]:
    """Every case's digests, and under ``VERSIONS`` the stack they were computed on."""
    return {VERSIONS: stack_versions(), **{name: function() for name, function in cases()}}


if __name__ == "__main__":
    if sys.argv[1:] != ["--write"]:
        sys.exit("usage: python -m tests.golden --write  (rewrites tests/golden_hashes.json)")
    HASHES.write_text(json.dumps(compute(), indent=1, sort_keys=True) + "\n")
    print(f"wrote {HASHES}")
