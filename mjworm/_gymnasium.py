"""The suite's Gymnasium ids, registered by ``import mjworm`` (the environments load lazily).

Gymnasium 1.x no longer loads ``gymnasium.envs`` entry points, so ``import mjworm`` registers
the ids; ``gymnasium.make`` then imports :mod:`mjworm.suite.gym` to build an environment.
``import mjworm`` does not import gymnasium itself (about 0.2 s, most of ``mjworm --help``): if
gymnasium is not imported yet, the ids are registered the moment its registry module is.

Each task of the worm domain has two versions: ``-v0`` observes the absolute positions and
the time, ``-v1`` egocentric, translation-invariant quantities (the task keyword
``egocentric=True``: positions relative to the centre of mass, no time, each point's backward
slip, and in the gait task the phase of the running interval). The snake domain's tasks
(``mjworm/SnakeCrawl-v0``, ``mjworm/SnakeReach-v0``) observe egocentric quantities from the
start, and have ``-v0`` only.
"""

from __future__ import annotations

from mjworm._on_import import call_when_imported

#: The worm domain's tasks (``mjworm.suite.TASKS_BY_DOMAIN["worm"]``; tests/test_gym.py
#: checks the two agree).
TASKS = ("example1", "example2", "example3", "example4", "example5", "gait")
#: The snake domain's tasks (``mjworm.suite.TASKS_BY_DOMAIN["snake"]``).
SNAKE_TASKS = ("crawl", "reach")
NAMESPACE = "mjworm"
#: The versions of every worm id and the task keywords each one sets.
VERSIONS = {0: {}, 1: {"egocentric": True}}
#: The versions of every snake id: one (its observations are egocentric already).
SNAKE_VERSIONS: dict[int, dict] = {0: {}}


def gym_id(task: str, version: int = 0, domain: str | None = None) -> str:
    """The Gymnasium id of a suite task: ``example1`` -> ``mjworm/WormExample1-v0``
    (``version=1``: ``mjworm/WormExample1-v1``, the egocentric observations), ``crawl`` ->
    ``mjworm/SnakeCrawl-v0``. ``domain`` ("worm" or "snake") defaults to the domain of a
    snake task's name, else the worm's."""
    if domain is None:
        domain = "snake" if task in SNAKE_TASKS else "worm"
    if domain not in ("worm", "snake"):
        raise ValueError(f"domain = {domain!r}: must be 'worm' or 'snake'")
    versions = SNAKE_VERSIONS if domain == "snake" else VERSIONS
    if version not in versions:
        raise ValueError(f"version = {version!r}: must be one of {sorted(versions)}"
                         f" for the {domain} domain")
    return f"{NAMESPACE}/{domain.capitalize()}{task[:1].upper()}{task[1:]}-v{version}"


#: Every id's Gymnasium options: ``gymnasium.make`` returns the environment itself, not
#: wrapped in Gymnasium's order enforcer and environment checker, whose shallow copies
#: (``copy.copy``) shared the physics; the environments refuse copies themselves
#: (:class:`mjworm.suite.checks.NotCopyable`) and a step before the first reset
#: (``gymnasium.error.ResetNeeded``), which is what the order enforcer did.
UNWRAPPED = {"order_enforce": False, "disable_env_checker": True}


def register_envs() -> None:
    """Register every task's id: ``gymnasium.make`` and ``gymnasium.make_vec`` build it (the
    snake ids' vector entry point is Gymnasium's SyncVectorEnv of :class:`SnakeEnv`, with
    ``num_envs`` checked)."""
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
                         vector_entry_point="mjworm.suite.gym:WormVectorEnv", **UNWRAPPED)
    for task in SNAKE_TASKS:
        for version, task_kwargs in SNAKE_VERSIONS.items():
            env_id = gym_id(task, version, "snake")
            if env_id not in registry:
                register(env_id, entry_point="mjworm.suite.gym:SnakeEnv",
                         kwargs={"task": task, **task_kwargs},
                         vector_entry_point="mjworm.suite.gym:SnakeVectorEnv", **UNWRAPPED)


#: The module whose import registers the ids, when gymnasium was not imported before mjworm.
REGISTRY_MODULE = "gymnasium.envs.registration"


def register_envs_when_imported() -> None:
    """Register the ids now if gymnasium is imported, else as soon as it is."""
    call_when_imported(REGISTRY_MODULE, register_envs)
