"""B worms of one task on one engine, advanced a control step at a time as one compiled stretch.

:class:`Worms` is the state behind the suite's observations and rewards: the engine (ODE or
MuJoCo, a batch of B chains), the task's :class:`~mjworm.core.loop.ClosedLoop`, each worm's
peak loads over the last control step, its held actuator forces and its own clock. The
dm-control :class:`mjworm.suite.worm.Physics` holds one worm on MuJoCo; the vector
environment (:class:`mjworm.suite.gym.WormVectorEnv`) holds B on either engine. A control step
is :meth:`Worms.step`: one call of :meth:`ClosedLoop.advance`, so spikes, slope changes, loads
and (in the gait task) the controller and the interval ends run compiled, as in the runner.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from mjworm.core.loop import ClosedLoop, Maxima, Physics
from mjworm.suite import kernels


class Worms:
    """B worms on ``engine``, stepped by ``loop``; row b of every array is worm b.

    ``clock`` counts the loop's steps (the loop's time is ``clock * dt``); each worm counts its
    own steps since its reset in :attr:`steps`, so after :meth:`reset_worm` the worms of a
    batch may be at different times of their episodes.
    """

    def __init__(self, engine: Physics, loop: ClosedLoop, *, builtin_controller: bool = False
                 ) -> None:
        self.engine = engine
        self.dt = loop.dt
        self.batch, self.n = engine.x.shape
        self.clock = 0
        self.steps = np.zeros(self.batch, dtype=np.int64)
        self.held_force = np.zeros((self.batch, self.n - 1))  # N, without the controller
        self.force = np.zeros((self.batch, self.n - 1))  # N, u of the last physics step
        self.peaks = Maxima(spike_force=np.zeros((self.batch, self.n)),
                            actuator_force=np.zeros((self.batch, self.n - 1)),
                            gain=np.zeros(self.batch),
                            bending_torque=np.zeros((self.batch, 0)))
        self.mean_before = self.mean_positions()  # m, at the start of the last control step
        self.x_before = engine.x.copy()  # m, positions at the start of the last control step
        self.attach(loop, builtin_controller)

    def attach(self, loop: ClosedLoop, builtin_controller: bool) -> None:
        """Step with ``loop``: for the slope changes and, if ``builtin_controller``, the forces."""
        if loop.batch != self.batch or loop.n != self.n:
            raise ValueError(f"the loop must hold {self.batch} worm(s) of N = {self.n}")
        self.loop = loop
        self.builtin_controller = bool(builtin_controller)
        loop.controlled = self.builtin_controller

    def mean_positions(self) -> np.ndarray:
        """m, each worm's mean position (B,)."""
        out = np.empty(self.batch)
        kernels.mean_positions_into(self.engine.x, out)
        return out

    def time(self) -> np.ndarray:
        """s, each worm's time since its reset (B,)."""
        return self.steps * self.dt

    def step(self, nstep: int) -> None:
        """Advance every worm ``nstep`` physics steps as one compiled stretch of the loop.

        The held forces apply unless the built-in controller sets them; :attr:`peaks` then
        holds each worm's largest loads over these steps. A fault raises the engine's error.
        """
        loop = self.loop
        peaks = self.peaks
        kernels.begin_step_into(self.engine.x, self.mean_before, self.x_before,
                                peaks.spike_force, peaks.actuator_force, peaks.gain,
                                self.held_force, loop.signals.actuator_force,
                                not self.builtin_controller)
        start = self.clock
        self.clock, _ = loop.advance(self.engine, start, start + nstep, self.peaks)
        kernels.end_step_into(self.steps, self.clock - start, self.force,
                              loop.signals.actuator_force)

    def reset_worm(self, worm: int, x0: np.ndarray, slope_deg: float | None = None) -> None:
        """Start worm ``worm`` over at rest at x0 (N,) on ``slope_deg`` (default the scenario's).

        The loop's row (:meth:`ClosedLoop.reset_worm`, at the loop's current time) and the
        engine's row (``engine.reset_worm``) are reset; the other worms go on.
        """
        self.reset_worms([worm], np.asarray(x0, dtype=float)[None], [slope_deg])

    def reset_worms(self, worms: Sequence[int], x0: np.ndarray,
                    slope_deg: Sequence[float | None]) -> None:
        """:meth:`reset_worm` of each worm of ``worms`` at its row of x0 (k, N) and its slope."""
        x0 = np.asarray(x0, dtype=float)
        t = self.clock * self.dt
        loop = self.loop
        # ClosedLoop.reset_worm ends by updating every worm's slope radians, sine and cosine
        # (O(B)): for k worms at once that is done once, after them, so that a reset of the
        # whole batch costs O(B), not O(B^2) (at B = 10^5 the difference is minutes)
        # and the fresh loop a worm is reset from (which reset_worm keeps and only reads) is
        # built once per start (gait, frequency), not once per worm
        gaits, frequencies = loop._starts  # noqa: SLF001
        fresh = loop._fresh  # noqa: SLF001
        shared: dict[tuple, Any] = {}
        loop._slope_deg_changed = _nothing  # noqa: SLF001 -- shadows the method, see above
        try:
            for worm, start, slope in zip(worms, x0, slope_deg, strict=True):
                worm = int(worm)
                key = (gaits[worm], frequencies[worm])
                if worm not in fresh and key in shared:
                    fresh[worm] = shared[key]
                loop.reset_worm(worm, start, t, slope)
                shared.setdefault(key, fresh[worm])
                self.engine.reset_worm(worm, start)
        finally:
            del loop._slope_deg_changed
            loop._slope_deg_changed()  # noqa: SLF001
        self.engine.set_slope(loop.slope_rad)
        rows = np.asarray(worms, dtype=np.int64)
        self.steps[rows] = 0
        self.held_force[rows] = 0.0
        self.force[rows] = 0.0
        for peak in self.peaks:
            peak[rows] = 0.0
        self.mean_before[rows] = self.mean_positions()[rows]
        self.x_before[rows] = self.engine.x[rows]


def _nothing() -> None:
    """Stands in for :meth:`ClosedLoop._slope_deg_changed` while :meth:`Worms.reset_worms`
    resets many worms."""
