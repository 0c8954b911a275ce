"""The suite's Gymnasium ids, registered by ``import mjworm`` (the environments load lazily).

Gymnasium 1.x no longer loads ``gymnasium.envs`` entry points, so ``import mjworm`` registers
the ids; ``gymnasium.make`` then imports :mod:`mjworm.suite.gym` to build an environment.
"""

from __future__ import annotations

#: The suite's tasks (``mjworm.suite.ALL_TASKS``; tests/test_gym.py checks the two agree).
TASKS = ("example1", "example2", "example3", "example4", "example5", "gait")
NAMESPACE = "mjworm"


def gym_id(task: str) -> str:
    """The Gymnasium id of a suite task: ``example1`` -> ``mjworm/WormExample1-v0``."""
    return f"{NAMESPACE}/Worm{task[:1].upper()}{task[1:]}-v0"


def register_envs() -> None:
    """Register every task's id: ``gymnasium.make`` and ``gymnasium.make_vec`` build it."""
    try:
        from gymnasium.envs.registration import register, registry
    except ImportError:  # pragma: no cover - gymnasium is a dependency
        return
    for task in TASKS:
        env_id = gym_id(task)
        if env_id not in registry:
            register(env_id, entry_point="mjworm.suite.gym:WormEnv", kwargs={"task": task},
                     vector_entry_point="mjworm.suite.gym:WormVectorEnv")
