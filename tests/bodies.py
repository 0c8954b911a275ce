"""The bodies the contract tests run on (the ``body`` fixture of ``tests/conftest.py``): a
short run of each, and what a test computes independently of the body's code."""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from mjworm.core.params import Scenario


@dataclasses.dataclass(frozen=True, kw_only=True)
class BodyCase:
    """A short run of one body (``worm.body``): a bundled scenario, its overrides and the
    backend, for the contract tests that hold for every body (the ``body`` fixture)."""

    body: str
    task: str
    overrides: tuple[str, ...]
    #: overrides under which the run diverges within a few seconds
    diverging: tuple[str, ...]
    backend: str = "ode"

    def scenario(self, *more: str) -> Scenario:
        """The scenario, with ``more`` overrides after the case's own."""
        from mjworm.sim import scenario

        return scenario.load(self.task, [*self.overrides, *more])

    @property
    def dt(self) -> float:
        """s, the case's time step."""
        return self.scenario().integration.dt

    def run_args(self, *more: str) -> list[str]:
        """``mjworm run``'s arguments after ``run``: the task, the backend, every override
        (the case's, then ``more``) as ``--set``, and ``--quiet``."""
        sets = [item for override in (*self.overrides, *more) for item in ("--set", override)]
        return [self.task, "--backend", self.backend, *sets, "--quiet"]

    def endless_run_args(self) -> tuple[list[str], float]:
        """:meth:`run_args` of a run far longer than any test waits for (10^6 s), and its
        record_dt (s): a sample every :data:`ENDLESS_RECORD_STEPS` steps, so that a test
        waits for a given number of samples about as long on every body and the stream stays
        small."""
        record_dt = ENDLESS_RECORD_STEPS * self.dt
        return (self.run_args("duration=1e6", f"integration.record_dt={record_dt!r}"),
                record_dt)


#: Steps between the samples of :meth:`BodyCase.endless_run_args` (the line worm's 0.05 s).
ENDLESS_RECORD_STEPS = 50


#: A short run of each body: the line worm (N = 4) and the planar worm bent to steer (so
#: that its bending joints and the ground across the body are in play). The line diverges as
#: its gain grows past the explicit step's stability limit within a fraction of a second (the
#: implicit step is stable at any gain a run reaches), the planar worm as its gain passes
#: the explicit planar step's limit at dt = 1 ms (within a second).
BODIES = {
    "line": BodyCase(body="line", task="example1", overrides=("worm.n=4", "gait.start=[0]"),
                     diverging=("integration.scheme=explicit", "integration.dt=2e-4",
                                "controller.gamma=1e6")),
    "planar": BodyCase(body="planar", task="planar_worm", overrides=("gait.bending_offset=0.05",),
                       diverging=("integration.dt=1e-3",)),
}


def mean_advance(x: np.ndarray) -> float:
    """m, how far the centre of mass moved from the first sample to the last: along the line
    for line positions (samples, N), along the chain's first heading (tail to head) for planar
    positions (samples, N, 2)."""
    if x.ndim == 2:
        return float(np.mean(x[-1]) - np.mean(x[0]))
    heading = x[0, 0] - x[0, -1]
    moved = np.mean(x[-1], axis=0) - np.mean(x[0], axis=0)
    return float(moved @ heading / np.linalg.norm(heading))


