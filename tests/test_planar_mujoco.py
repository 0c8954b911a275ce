"""The planar chain in MuJoCo against the ODE's point-mass chain (groundwork for planar worms):
the same initial shape, springs and dampers in free space give the same motion."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from mjworm.core.planar_body import chain_forces_into
from mjworm.engines.mujoco.planar import planar_chain_spec, point_positions

N, MASS, L0, C, D, KB, DB = 5, 1.0, 1.0, 10.0, 0.5, 2.0, 0.1


def ode_motion(x0: np.ndarray, v0: np.ndarray, dt: float, steps: int) -> np.ndarray:
    """RK4 of m x'' = F(x, x') with the chain's internal forces alone."""
    zeros_axial, zeros_bend = np.zeros(N - 1), np.zeros(N - 2)
    force = np.empty_like(x0)

    def accel(x, v):
        force[:] = 0.0
        chain_forces_into(x, v, L0, C, D, zeros_axial, KB, DB, zeros_bend, zeros_bend, force,
                          np.zeros((N - 1, 4)))
        return force / MASS

    x, v = x0.copy(), v0.copy()
    for _ in range(steps):
        k1x, k1v = v, accel(x, v)
        k2x, k2v = v + 0.5 * dt * k1v, accel(x + 0.5 * dt * k1x, v + 0.5 * dt * k1v)
        k3x, k3v = v + 0.5 * dt * k2v, accel(x + 0.5 * dt * k2x, v + 0.5 * dt * k2v)
        k4x, k4v = v + dt * k3v, accel(x + dt * k3x, v + dt * k3v)
        x = x + dt / 6 * (k1x + 2 * k2x + 2 * k3x + k4x)
        v = v + dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
    return x


def test_mujoco_and_the_point_mass_chain_move_alike() -> None:
    spec = planar_chain_spec(N, mass=MASS, rest_length=L0, stiffness=C, damping=D,
                             bending_stiffness=KB, bending_damping=DB)
    model = spec.compile()
    model.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    data = mujoco.MjData(model)
    rng = np.random.default_rng(5)
    for i in range(1, N):
        data.joint(f"axial_{i}").qpos = rng.uniform(-0.2, 0.2)
    for i in range(1, N - 1):
        data.joint(f"bend_{i}").qpos = rng.uniform(-0.6, 0.6)
    data.joint("heading").qpos = 0.4
    mujoco.mj_forward(model, data)
    x0 = point_positions(model, data, N)
    links = x0[:-1] - x0[1:]
    lengths = np.linalg.norm(links, axis=1)
    assert lengths == pytest.approx([L0 + data.joint(f"axial_{i}").qpos[0]
                                     for i in range(1, N)], abs=1e-12)
    dt, steps = model.opt.timestep, 10000  # 1 s
    for _ in range(steps):
        mujoco.mj_step(model, data)
    ours = ode_motion(x0, np.zeros_like(x0), dt, steps)
    theirs = point_positions(model, data, N)
    assert np.abs(theirs - x0).max() > 0.05  # it moved
    np.testing.assert_allclose(theirs, ours, atol=1e-8)  # measured 3.4e-10 m after 1 s
