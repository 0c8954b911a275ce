"""The analytic backend of the planar body: the point-mass chain of
:mod:`mjworm.core.planar_body` integrated with numba, for a batch of chains at once.

``m x_k'' = F_k (links and bending joints) + R_k (the ground) - m g sin(alpha) e_x`` in the
ramp's plane. The step is semi-implicit (symplectic) Euler as the line worm's: the chain's
forces at the start of the step, the free velocity ``v + dt F / m``, the planar ground solved
exactly per point in its body frame (:func:`mjworm.core.planar_body.ground_velocity_into`),
then ``x += dt v+``. :func:`mjworm.core.bodies.planar.planar_physics_step` is registered here for
:class:`PlanarOdeState`.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import types
from numba.extending import overload

from mjworm.core.bodies.planar import planar_physics_step
from mjworm.core.kernel import KERNEL_OPTIONS, kernel
from mjworm.core.params import Scenario
from mjworm.core.planar_body import chain_forces_into, planar_step_into
from mjworm.core.planar_ground import PlanarGround, planar_ground
from mjworm.errors import SimulationDiverged


class PlanarOdeState(NamedTuple):
    """The planar ODE physics as :func:`mjworm.core.loop.closed_loop_run` steps it."""

    x: np.ndarray  # m, (B, N, 2)
    v: np.ndarray  # m/s, (B, N, 2)
    force: np.ndarray  # N, work buffer (N, 2): the chain's forces on one chain
    links: np.ndarray  # work buffer (N-1, 4): one chain's link frames
    rest_angle: np.ndarray  # rad, (N-2,) zeros: the joints' rest angles
    mass: float  # kg, every point
    stiffness: float  # N/m
    damping: float  # N s/m
    rest_length: float  # m
    bending_stiffness: float  # N m/rad
    bending_damping: float  # N m s/rad
    dt: float  # s
    ground: PlanarGround


@kernel(inline="always")
def planar_ode_step(state: PlanarOdeState, axial_force: np.ndarray,
                    bending_torque: np.ndarray, sin_slope: np.ndarray, cos_slope: np.ndarray,
                    ground_force: np.ndarray) -> bool:
    """One symplectic Euler step of every chain, each on its slope, with the exact planar
    ground."""
    x, v, force = state.x, state.v, state.force
    for b in range(x.shape[0]):
        weight = -state.mass * state.ground.gravity * sin_slope[b]
        for k in range(x.shape[1]):
            force[k, 0] = weight
            force[k, 1] = 0.0
        chain_forces_into(x[b], v[b], state.rest_length, state.stiffness, state.damping,
                          axial_force[b], state.bending_stiffness, state.bending_damping,
                          state.rest_angle, bending_torque[b], force, state.links)
        planar_step_into(x[b], v[b], force, state.mass, state.dt, cos_slope[b], state.ground,
                         ground_force[b], state.links)
    return True


@overload(planar_physics_step, inline="always", jit_options=KERNEL_OPTIONS)
def _planar_ode_physics_step(state, axial_force, bending_torque, sin_slope, cos_slope,
                             ground_force):
    if isinstance(state, types.BaseNamedTuple) and state.instance_class is PlanarOdeState:
        return lambda state, axial_force, bending_torque, sin_slope, cos_slope, ground_force: \
            planar_ode_step(state, axial_force, bending_torque, sin_slope, cos_slope,
                            ground_force)
    return None


class PlanarOdePhysics:
    """Planar chains on the ramp's plane, integrated with numba; positions (B, N, 2)."""

    def __init__(self, scenario: Scenario, *, x0: np.ndarray) -> None:
        worm = scenario.worm
        self.x = np.array(x0, dtype=float)
        if self.x.ndim != 3 or self.x.shape[1:] != (worm.n, 2):
            raise ValueError(f"x0 must have shape (batch, {worm.n}, 2), got {self.x.shape}")
        self.v = np.zeros_like(self.x)
        self.ground_force = np.zeros_like(self.x)
        self.state = PlanarOdeState(
            x=self.x, v=self.v, force=np.zeros((worm.n, 2)), links=np.zeros((worm.n - 1, 4)),
            rest_angle=np.zeros(worm.n - 2), mass=float(worm.mass),
            stiffness=float(worm.stiffness), damping=float(worm.damping),
            rest_length=float(worm.rest_length),
            bending_stiffness=float(worm.bending_stiffness),
            bending_damping=float(worm.bending_damping), dt=float(scenario.integration.dt),
            ground=planar_ground(scenario.ground, scenario.ramp.gravity))

    def place(self, x0: np.ndarray) -> None:
        """Put every chain at rest at positions x0 (B, N, 2)."""
        self.x[:] = x0
        self.v[:] = 0.0
        self.ground_force[:] = 0.0

    def set_slope(self, slope_rad: np.ndarray) -> None:
        """Nothing to do: the slope enters each step through sin(alpha) and cos(alpha)."""

    def raise_fault(self, t: float) -> None:
        """The ODE step reports no faults; a non-finite state is caught by the samples."""
        raise SimulationDiverged(t, "the planar ODE step reported a fault")
