"""The internal forces of a planar chain of N mass points (the planar body, ``worm.body =
"planar"``): axial spring-damper links with an actuator each, and a bending joint at each inner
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
from mjworm.core.planar_ground import PlanarGround, planar_ground_velocity


@kernel(inline="always")
def link_frames_into(x: np.ndarray, v: np.ndarray, links: np.ndarray) -> None:
    """Each link's unit direction, length and turning rate into ``links`` (N-1, 4): for link
    ``j`` (``x_{j-1} - x_j``, row ``j-1``) ``(e_x, e_y, |l_j|, dphi_j/dt)`` with
    ``dphi/dt = (e x dl/dt) / |l|`` (the planar cross product)."""
    for j in range(1, x.shape[0]):
        lx, ly = x[j - 1, 0] - x[j, 0], x[j - 1, 1] - x[j, 1]
        length = math.sqrt(lx * lx + ly * ly)
        ex, ey = lx / length, ly / length
        dvx, dvy = v[j - 1, 0] - v[j, 0], v[j - 1, 1] - v[j, 1]
        links[j - 1, 0] = ex
        links[j - 1, 1] = ey
        links[j - 1, 2] = length
        links[j - 1, 3] = (ex * dvy - ey * dvx) / length


@kernel(inline="always")
def joint_angle(links: np.ndarray, i: int) -> tuple[float, float]:
    """theta_i and dtheta_i/dt of inner point i from the link frames (:func:`link_frames_into`):
    the angle from link i+1 to link i, in (-pi, pi]."""
    ax, ay = links[i - 1, 0], links[i - 1, 1]
    bx, by = links[i, 0], links[i, 1]
    return math.atan2(bx * ay - by * ax, bx * ax + by * ay), links[i - 1, 3] - links[i, 3]


@kernel
def chain_forces_into(x: np.ndarray, v: np.ndarray, rest_length: float, stiffness: float,
                      damping: float, axial_force: np.ndarray, bending_stiffness: float,
                      bending_damping: float, rest_angle: np.ndarray,
                      bending_torque: np.ndarray, out: np.ndarray, links: np.ndarray) -> None:
    """N, the internal forces on every point (N, 2) added to ``out`` (which holds the other
    forces, or zeros): the axial links with their actuator forces ``axial_force`` (N-1,) and
    the bending joints with their rest angles ``rest_angle`` (N-2,) and actuator torques
    ``bending_torque`` (N-2,) in N m. The link frames are left in ``links`` (N-1, 4)
    (:func:`link_frames_into`). Each point's sum runs in the order of the line worm's
    (:func:`mjworm.engines.ode.applied_forces_into`): its forward link, then its backward one,
    then the bending joints."""
    n = x.shape[0]
    link_frames_into(x, v, links)
    for j in range(1, n):
        ex, ey = links[j - 1, 0], links[j - 1, 1]
        length_rate = (v[j - 1, 0] - v[j, 0]) * ex + (v[j - 1, 1] - v[j, 1]) * ey
        tension = stiffness * (links[j - 1, 2] - rest_length) + damping * length_rate \
            + axial_force[j - 1]
        out[j - 1, 0] -= tension * ex
        out[j - 1, 1] -= tension * ey
        out[j, 0] += tension * ex
        out[j, 1] += tension * ey
    for i in range(1, n - 1):
        angle, rate = joint_angle(links, i)
        moment = bending_stiffness * (angle - rest_angle[i - 1]) \
            + bending_damping * rate + bending_torque[i - 1]
        # theta_i = phi_i - phi_{i+1}: phi_i of link i (x_{i-1} - x_i), phi_{i+1} of link i+1;
        # d phi / d x_head = perp(l) / |l|^2 = perp(e) / |l|, d phi / d x_tail its negative
        for sign, head, row in ((1.0, i - 1, i - 1), (-1.0, i, i)):
            scale = sign * moment / links[row, 2]
            px, py = -links[row, 1], links[row, 0]
            out[head, 0] -= scale * px
            out[head, 1] -= scale * py
            out[head + 1, 0] += scale * px
            out[head + 1, 1] += scale * py


@kernel(inline="always")
def link_tangent(links: np.ndarray, i: int) -> tuple[float, float]:
    """The body's unit forward direction at point i from the link frames: the mean direction
    of its links (the head's and the tail's one link)."""
    last = links.shape[0]  # N - 1 links; point i touches rows i - 1 and i
    if i == 0:
        return links[0, 0], links[0, 1]
    if i == last:
        return links[last - 1, 0], links[last - 1, 1]
    tx, ty = links[i - 1, 0] + links[i, 0], links[i - 1, 1] + links[i, 1]
    norm = math.sqrt(tx * tx + ty * ty)
    return tx / norm, ty / norm


@kernel
def bending_angles_into(x: np.ndarray, v: np.ndarray, angle: np.ndarray, rate: np.ndarray,
                        links: np.ndarray) -> None:
    """theta_i and dtheta_i/dt of the inner points i = 1..N-2, into (N-2,) arrays (the link
    frames into ``links``, (N-1, 4))."""
    link_frames_into(x, v, links)
    for i in range(1, x.shape[0] - 1):
        angle[i - 1], rate[i - 1] = joint_angle(links, i)


@kernel(inline="always")
def ground_velocity_into(links: np.ndarray, free_velocity: np.ndarray, mass: float, dt: float,
                         normal: float, law: PlanarGround, velocity: np.ndarray,
                         ground_force: np.ndarray) -> None:
    """The planar ground over one step for one chain (N, 2), in place: each point's free
    velocity resolved in its body frame (:func:`link_tangent` of the link frames ``links``),
    the law of ``law`` applied (:func:`mjworm.core.planar_ground.planar_ground_velocity`), and
    the new velocity and the ground force (N, in the ramp's frame) written back.
    ``velocity`` may be ``free_velocity``."""
    for i in range(free_velocity.shape[0]):
        tx, ty = link_tangent(links, i)
        free_x, free_y = free_velocity[i, 0], free_velocity[i, 1]
        free_t = free_x * tx + free_y * ty
        free_n = free_y * tx - free_x * ty  # the lateral axis n = t turned by +90 degrees
        u, w, force_t, force_n = planar_ground_velocity(free_t, free_n, normal, mass, dt, law)
        velocity[i, 0] = u * tx - w * ty
        velocity[i, 1] = u * ty + w * tx
        ground_force[i, 0] = force_t * tx - force_n * ty
        ground_force[i, 1] = force_t * ty + force_n * tx


@kernel
def planar_step_into(x: np.ndarray, v: np.ndarray, force: np.ndarray, mass: float, dt: float,
                     cos_slope: float, law: PlanarGround,
                     ground_force: np.ndarray, links: np.ndarray) -> None:
    """One symplectic Euler step of one planar chain on the planar ground, in place.

    ``force`` (N, 2) holds every force but the ground's (the weight, ``-m g sin(alpha)``
    along x, and the chain's, from :func:`chain_forces_into`, which also left the link frames
    in ``links``); the ground is :func:`ground_velocity_into`. Writes the ground forces and
    the new v (the free velocity first, in ``force``'s place), then x += dt v.
    """
    impulse = dt / mass
    for i in range(x.shape[0]):
        force[i, 0] = v[i, 0] + impulse * force[i, 0]
        force[i, 1] = v[i, 1] + impulse * force[i, 1]
    ground_velocity_into(links, force, mass, dt, mass * law.gravity * cos_slope, law, v,
                         ground_force)
    for i in range(x.shape[0]):
        x[i, 0] += dt * v[i, 0]
        x[i, 1] += dt * v[i, 1]


def rod_chain(n: int, *, length: float, radius: float, density: float,
              youngs_modulus: float, damping: float = 1e-4) -> dict[str, float | int | str]:
    """The ``[worm]`` keys of a planar chain of ``n`` points standing for an elastic rod of
    circular cross-section: equal total mass, axial stiffness ``E A`` and bending stiffness
    ``E I`` (``A = pi r^2``, ``I = pi r^4 / 4``).

    Each point has ``m = rho A L / n``, each of the ``n - 1`` links ``l0 = L / (n - 1)`` and
    ``c = E A / l0``, each inner joint ``k_b = E I / l0`` (the discrete rod's bending moment
    ``E I theta / l0``). ``damping`` (N s/m) is the links' own (a rod of PyElastica has none).
    """
    if not isinstance(n, int) or isinstance(n, bool) or n < 3:
        raise ValueError(f"n = {n!r}: a planar chain needs an integer of at least 3 points")
    for name, value in (("length", length), ("radius", radius), ("density", density),
                        ("youngs_modulus", youngs_modulus)):
        if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
            raise ValueError(f"{name} = {value!r}: must be a finite number > 0")
    area = math.pi * radius * radius
    second_moment = math.pi * radius ** 4 / 4.0
    rest_length = length / (n - 1)
    return {"body": "planar", "n": n, "mass": density * area * length / n,
            "stiffness": youngs_modulus * area / rest_length, "damping": float(damping),
            "rest_length": rest_length,
            "bending_stiffness": youngs_modulus * second_moment / rest_length,
            "bending_damping": 0.0}
