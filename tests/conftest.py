"""Shared fixtures: scenarios of the paper, built in code (independent of tasks/ files).

The suite's processes (pytest and every child it starts) get a soft address-space limit of
``$MJWORM_TEST_MEMORY_GB`` GiB (default 8; 0 for none): a test that allocates a runaway array
then fails with MemoryError instead of exhausting the machine. The whole suite stays near
1 GiB resident (docs/cli.md). Chromium reserves far more address space than it uses, so
``tests/chromium.py`` lifts the limit for the browser alone.
"""

from __future__ import annotations

import os
import resource
import signal

import pytest

from tests.bodies import BODIES, BodyCase

os.environ.setdefault("MUJOCO_GL", "egl")

# A suite started as a background job (``make test &``) inherits Ctrl-C ignored, and so would
# every run it starts (an ignored signal is inherited across exec); the interrupt tests need
# it delivered as a terminal delivers it.
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)

MEMORY_GB = float(os.environ.get("MJWORM_TEST_MEMORY_GB", "8"))
if MEMORY_GB > 0:
    _soft, _hard = resource.getrlimit(resource.RLIMIT_AS)
    _limit = int(MEMORY_GB * 2**30)
    if _hard == resource.RLIM_INFINITY or _limit < _hard:
        resource.setrlimit(resource.RLIMIT_AS, (_limit, _hard))


@pytest.fixture
def example1():
    """The paper's Example 1 (Table 4 defaults, N=10, a=1, A0={1}, dir=r, f_max, 30 deg)."""
    from mjworm.core.params import GaitParams, Scenario, WormParams

    return Scenario(name="example1", duration=40.0, worm=WormParams(n=10),
                    gait=GaitParams(a=1, start=(1,), direction="r", frequency="max"))


@pytest.fixture(scope="module", params=sorted(BODIES))
def body(request) -> BodyCase:
    """Each body's short run (:class:`tests.bodies.BodyCase`): a test that takes it runs once
    per body, its id ``line`` or ``planar`` (``-k planar`` selects the planar cases)."""
    return BODIES[request.param]
