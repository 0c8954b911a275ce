"""Anisotropic Coulomb friction in the ramp's plane, exact per mass over one step: the ground
of a planar body (worm.body = "planar"; docs/planar.md).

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

   solved by Newton's method kept inside the quarter of ``phi`` with the signs of
   ``(f_t, f_n)``, which ``u+`` and ``w+`` keep (:func:`planar_coulomb_velocity`). It has
   one solution: ``v+`` minimises the strictly convex
   ``m |v - v_free|^2 / 2 + dt N sqrt(a^2 u^2 + c^2 w^2)``.

**The 1D limit.** A free velocity along ``t`` (``f_n = 0``) is the 1D law exactly: the kernel
then calls :func:`mjworm.core.ground.coulomb_velocity` itself, so a straight body pushed along
its axis gives today's numbers bitwise (and ``R_n = 0``).

Two more friction sets share the step (:class:`PlanarGround`, ``ground.friction_set``):
the **box** (each direction its own 1D law, :func:`box_coulomb_velocity`) and the
**directional** law of the slithering-snake literature and PyElastica
(:func:`directional_coulomb_velocity`); docs/planar.md derives all three.

This module imports no MuJoCo.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from mjworm.core.ground import coulomb_velocity
from mjworm.core.kernel import kernel
from mjworm.core.params import GroundParams
from mjworm.core.spikes import spike_velocity
from mjworm.errors import ParameterError

#: The most steps of the sliding direction's solve (Newton's, bracketed; a bisection alone
#: would take these to narrow pi/2 to 1e-16 rad).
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
        # Newton's method on g, kept inside the bracket (a bisection step where it would
        # leave it): g falls through its one root in the quarter
        phi = 0.5 * (low + high)
        for _ in range(BISECTION_STEPS):
            value = _mismatch(phi, free_t, free_n, kn, a, c)
            if value > 0.0:
                low = phi
            else:
                high = phi
            cos, sin = math.cos(phi), math.sin(phi)
            slope = (-sin * (free_n - kn * c * sin) - kn * c * cos * cos) / a \
                - (cos * (free_t - kn * a * cos) + kn * a * sin * sin) / c
            new = phi - value / slope if slope != 0.0 else 0.5 * (low + high)
            if not low <= new <= high:
                new = 0.5 * (low + high)
            if abs(new - phi) <= 1e-15:
                phi = new
                break
            phi = new
        force_t = -normal * a * math.cos(phi)
        force_n = -normal * c * math.sin(phi)
        return free_t + k * force_t, free_n + k * force_n, force_t, force_n
    # backward sliding forbidden (mu_backward = inf): u+ = 0, the lateral part slides
    force_n = -normal * c if free_n > 0.0 else normal * c
    w = free_n + k * force_n
    if (w > 0.0) != (free_n > 0.0):
        w, force_n = 0.0, (mass / dt) * (0.0 - free_n)
    return 0.0, w, (mass / dt) * (0.0 - free_t), force_n


#: Codes of the friction sets in :class:`PlanarGround` (``ground.friction_set``), and of the
#: spikes (``ground.model = "spikes"``), whose set is that of :func:`spiked_velocity`.
ELLIPSE, BOX, DIRECTIONAL, SPIKES = 0, 1, 2, 3
FRICTION_SET_CODES = {"ellipse": ELLIPSE, "box": BOX, "directional": DIRECTIONAL}


class PlanarGround(NamedTuple):
    """The planar ground law as the compiled steps read it (from ``[ground]``)."""

    mu_forward: float  # -, kinetic, along the tangent forward
    mu_backward: float  # -, kinetic, along the tangent backward (inf: no backward motion)
    mu_lateral: float  # -, kinetic, across the tangent
    mu_static_forward: float  # -
    mu_static_backward: float  # -
    mu_static_lateral: float  # -
    friction_set: int  # ELLIPSE, BOX, DIRECTIONAL, or SPIKES
    gravity: float  # m/s^2, g of the normal force m g cos(alpha)


def planar_ground(ground: GroundParams, gravity: float) -> PlanarGround:
    """The compiled steps' :class:`PlanarGround` for a scenario's ``[ground]`` and its g."""
    if ground.mu_lateral is None:
        raise ParameterError("ground.mu_lateral", None,
                             "a planar body needs the coefficient across its axis")
    return PlanarGround(mu_forward=float(ground.mu_forward),
                        mu_backward=float(ground.mu_backward),
                        mu_lateral=float(ground.mu_lateral),
                        mu_static_forward=float(ground.static_forward),
                        mu_static_backward=float(ground.static_backward),
                        mu_static_lateral=float(ground.static_lateral),
                        friction_set=SPIKES if ground.model == "spikes"
                        else FRICTION_SET_CODES[ground.friction_set],
                        gravity=float(gravity))


@kernel(inline="always")
def box_coulomb_velocity(free_t: float, free_n: float, normal: float, mass: float, dt: float,
                         law: PlanarGround) -> tuple[float, float, float, float]:
    """(u+, w+, R_t, R_n) on the box friction set: the product of the 1D sets along and across
    the tangent, so that each part is the 1D law of :mod:`mjworm.core.ground` on its own.

    Maximum dissipation on a product set separates (``max_R -R . v`` is a sum of a term in
    ``R_t`` and one in ``R_n``), and so does the step: ``u+`` solves the 1D problem with the
    forward and backward coefficients, ``w+`` the one with the lateral coefficient. This is
    PyElastica's anisotropic plane (its kinetic parts act independently), made exact per step.
    """
    u, force_t = coulomb_velocity(free_t, normal, mass, dt, law.mu_forward, law.mu_backward,
                                  law.mu_static_forward, law.mu_static_backward)
    w, force_n = coulomb_velocity(free_n, normal, mass, dt, law.mu_lateral, law.mu_lateral,
                                  law.mu_static_lateral, law.mu_static_lateral)
    return u, w, force_t, force_n


@kernel(inline="always")
def spiked_velocity(free_t: float, free_n: float, normal: float, mass: float, dt: float,
                    law: PlanarGround) -> tuple[float, float, float, float]:
    """(u+, w+, R_t, R_n) on spikes: along the tangent the ideal spike of the paper's eq. 2-3
    (:func:`mjworm.core.spikes.spike_velocity`: no backward motion, no forward friction, a
    holding force ``R_t >= 0`` of any size), across it Coulomb friction with ``mu_lateral``.

    The force set is the product of the half-line ``R_t >= 0`` and the interval
    ``|R_n| <= mu_l N``: maximum dissipation on a product set separates into the two 1D
    problems (as on the box), and each is solved exactly over the step. Along the axis
    (``free_n = 0``) it is the line worm's spike, bitwise.
    """
    u, force_t = spike_velocity(free_t, mass, dt)
    w, force_n = coulomb_velocity(free_n, normal, mass, dt, law.mu_lateral, law.mu_lateral,
                                  law.mu_static_lateral, law.mu_static_lateral)
    return u, w, force_t, force_n


@kernel(inline="always")
def planar_ground_velocity(free_t: float, free_n: float, normal: float, mass: float,
                           dt: float, law: PlanarGround) -> tuple[float, float, float, float]:
    """(u+, w+, R_t, R_n) of one mass under the law's friction set."""
    if law.friction_set == SPIKES:
        return spiked_velocity(free_t, free_n, normal, mass, dt, law)
    if law.friction_set == BOX:
        return box_coulomb_velocity(free_t, free_n, normal, mass, dt, law)
    if law.friction_set == DIRECTIONAL:
        return directional_coulomb_velocity(free_t, free_n, normal, mass, dt, law)
    return planar_coulomb_velocity(free_t, free_n, normal, mass, dt, law.mu_forward,
                                   law.mu_backward, law.mu_lateral, law.mu_static_forward,
                                   law.mu_static_backward, law.mu_static_lateral)


#: The most Newton steps of the directional law's slip speed (it converges in 2 to 4).
SPEED_STEPS = 60


@kernel(inline="always")
def directional_coulomb_velocity(free_t: float, free_n: float, normal: float, mass: float,
                                 dt: float, law: PlanarGround
                                 ) -> tuple[float, float, float, float]:
    """(u+, w+, R_t, R_n) of the directional law: a sliding mass feels
    ``R = -N (mu_t(u) u t + mu_l w n) / |v|``, each coefficient weighing the cosine of the slip
    direction along its axis (Hu, Nirody, Scott & Shelley 2009; PyElastica 1.0's
    ``AnisotropicFrictionalPlane``), with ``mu_t`` forward or backward by the sign of ``u``.

    Exact over the step: ``v+ = rho e`` (``rho > 0``, ``|e| = 1``) solves
    ``(rho + k N mu_t) e_t = f_t`` and ``(rho + k N mu_l) e_n = f_n`` with ``k = dt / m``, so
    ``(f_t / (rho + k N mu_t))^2 + (f_n / (rho + k N mu_l))^2 = 1``: its left side falls with
    ``rho``, and a root ``rho > 0`` exists exactly when the holding force lies outside the
    ellipse ``(R_t / mu_t)^2 + (R_n / mu_l)^2 <= N^2``. Inside the static ellipse the mass
    stays at rest. The law is not of maximum dissipation (the force is not normal to that
    ellipse unless ``mu_t = mu_l``); along either axis it is the 1D law.
    """
    if free_n == 0.0:  # along the axis: the 1D law, bitwise
        u, force = coulomb_velocity(free_t, normal, mass, dt, law.mu_forward, law.mu_backward,
                                    law.mu_static_forward, law.mu_static_backward)
        return u, 0.0, force, 0.0
    if free_t == 0.0:  # across the axis: the 1D law with the lateral coefficients
        w, force = coulomb_velocity(free_n, normal, mass, dt, law.mu_lateral, law.mu_lateral,
                                    law.mu_static_lateral, law.mu_static_lateral)
        return 0.0, w, 0.0, force
    hold_t = (mass / dt) * (0.0 - free_t)
    hold_n = (mass / dt) * (0.0 - free_n)
    if _inside(hold_t, hold_n, normal, law.mu_static_forward, law.mu_static_backward,
               law.mu_static_lateral):
        return 0.0, 0.0, hold_t, hold_n
    k = dt / mass
    mu_t = law.mu_forward if free_t >= 0.0 else law.mu_backward
    if math.isinf(mu_t):  # no backward motion: u+ = 0, the lateral part slides alone
        w, force_n = coulomb_velocity(free_n, normal, mass, dt, law.mu_lateral, law.mu_lateral,
                                      law.mu_static_lateral, law.mu_static_lateral)
        return 0.0, w, hold_t, force_n
    a, c = k * normal * mu_t, k * normal * law.mu_lateral
    # Newton's method on psi(rho) - 1 with psi = q^(-1/2), q = (f_t/(rho+a))^2 +
    # (f_n/(rho+c))^2: psi is rho + a over |f| for a = c (linear), and nearly so otherwise.
    # The root lies in [|f| - max(a, c), |f| - min(a, c)] (and rho > 0); steps stay inside.
    speed = math.sqrt(free_t * free_t + free_n * free_n)
    low, high = max(0.0, speed - max(a, c)), speed - min(a, c)
    rho = low
    for _ in range(SPEED_STEPS):
        et, en = free_t / (rho + a), free_n / (rho + c)
        q = et * et + en * en
        dq = -2.0 * (et * et / (rho + a) + en * en / (rho + c))
        psi = 1.0 / math.sqrt(q)
        if psi < 1.0:
            low = rho
        else:
            high = rho
        step = (psi - 1.0) / (-0.5 * psi / q * dq)  # -(psi - 1) / psi'
        new = rho - step
        if not low <= new <= high:
            new = 0.5 * (low + high)
        if abs(new - rho) <= 1e-15 * (rho + a):
            rho = new
            break
        rho = new
    et, en = free_t / (rho + a), free_n / (rho + c)
    norm = math.sqrt(et * et + en * en)
    et, en = et / norm, en / norm
    force_t = -normal * mu_t * et
    force_n = -normal * law.mu_lateral * en
    return free_t + k * force_t, free_n + k * force_n, force_t, force_n
