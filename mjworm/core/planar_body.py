"""The internal forces of a planar chain of N mass points (groundwork for planar worms and
snakes): axial spring-damper links with an actuator each, and a bending joint at each inner
point with a rotational spring-damper and a bending actuator.

Positions ``x`` are (N, 2) in the ramp's plane (x up the slope, y across it), point 0 the head.
Link ``j = 1..N-1`` is ``l_j = x_{j-1} - x_j`` (pointing forward, as in the line worm), of length
``|l_j|`` and direction angle ``phi_j = atan2(l_j,y, l_j,x)``. The bending angle at inner point
``i = 1..N-2`` is ``theta_i = phi_i - phi_{i+1}`` (wrapped to (-pi, pi]): positive when the chain
turns left (counter-clockwise) going from the tail to the head.

**Axial.** ``S_j = c (|l_j| - l0) + d d|l_j|/dt + u_j`` (a tension for ``S_j > 0``, as in eq. 4)
pulls the link's ends together: ``-S_j e_j`` on ``x_{j-1}`` and ``+S_j e_j`` on ``x_j``, with
``e_j = l_j / |l_j|``. On a straight chain along x these are the line worm's link forces.

**Bending.** The moment ``M_i = k_b (theta_i - theta0_i) + d_b dtheta_i/dt + tau_i`` acts on the
points through the gradient of the angle, ``F_k = -M_i d theta_i / d x_k``, with
``d phi_j / d x_{j-1} = perp(l_j) / |l_j|^2 = -d phi_j / d x_j`` and ``perp(a) = (-a_y, a_x)``.
For a spring alone this is ``-grad U`` of ``U = k_b (theta_i - theta0_i)^2 / 2``; like the axial
forces, the forces of a moment sum to zero and have no net torque (they are internal).

This module imports no MuJoCo.
"""

from __future__ import annotations

import math

import numpy as np

from mjworm.core.kernel import kernel
from mjworm.core.planar_ground import planar_coulomb_velocity


@kernel(inline="always")
def _wrap(angle: float) -> float:
    """An angle in (-pi, pi]."""
    return angle - 2.0 * math.pi * math.ceil((angle - math.pi) / (2.0 * math.pi))


@kernel(inline="always")
def _joint(x: np.ndarray, v: np.ndarray, i: int) -> tuple[float, float]:
    """theta_i and dtheta_i/dt of inner point i."""
    # link i (x_{i-1} - x_i) and link i+1 (x_i - x_{i+1}), and their rates
    ax, ay = x[i - 1, 0] - x[i, 0], x[i - 1, 1] - x[i, 1]
    bx, by = x[i, 0] - x[i + 1, 0], x[i, 1] - x[i + 1, 1]
    dax, day = v[i - 1, 0] - v[i, 0], v[i - 1, 1] - v[i, 1]
    dbx, dby = v[i, 0] - v[i + 1, 0], v[i, 1] - v[i + 1, 1]
    angle = _wrap(math.atan2(ay, ax) - math.atan2(by, bx))
    # dphi/dt = (l x dl/dt) / |l|^2 (the planar cross product)
    rate = (ax * day - ay * dax) / (ax * ax + ay * ay) \
        - (bx * dby - by * dbx) / (bx * bx + by * by)
    return angle, rate


@kernel
def bending_angles_into(x: np.ndarray, v: np.ndarray, angle: np.ndarray,
                        rate: np.ndarray) -> None:
    """theta_i and dtheta_i/dt of the inner points i = 1..N-2, into (N-2,) arrays."""
    for i in range(1, x.shape[0] - 1):
        angle[i - 1], rate[i - 1] = _joint(x, v, i)


@kernel
def chain_forces_into(x: np.ndarray, v: np.ndarray, rest_length: float, stiffness: float,
                      damping: float, axial_force: np.ndarray, bending_stiffness: float,
                      bending_damping: float, rest_angle: np.ndarray,
                      bending_torque: np.ndarray, out: np.ndarray) -> None:
    """N, the internal forces on every point (N, 2) into ``out``: the axial links with their
    actuator forces ``axial_force`` (N-1,) and the bending joints with their rest angles
    ``rest_angle`` (N-2,) and actuator torques ``bending_torque`` (N-2,) in N m."""
    n = x.shape[0]
    for k in range(n):
        out[k, 0] = 0.0
        out[k, 1] = 0.0
    for j in range(1, n):
        lx, ly = x[j - 1, 0] - x[j, 0], x[j - 1, 1] - x[j, 1]
        length = math.sqrt(lx * lx + ly * ly)
        ex, ey = lx / length, ly / length
        length_rate = (v[j - 1, 0] - v[j, 0]) * ex + (v[j - 1, 1] - v[j, 1]) * ey
        tension = stiffness * (length - rest_length) + damping * length_rate + axial_force[j - 1]
        out[j - 1, 0] -= tension * ex
        out[j - 1, 1] -= tension * ey
        out[j, 0] += tension * ex
        out[j, 1] += tension * ey
    for i in range(1, n - 1):
        angle, rate = _joint(x, v, i)
        moment = bending_stiffness * (angle - rest_angle[i - 1]) \
            + bending_damping * rate + bending_torque[i - 1]
        # theta_i = phi_i - phi_{i+1}: phi_i of link i (x_{i-1} - x_i), phi_{i+1} of link i+1
        for sign, head, tail in ((1.0, i - 1, i), (-1.0, i, i + 1)):
            lx, ly = x[head, 0] - x[tail, 0], x[head, 1] - x[tail, 1]
            scale = sign * moment / (lx * lx + ly * ly)
            # d phi / d x_head = perp(l) / |l|^2, d phi / d x_tail = -perp(l) / |l|^2
            out[head, 0] -= scale * (-ly)
            out[head, 1] -= scale * lx
            out[tail, 0] += scale * (-ly)
            out[tail, 1] += scale * lx


@kernel(inline="always")
def _tangent(x: np.ndarray, i: int) -> tuple[float, float]:
    """The body's unit forward direction at point i: the mean direction of its links (the
    head's and the tail's one link)."""
    n = x.shape[0]
    tx, ty = 0.0, 0.0
    for j in (i, i + 1):  # link j = x_{j-1} - x_j touches point i for j = i and j = i + 1
        if 1 <= j <= n - 1:
            lx, ly = x[j - 1, 0] - x[j, 0], x[j - 1, 1] - x[j, 1]
            length = math.sqrt(lx * lx + ly * ly)
            tx += lx / length
            ty += ly / length
    norm = math.sqrt(tx * tx + ty * ty)
    return tx / norm, ty / norm


@kernel
def planar_step_into(x: np.ndarray, v: np.ndarray, force: np.ndarray, mass: float, dt: float,
                     gravity: float, sin_slope: float, cos_slope: float, mu_forward: float,
                     mu_backward: float, mu_lateral: float, mu_static_forward: float,
                     mu_static_backward: float, mu_static_lateral: float,
                     ground_force: np.ndarray) -> None:
    """One symplectic Euler step of the planar chain on the planar Coulomb ground, in place.

    ``force`` (N, 2) holds every force but the weight and the ground (the chain's, from
    :func:`chain_forces_into`); the weight pulls each point down the slope (-x) with
    ``m g sin(alpha)``; each point's free velocity is resolved in its body frame
    (:func:`_tangent`) by :func:`mjworm.core.planar_ground.planar_coulomb_velocity`. Writes
    the ground forces (N, 2, in the ramp's frame) and the new v, then x += dt v.
    """
    normal = mass * gravity * cos_slope
    impulse = dt / mass
    for i in range(x.shape[0]):
        tx, ty = _tangent(x, i)
        free_x = v[i, 0] + impulse * (force[i, 0] - mass * gravity * sin_slope)
        free_y = v[i, 1] + impulse * force[i, 1]
        free_t = free_x * tx + free_y * ty
        free_n = free_y * tx - free_x * ty  # the lateral axis n = t turned by +90 degrees
        u, w, force_t, force_n = planar_coulomb_velocity(
            free_t, free_n, normal, mass, dt, mu_forward, mu_backward, mu_lateral,
            mu_static_forward, mu_static_backward, mu_static_lateral)
        v[i, 0] = u * tx - w * ty
        v[i, 1] = u * ty + w * tx
        ground_force[i, 0] = force_t * tx - force_n * ty
        ground_force[i, 1] = force_t * ty + force_n * tx
    for i in range(x.shape[0]):
        x[i, 0] += dt * v[i, 0]
        x[i, 1] += dt * v[i, 1]
