"""The analytic backend: eq. 4 integrated with numpy and numba, for a batch of worms at once.

``m x_i'' = S_i - S_{i+1} + F_Z,i - m g sin(alpha)`` with the link force
``S_j = c (l_j - l0) + d l_j' + u_j`` and ``S_0 = S_N = 0``. The step is semi-implicit
(symplectic) Euler, the same scheme as MuJoCo's Euler integrator: the forces are evaluated at
the start of the step, the velocity is updated, then the position with the new velocity. The
ground (the ideal spikes of eq. 2, or Coulomb friction) is solved exactly per mass
(Moreau time stepping, :mod:`mjworm.core.ground`): with the free velocity
``v_free = v + dt F / m``, the spikes give ``v+ = max(v_free, 0)`` and
``F_Z = m (v+ - v_free) / dt``, which at ``v = 0`` is exactly eq. 3.

The compiled closed loop (:func:`mjworm.core.loop.closed_loop_run`) steps an
:class:`OdeState` through :func:`mjworm.core.loop.physics_step`, registered here.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import types
from numba.extending import overload

from mjworm.core.ground import GroundLaw, ground_law, ground_step_into
from mjworm.core.implicit import ImplicitWork, implicit_velocity_step_into, implicit_work
from mjworm.core.kernel import KERNEL_OPTIONS, kernel
from mjworm.core.loop import physics_step, physics_step_once
from mjworm.core.params import GroundParams, WormParams
from mjworm.core.spikes import spike_step_into  # noqa: F401  (re-exported, as before)
from mjworm.errors import SimulationDiverged


@kernel(inline="always")
def applied_forces_into(x: np.ndarray, v: np.ndarray, actuator_force: np.ndarray,
                        sin_slope: np.ndarray, mass: float, stiffness: float, damping: float,
                        rest_length: float, gravity: float, force: np.ndarray) -> None:
    """N, all forces on each mass but the spike force (B, N), in place (eq. 4)."""
    n = x.shape[1]
    for b in range(x.shape[0]):
        weight = -mass * gravity * sin_slope[b]
        for i in range(n):
            force[b, i] = weight
        for j in range(n - 1):
            tension = (stiffness * (x[b, j] - x[b, j + 1] - rest_length)
                       + damping * (v[b, j] - v[b, j + 1]) + actuator_force[b, j])
            force[b, j + 1] += tension
            force[b, j] -= tension


class OdeState(NamedTuple):
    """The ODE physics as :func:`mjworm.core.loop.closed_loop_run` steps it."""

    x: np.ndarray  # m, (B, N)
    v: np.ndarray  # m/s, (B, N)
    force: np.ndarray  # N, work buffer (B, N)
    mass: float  # kg
    stiffness: float  # N/m
    damping: float  # kg/s
    rest_length: float  # m
    gravity: float  # m/s^2
    dt: float  # s
    ground: GroundLaw  # the ground law (spikes or Coulomb friction)
    implicit: bool  # the implicit scheme (link damping at the end of the step)
    saturation: float  # N, the actuators' limit (inf: none), which the implicit step keeps
    work: ImplicitWork  # its buffers


@kernel(inline="always")
def ode_step_into(state: OdeState, actuator_force: np.ndarray, sin_slope: np.ndarray,
                  cos_slope: np.ndarray, spike_force: np.ndarray) -> None:
    """One symplectic Euler step with the exact ground law; updates x, v and spike_force."""
    x, v, force, dt = state.x, state.v, state.force, state.dt
    applied_forces_into(x, v, actuator_force, sin_slope, state.mass, state.stiffness,
                        state.damping, state.rest_length, state.gravity, force)
    ground_step_into(v, force, state.mass, dt, cos_slope, state.ground, v, spike_force)
    for b in range(x.shape[0]):
        for i in range(x.shape[1]):
            x[b, i] += dt * v[b, i]


@kernel(inline="always")
def implicit_ode_step_into(state: OdeState, actuator_force: np.ndarray,
                           link_damping: np.ndarray, sin_slope: np.ndarray,
                           cos_slope: np.ndarray, spike_force: np.ndarray) -> None:
    """One step of the implicit scheme: link damping at the end of the step, exact ground."""
    x, v, force, dt = state.x, state.v, state.force, state.dt
    applied_forces_into(x, v, actuator_force, sin_slope, state.mass, state.stiffness,
                        state.damping, state.rest_length, state.gravity, force)
    implicit_velocity_step_into(v, force, state.mass, dt, state.damping, link_damping,
                                state.saturation, cos_slope, state.ground, actuator_force,
                                spike_force, state.work)
    for b in range(x.shape[0]):
        for i in range(x.shape[1]):
            x[b, i] += dt * v[b, i]


@overload(physics_step, inline="always", jit_options=KERNEL_OPTIONS)
def _ode_physics_step(state, actuator_force, link_damping, sin_slope, cos_slope, spike_force):
    if isinstance(state, types.BaseNamedTuple) and state.instance_class is OdeState:
        def step(state, actuator_force, link_damping, sin_slope, cos_slope, spike_force):
            if state.implicit:
                implicit_ode_step_into(state, actuator_force, link_damping, sin_slope,
                                       cos_slope, spike_force)
            else:
                ode_step_into(state, actuator_force, sin_slope, cos_slope, spike_force)
            return True
        return step
    return None


class OdePhysics:
    """The worm chain on the ramp, integrated with numpy; positions and velocities (B, N).

    It is an engine of :class:`mjworm.core.loop.Physics`: :attr:`state` is what the compiled
    loop steps, and :meth:`step` takes one step of the same kernel from Python.
    """

    def __init__(self, worm: WormParams, *, dt: float, gravity: float, x0: np.ndarray,
                 ground: GroundParams | None = None, scheme: str = "explicit",
                 saturation: float = math.inf) -> None:
        self.worm = worm
        self.dt = float(dt)
        self.gravity = float(gravity)
        self.x = np.array(x0, dtype=float)
        if self.x.ndim != 2 or self.x.shape[1] != worm.n:
            raise ValueError(f"x0 must have shape (batch, {worm.n}), got {self.x.shape}")
        self.v = np.zeros_like(self.x)
        self.spike_force = np.zeros_like(self.x)
        self.ground_force = self.spike_force  # the loop's name for the ground's force
        self.state = OdeState(x=self.x, v=self.v, force=np.zeros_like(self.x), mass=worm.mass,
                              stiffness=worm.stiffness, damping=worm.damping,
                              rest_length=worm.rest_length, gravity=self.gravity, dt=self.dt,
                              ground=ground_law(ground or GroundParams(), self.gravity),
                              implicit=scheme == "implicit", saturation=float(saturation),
                              work=implicit_work(*self.x.shape))

    def step(self, actuator_force: np.ndarray, slope_rad: np.ndarray) -> np.ndarray:
        """Advance one step under forces u (B, N-1) on slopes (B,); returns the ground force."""
        slope = np.broadcast_to(np.asarray(slope_rad, dtype=float), (self.x.shape[0],))
        force = np.array(actuator_force, dtype=float)
        physics_step_once(self.state, force, np.zeros_like(force), np.sin(slope),
                          np.cos(slope), self.spike_force)
        return self.spike_force

    def set_slope(self, slope_rad: np.ndarray) -> None:
        """Nothing to do: the slope enters each step through sin(alpha)."""

    def reset_worm(self, worm: int, x0: np.ndarray) -> None:
        """Put worm ``worm`` back at rest at positions x0 (N,); the other worms untouched."""
        self.x[worm] = x0
        self.v[worm] = 0.0
        self.spike_force[worm] = 0.0
        self.state.force[worm] = 0.0

    def raise_fault(self, t: float) -> None:
        """The ODE step reports no faults; a non-finite state is caught by the run's guard."""
        raise SimulationDiverged(t, "the ODE step reported a fault")
