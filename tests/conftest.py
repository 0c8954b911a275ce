"""Shared fixtures: scenarios of the paper, built in code (independent of tasks/ files)."""

from __future__ import annotations

import os

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")


@pytest.fixture
def example1():
    """The paper's Example 1 (Table 4 defaults, N=10, a=1, A0={1}, dir=r, f_max, 30 deg)."""
    from mjworm.core.params import GaitParams, Scenario, WormParams

    return Scenario(name="example1", duration=40.0, worm=WormParams(n=10),
                    gait=GaitParams(a=1, start=(1,), direction="r", frequency="max"))
