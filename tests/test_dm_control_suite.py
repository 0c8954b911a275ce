"""dm_control's own suite test (``dm_control/suite/suite_test.py``) run on ``mjworm.suite``.

The upstream file is read from the installed dm-control and run with its ``suite`` replaced by
mjworm's registry, so its checks are dm_control's, unchanged: the benchmarking tasks act in
[-1, 1] and reward in [0, 1], identical seeds give identical trajectories, two resets give
different initial states, no observation is constant over two episodes, components are named,
there are two cameras, flat observations work and consecutive observations share no memory.
Only the reward visualisation is left out: it is optional, and the worm has no materials that
the reward colours.
"""

from __future__ import annotations

import importlib.util
import sys
import types

import pytest

from mjworm import suite

_UPSTREAM = importlib.util.find_spec("dm_control.suite.suite_test")
if _UPSTREAM is None or _UPSTREAM.origin is None:  # pragma: no cover - a stripped install
    pytest.skip("dm_control/suite/suite_test.py is not installed", allow_module_level=True)

#: mjworm's registry under the names the upstream test reads.
REGISTRY = types.SimpleNamespace(
    ALL_TASKS=suite.ALL_TASKS, BENCHMARKING=suite.BENCHMARKING,
    TASKS_BY_DOMAIN=suite.TASKS_BY_DOMAIN, load=suite.load,
    REWARD_VIZ=suite.ALL_TASKS[:1],  # generated, then removed below
)


def _upstream_module() -> types.ModuleType:
    """suite_test.py compiled as it ships, with ``suite`` bound to :data:`REGISTRY`."""
    with open(_UPSTREAM.origin, encoding="utf-8") as handle:
        source = handle.read()
    line = "from dm_control import suite\n"
    assert source.count(line) == 1, "the upstream test no longer imports the suite this way"
    module = types.ModuleType("mjworm_dm_control_suite_test")
    module.__file__ = _UPSTREAM.origin
    module.__dict__["_registry"] = REGISTRY
    sys.modules[module.__name__] = module
    # The module body reads the suite when it runs (for the test parameters): bind ours.
    source = source.replace(line, "suite = _registry\n")
    exec(compile(source, _UPSTREAM.origin, "exec"), module.__dict__)
    return module


_module = _upstream_module()


class TestDmControlSuiteOnMjworm(_module.SuiteTest):
    """Every check of dm_control's SuiteTest, parametrized over mjworm's tasks."""


for _name in list(vars(_module.SuiteTest)):
    if _name.startswith("test_visualize_reward"):
        setattr(TestDmControlSuiteOnMjworm, _name, None)

del _module.SuiteTest  # collected once, under the name above


def test_the_upstream_checks_cover_every_task():
    names = [n for n in dir(TestDmControlSuiteOnMjworm) if n.startswith("test_task_conforms")]
    assert len(names) == len(suite.ALL_TASKS) > 0
    assert not any(callable(getattr(TestDmControlSuiteOnMjworm, n))
                   for n in dir(TestDmControlSuiteOnMjworm) if "visualize_reward" in n)
