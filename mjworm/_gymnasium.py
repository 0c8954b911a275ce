"""The suite's Gymnasium ids, registered by ``import mjworm`` (the environments load lazily).

Gymnasium 1.x no longer loads ``gymnasium.envs`` entry points, so ``import mjworm`` registers
the ids; ``gymnasium.make`` then imports :mod:`mjworm.suite.gym` to build an environment.

Each task has two versions: ``-v0`` observes the absolute positions and the time, ``-v1``
egocentric, translation-invariant quantities (the task keyword ``egocentric=True``: positions
relative to the centre of mass, no time, each point's backward slip, and in the gait task the
phase of the running interval).
"""

from __future__ import annotations

#: The suite's tasks (``mjworm.suite.ALL_TASKS``; tests/test_gym.py checks the two agree).
TASKS = ("example1", "example2", "example3", "example4", "example5", "gait")
NAMESPACE = "mjworm"
#: The versions of every id and the task keywords each one sets.
VERSIONS = {0: {}, 1: {"egocentric": True}}


def gym_id(task: str, version: int = 0) -> str:
    """The Gymnasium id of a suite task: ``example1`` -> ``mjworm/WormExample1-v0``
    (``version=1``: ``mjworm/WormExample1-v1``, the egocentric observations)."""
    if version not in VERSIONS:
        raise ValueError(f"version = {version!r}: must be one of {sorted(VERSIONS)}")
    return f"{NAMESPACE}/Worm{task[:1].upper()}{task[1:]}-v{version}"


def register_envs() -> None:
    """Register every task's id: ``gymnasium.make`` and ``gymnasium.make_vec`` build it."""
    try:
        from gymnasium.envs.registration import register, registry
    except ImportError:  # pragma: no cover - gymnasium is a dependency
        return
    for task in TASKS:
        for version, task_kwargs in VERSIONS.items():
            env_id = gym_id(task, version)
            if env_id not in registry:
                register(env_id, entry_point="mjworm.suite.gym:WormEnv",
                         kwargs={"task": task, **task_kwargs},
                         vector_entry_point="mjworm.suite.gym:WormVectorEnv")
