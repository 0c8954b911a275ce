"""Anisotropic Coulomb friction in the ramp's plane, exact per mass over one step: the ground
of a planar body (groundwork for planar worms and snakes; docs/friction.md).

Each mass has a body frame in the ramp's plane: the unit tangent ``t`` (the body's local
forward direction) and the lateral unit vector ``n`` (``t`` turned by +90 degrees). Its
velocity has the components ``u = v . t`` (forward) and ``w = v . n`` (lateral). The normal
force is ``N = m g cos(alpha)``.

**The friction set.** The ground can push with any force ``R = (R_t, R_n)`` in

    S = { (R_t / mu_t(R_t))^2 + (R_n / mu_l)^2 <= N^2 },   mu_t = mu_b for R_t >= 0, mu_f else,

two half-ellipses glued along ``R_t = 0``: forward friction up to ``mu_f N`` (it opposes forward
motion, so ``R_t < 0``), backward up to ``mu_b N``, lateral up to ``mu_l N``. ``S`` is convex (both
halves share the lateral semi-axis), and for a motion along ``t`` it is the 1D law of
:mod:`mjworm.core.ground`. The static set has the static coefficients in place of the kinetic
ones.

**Maximum dissipation.** A sliding mass gets the force of ``S`` that dissipates most,
``R = argmax_{R in S} (-R . v+)``: on the boundary of the half-ellipse the velocity points into,
``R = -N (a^2 u, c^2 w) / sqrt(a^2 u^2 + c^2 w^2)`` with ``a = mu_f`` (``u > 0``) or ``mu_b``
(``u < 0``) and ``c = mu_l``. For ``a = c`` it is isotropic Coulomb friction.

**The step.** As in 1D, ``v+ = v_free + (dt / m) R``, with ``R`` from the law at ``v+``:

1. The mass stays at rest (``v+ = 0``) if the holding force ``R_hold = -m v_free / dt`` lies in
   the static set.
2. Otherwise it slides, and ``v+`` solves ``v+ = v_free + k R(v+)``, ``k = dt / m``. With the
   boundary point ``P(phi) = N (a cos(phi), c sin(phi))`` (so ``R = -P``) and the set's outward
   normal there, ``d(phi) ~ (cos(phi) / a, sin(phi) / c)``, maximum dissipation says ``v+`` is a
   positive multiple of ``d(phi)``: ``v_free - k P(phi)`` is parallel to ``d(phi)``. That is one
   equation in ``phi``,

       g(phi) = cos(phi) (f_n - k N c sin(phi)) / a - sin(phi) (f_t - k N a cos(phi)) / c = 0,

   solved by bisection on the quarter of ``phi`` with the signs of ``(f_t, f_n)``, which ``u+``
   and ``w+`` keep (:func:`planar_coulomb_velocity`). It has one solution: ``v+`` minimises the
   strictly convex ``m |v - v_free|^2 / 2 + dt N sqrt(a^2 u^2 + c^2 w^2)``.

**The 1D limit.** A free velocity along ``t`` (``f_n = 0``) is the 1D law exactly: the kernel
then calls :func:`mjworm.core.ground.coulomb_velocity` itself, so a straight body pushed along
its axis gives today's numbers bitwise (and ``R_n = 0``).

This module imports no MuJoCo.
"""

from __future__ import annotations

import math

from mjworm.core.ground import coulomb_velocity
from mjworm.core.kernel import kernel

#: Bisection steps of the sliding direction: the bracket of width pi/2 halves to below
#: 1e-16 rad.
BISECTION_STEPS = 60


@kernel(inline="always")
def _inside(force_t: float, force_n: float, normal: float, mu_forward: float,
            mu_backward: float, mu_lateral: float) -> bool:
    """Whether the force (R_t, R_n) lies in the friction set with these coefficients."""
    a = mu_backward if force_t >= 0 else mu_forward
    if force_n == 0.0:
        return abs(force_t) <= a * normal
    if force_t == 0.0:
        return abs(force_n) <= mu_lateral * normal
    if a == 0.0 or mu_lateral == 0.0:
        return False
    if math.isinf(a):
        return abs(force_n) <= mu_lateral * normal
    return (force_t / a) ** 2 + (force_n / mu_lateral) ** 2 <= normal * normal


@kernel(inline="always")
def _mismatch(phi: float, free_t: float, free_n: float, kn: float, a: float,
              c: float) -> float:
    """g(phi) of the module docstring (kn = k N)."""
    cos, sin = math.cos(phi), math.sin(phi)
    return cos * (free_n - kn * c * sin) / a - sin * (free_t - kn * a * cos) / c


@kernel
def planar_coulomb_velocity(free_t: float, free_n: float, normal: float, mass: float,
                            dt: float, mu_forward: float, mu_backward: float,
                            mu_lateral: float, mu_static_forward: float,
                            mu_static_backward: float, mu_static_lateral: float
                            ) -> tuple[float, float, float, float]:
    """(u+, w+, R_t, R_n): the velocity after the step in the body frame and the friction
    force (N; positive forward and to the left), from the free velocity (free_t, free_n).

    The law of the module docstring; ``mu_backward`` (and its static one) may be inf, the
    lateral and forward coefficients are finite and > 0 where the mass can slide that way.
    """
    if free_n == 0.0:  # along the axis: the 1D law, bitwise
        u, force = coulomb_velocity(free_t, normal, mass, dt, mu_forward, mu_backward,
                                    mu_static_forward, mu_static_backward)
        return u, 0.0, force, 0.0
    if free_t == 0.0:  # across the axis: the 1D law with the lateral coefficients
        w, force = coulomb_velocity(free_n, normal, mass, dt, mu_lateral, mu_lateral,
                                    mu_static_lateral, mu_static_lateral)
        return 0.0, w, 0.0, force
    hold_t = (mass / dt) * (0.0 - free_t)
    hold_n = (mass / dt) * (0.0 - free_n)
    if _inside(hold_t, hold_n, normal, mu_static_forward, mu_static_backward,
               mu_static_lateral):
        return 0.0, 0.0, hold_t, hold_n
    k = dt / mass
    kn = k * normal
    c = mu_lateral
    forward = free_t >= 0.0  # u+ has the sign of free_t (it is 0 only for free_t = 0)
    a = mu_forward if forward else mu_backward
    if not math.isinf(a):
        # the quarter of phi with the signs of (free_t, free_n); g > 0 at its low end and
        # g <= 0 at its high end (exactly, from cos and sin there: 0 or +-1)
        if forward:
            low, high = (0.0, 0.5 * math.pi) if free_n > 0.0 else (-0.5 * math.pi, 0.0)
        else:
            low, high = (0.5 * math.pi, math.pi) if free_n > 0.0 else \
                (-math.pi, -0.5 * math.pi)
        for _ in range(BISECTION_STEPS):
            middle = 0.5 * (low + high)
            if _mismatch(middle, free_t, free_n, kn, a, c) > 0.0:
                low = middle
            else:
                high = middle
        phi = 0.5 * (low + high)
        force_t = -normal * a * math.cos(phi)
        force_n = -normal * c * math.sin(phi)
        return free_t + k * force_t, free_n + k * force_n, force_t, force_n
    # backward sliding forbidden (mu_backward = inf): u+ = 0, the lateral part slides
    force_n = -normal * c if free_n > 0.0 else normal * c
    w = free_n + k * force_n
    if (w > 0.0) != (free_n > 0.0):
        w, force_n = 0.0, (mass / dt) * (0.0 - free_n)
    return 0.0, w, (mass / dt) * (0.0 - free_t), force_n
