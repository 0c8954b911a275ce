"""The planar chain in MuJoCo (groundwork for planar worms and snakes): an MjSpec tree whose
joint coordinates are the chain's link lengths and bending angles.

The head ``point_0`` has two slide joints in the ramp's plane (x up the slope, y across it)
and a hinge about the plane's normal (its heading). Each next ``point_i`` sits ``l0`` behind the
previous one in that one's frame, with an axial slide joint ``axial_i`` along the link
(``q = |l_i| - l0``: the spring-damper ``c``, ``d`` of the link) and, for the inner points, a
bending hinge ``bend_i`` (``q = theta_i``, the bending angle of
:mod:`mjworm.core.planar_body`, with the rotational spring-damper). The tail has no hinge: it
would turn nothing. Each point is a mass ``m`` with a negligible rotational inertia, so the
joint-space dynamics are the point-mass chain's of :func:`mjworm.core.planar_body.
chain_forces_into`.
"""

from __future__ import annotations

import mujoco
import numpy as np

#: kg m^2, each point's rotational inertia: negligible against m l0^2, positive for MuJoCo.
POINT_INERTIA = 1e-9


def planar_chain_spec(n: int, *, mass: float, rest_length: float, stiffness: float,
                      damping: float, bending_stiffness: float, bending_damping: float,
                      gravity: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> mujoco.MjSpec:
    """The MjSpec of a planar chain of ``n`` points (see the module docstring)."""
    if n < 2:
        raise ValueError(f"n = {n}: a chain needs at least 2 points")
    spec = mujoco.MjSpec()
    spec.option.gravity = list(gravity)
    spec.option.timestep = 1e-4
    parent = spec.worldbody
    for i in range(n):
        body = parent.add_body(name=f"point_{i}", pos=[0.0 if i == 0 else -rest_length, 0, 0])
        body.mass = mass
        body.ipos = [0.0, 0.0, 0.0]  # the mass at the point itself
        body.inertia = [POINT_INERTIA] * 3
        body.explicitinertial = True
        if i == 0:
            for name, axis in (("x", [1, 0, 0]), ("y", [0, 1, 0])):
                body.add_joint(name=f"root_{name}", type=mujoco.mjtJoint.mjJNT_SLIDE,
                               axis=axis)
            body.add_joint(name="heading", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, 1])
        else:
            # -x in the parent's frame points back along the link: q > 0 lengthens it
            axial = body.add_joint(name=f"axial_{i}", type=mujoco.mjtJoint.mjJNT_SLIDE,
                                   axis=[-1, 0, 0])
            axial.stiffness = [stiffness, 0.0, 0.0]  # MuJoCo 4: linear term first
            axial.damping = [damping, 0.0, 0.0]
            if i < n - 1:
                # theta_i = phi_i - phi_{i+1}: turning the rest of the chain by -theta
                bend = body.add_joint(name=f"bend_{i}", type=mujoco.mjtJoint.mjJNT_HINGE,
                                      axis=[0, 0, -1])
                bend.stiffness = [bending_stiffness, 0.0, 0.0]
                bend.damping = [bending_damping, 0.0, 0.0]
        body.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.02, 0, 0], contype=0,
                      conaffinity=0, mass=0.0)
        parent = body
    return spec


def point_positions(model: mujoco.MjModel, data: mujoco.MjData, n: int) -> np.ndarray:
    """m, the points' positions in the ramp's plane, (n, 2), head first."""
    ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"point_{i}") for i in range(n)]
    return np.array([data.xpos[i][:2] for i in ids])
