"""A dm_control-style task suite for the worm: ``load(domain, task)``, ``ALL_TASKS`` and tags.

```python
from mjworm import suite
env = suite.load("worm", "example1", task_kwargs={"n": 7})
```

See :mod:`mjworm.suite.worm` for the tasks, observations and reward, and
:mod:`mjworm.suite.policies` for the paper's controller and transition as policies.
"""

from __future__ import annotations

import collections
from collections.abc import Mapping

import numpy as np

from mjworm.errors import ParameterError, short_repr
from mjworm.suite import snake, worm
from mjworm.suite.policies import PaperPolicy, TransitionPolicy

_DOMAINS = {"snake": snake, "worm": worm}


def _get_tasks(tag: str | None) -> tuple[tuple[str, str], ...]:
    """The (domain, task) pairs with the given tag (all for None)."""
    result = []
    for domain_name in sorted(_DOMAINS):
        domain = _DOMAINS[domain_name]
        tasks = domain.SUITE if tag is None else domain.SUITE.tagged(tag)
        result.extend((domain_name, task_name) for task_name in tasks)
    return tuple(result)


def _get_tasks_by_domain(tasks) -> dict[str, tuple[str, ...]]:
    result = collections.defaultdict(list)
    for domain_name, task_name in tasks:
        result[domain_name].append(task_name)
    return {k: tuple(v) for k, v in result.items()}


#: Every (domain, task) pair.
ALL_TASKS = _get_tasks(None)
#: Tasks meant as RL benchmarks (reward in [0, 1] per step).
BENCHMARKING = _get_tasks("benchmarking")
#: The paper's Examples 1-5 with the actuator forces as the action.
PAPER = _get_tasks("paper")
#: The gait-level task(s): the action picks (a, f).
GAIT = _get_tasks("gait")
EXTRA = tuple(sorted(set(ALL_TASKS) - set(BENCHMARKING)))
#: Every tag in use, each with its (domain, task) pairs.
TAGS = {tag: _get_tasks(tag) for tag in ("benchmarking", "paper", "force", "gait")}
TASKS_BY_DOMAIN = _get_tasks_by_domain(ALL_TASKS)


def load(domain_name: str, task_name: str, task_kwargs: dict | None = None,
         environment_kwargs: dict | None = None):
    """An environment of the suite, as ``dm_control.suite.load``.

    ``task_kwargs`` go to the task factory (``n``, ``time_limit``, ``random``, ``overrides``,
    ``force_bound``, ``reference_speed``, ...); ``environment_kwargs`` to the
    :class:`dm_control.rl.control.Environment` (``control_timestep``, ``n_sub_steps``,
    ``flat_observation``, ...).
    """
    return build_environment(domain_name, task_name, task_kwargs, environment_kwargs)


def build_environment(domain_name: str, task_name: str, task_kwargs: dict | None = None,
                      environment_kwargs: dict | None = None):
    """The environment of ``task_name`` in ``domain_name``; an unknown name raises ValueError."""
    for name, value in (("domain_name", domain_name), ("task_name", task_name)):
        if not isinstance(value, str):
            raise TypeError(f"{name} = {short_repr(value)}: must be a str, e.g. "
                            "suite.load('worm', 'example1')")
    if domain_name not in _DOMAINS:
        raise ValueError(f"domain_name = {domain_name!r}: no such domain; "
                         f"known: {', '.join(sorted(_DOMAINS))}")
    domain = _DOMAINS[domain_name]
    if task_name not in domain.SUITE:
        raise ValueError(f"task_name = {task_name!r}: no such task in domain {domain_name!r}; "
                         f"known: {', '.join(domain.SUITE)}")
    for name, value in (("task_kwargs", task_kwargs), ("environment_kwargs", environment_kwargs)):
        if value is not None and not isinstance(value, Mapping):
            raise TypeError(f"{name} = {short_repr(value)}: must be a dict of keyword "
                            "arguments, e.g. {'n': 7}")
    task_kwargs = dict(task_kwargs or {})
    random = task_kwargs.get("random")
    if not (random is None or isinstance(random, np.random.RandomState)
            or isinstance(random, int | np.integer) and not isinstance(random, bool)
            and 0 <= random < 2**32):
        raise ParameterError("random", random, "must be None, a seed (an integer in "
                             "[0, 2**32)) or a numpy.random.RandomState")
    if environment_kwargs is not None:
        task_kwargs["environment_kwargs"] = environment_kwargs
    return domain.SUITE[task_name](**task_kwargs)


__all__ = ["ALL_TASKS", "BENCHMARKING", "EXTRA", "GAIT", "PAPER", "TAGS", "TASKS_BY_DOMAIN",
           "PaperPolicy", "TransitionPolicy", "build_environment", "load"]
