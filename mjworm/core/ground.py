"""The ground law of every engine: ideal spikes, or anisotropic Coulomb friction, solved exactly
per mass over one step (Moreau time stepping; DESIGN.md section 1).

Each mass ``i`` feels the ground force ``R`` (positive pushes forward, uphill: the sign of the
spike force ``F_Z``) besides all its other forces ``F`` (springs, dampers, actuators, weight).
The step is semi-implicit: the free velocity ``v_free = v + dt F / m`` is what the mass would
reach without the ground, and ``v+ = v_free + dt R / m`` with ``R`` taken from the ground's
set-valued law *at the new velocity* ``v+``. So each mass's problem stands alone, and has one
solution.

**Spikes (eq. 2-3)** are ``v+ >= 0, R >= 0, v+ R = 0``: ``v+ = max(v_free, 0)`` and
``R = m (v+ - v_free) / dt`` (:func:`mjworm.core.spikes.spike_step_into`).

**Coulomb friction** with normal force ``N = m g cos(alpha)`` (the slope the mass is on now),
kinetic coefficients ``mu_f`` (motion forward/uphill, ``v > 0``) and ``mu_b`` (backward), static
coefficients ``mu_sf >= mu_f`` and ``mu_sb >= mu_b``::

    v+ > 0:  R = -mu_f N
    v+ < 0:  R = +mu_b N
    v+ = 0:  R in [-mu_sf N, +mu_sb N]

Derivation of the step. Write ``R_hold = -m v_free / dt``: the force that brings the mass to
rest at the end of the step (for a mass at rest, ``v = 0``, it is ``-F``, the force that holds it
against the push ``F``).

1. ``v+ = 0`` needs ``R = R_hold`` inside the static interval: ``-mu_sf N <= R_hold <= mu_sb N``,
   i.e. ``-dt mu_sb N / m <= v_free <= dt mu_sf N / m``. The mass stays (or comes) to rest.
2. ``v+ > 0`` needs ``v+ = v_free - dt mu_f N / m > 0``, i.e. ``v_free > dt mu_f N / m``.
3. ``v+ < 0`` needs ``v+ = v_free + dt mu_b N / m < 0``, i.e. ``v_free < -dt mu_b N / m``.

Since ``mu_f <= mu_sf`` and ``mu_b <= mu_sb``, the ranges of 2 and 3 cover the complement of 1,
and where 1 holds, 2 or 3 may hold too (only for static above kinetic, in the bands
``dt mu_f N/m < v_free <= dt mu_sf N/m`` and its mirror). Case 1 takes precedence there: a
mass stays at rest while the force that holds it is within its static limit in the direction
it is pushed, and breaks away only when that force exceeds the limit; then kinetic friction
opposes the motion, and ``v+`` has the sign of ``v_free`` (``mu_f <= mu_sf``). With this rule the
step has exactly one result:

    v_free >  dt mu_sf N / m:   v+ = v_free - dt mu_f N / m,  R = -mu_f N
    v_free < -dt mu_sb N / m:   v+ = v_free + dt mu_b N / m,  R = +mu_b N
    otherwise:                  v+ = 0,                       R = m (0 - v_free) / dt

A moving mass whose kinetic friction would reverse its velocity within the step (``v > 0``
but ``v_free - dt mu_f N / m <= 0``) falls in the last row: it ends the step at rest, so the
friction does not chatter about zero. Friction never reverses a velocity by itself; only a push
beyond the static limit of the other direction does.

Limits. ``mu_b = inf`` (allowed, and ``mu_sb = inf`` with it) forbids backward motion; with
``mu_f = mu_sf = 0`` as well the law is the ideal spikes, and the kernel then computes the same
numbers as :func:`mjworm.core.spikes.spike_step_into` (bitwise: ``R = m (0 - v_free) / dt`` on
rest, ``v+ = v_free - 0`` and ``R = 0`` on forward motion). Gravity enters ``F`` only through
``-m g sin(alpha)``; ``N`` uses ``cos(alpha) > 0`` (slopes lie in (-90, 90) degrees).

Both engines call :func:`ground_step_into` (the ODE step and MuJoCo's exact mode, through
``qfrc_applied``); :func:`coulomb_velocity` is the per-mass kernel, for a scheme that forms
the free velocity itself.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from mjworm.core.kernel import kernel
from mjworm.core.params import GroundParams
from mjworm.core.spikes import spike_step_into

#: Codes of the ground models in :class:`GroundLaw`.
SPIKES = 0
COULOMB = 1
MODEL_CODES = {"spikes": SPIKES, "coulomb": COULOMB}


class GroundLaw(NamedTuple):
    """The ground law as the compiled step reads it (from :class:`GroundParams`)."""

    model: int  # SPIKES or COULOMB
    mu_forward: float  # -, kinetic, v > 0 (uphill)
    mu_backward: float  # -, kinetic, v < 0 (inf: no backward motion)
    mu_static_forward: float  # -, >= mu_forward
    mu_static_backward: float  # -, >= mu_backward (inf allowed)
    gravity: float  # m/s^2, g of the normal force m g cos(alpha)


def ground_law(ground: GroundParams, gravity: float) -> GroundLaw:
    """The compiled step's :class:`GroundLaw` for a scenario's ``[ground]`` and its g."""
    return GroundLaw(model=MODEL_CODES[ground.model], mu_forward=float(ground.mu_forward),
                     mu_backward=float(ground.mu_backward),
                     mu_static_forward=float(ground.static_forward),
                     mu_static_backward=float(ground.static_backward), gravity=float(gravity))


@kernel(inline="always")
def coulomb_velocity(free: float, normal: float, mass: float, dt: float, mu_forward: float,
                     mu_backward: float, mu_static_forward: float,
                     mu_static_backward: float) -> tuple[float, float]:
    """(v+, R): the velocity after the step and the friction force (N, positive forward).

    ``free`` is the free velocity ``v + dt F / m`` and ``normal`` the normal force N; the
    three cases of the module docstring.
    """
    impulse = dt / mass  # m/s per N
    if free > impulse * (mu_static_forward * normal):
        friction = 0.0 - mu_forward * normal
        return free + impulse * friction, friction
    if free < -(impulse * (mu_static_backward * normal)):
        friction = mu_backward * normal
        return free + impulse * friction, friction
    return 0.0, (mass / dt) * (0.0 - free)


@kernel
def coulomb_step_into(velocity: np.ndarray, force: np.ndarray, mass: float, dt: float,
                      cos_slope: np.ndarray, law: GroundLaw, new_velocity: np.ndarray,
                      ground_force: np.ndarray) -> None:
    """Coulomb friction over one step for (B, N) arrays, in place (:func:`coulomb_velocity`).

    ``force`` is every force but the ground's, ``cos_slope`` (B,) the cosine of each worm's
    slope; writes the new velocities (``new_velocity`` may be ``velocity``) and the ground
    forces.
    """
    for b in range(velocity.shape[0]):
        normal = mass * law.gravity * cos_slope[b]
        for i in range(velocity.shape[1]):
            free = velocity[b, i] + (dt / mass) * force[b, i]
            new, friction = coulomb_velocity(free, normal, mass, dt, law.mu_forward,
                                             law.mu_backward, law.mu_static_forward,
                                             law.mu_static_backward)
            ground_force[b, i] = friction
            new_velocity[b, i] = new


@kernel(inline="always")
def ground_step_into(velocity: np.ndarray, force: np.ndarray, mass: float, dt: float,
                     cos_slope: np.ndarray, law: GroundLaw, new_velocity: np.ndarray,
                     ground_force: np.ndarray) -> None:
    """The ground's step for (B, N) arrays, in place: spikes or Coulomb friction by law.model.

    The spike model runs :func:`mjworm.core.spikes.spike_step_into` itself (today's numbers,
    bitwise).
    """
    if law.model == SPIKES:
        spike_step_into(velocity, force, mass, dt, new_velocity, ground_force)
    else:
        coulomb_step_into(velocity, force, mass, dt, cos_slope, law, new_velocity,
                          ground_force)


def holds_at_rest(slope_deg: float, ground: GroundParams) -> bool:
    """Whether a passive mass at rest stays at rest on the slope under Coulomb friction.

    Its weight pushes it down the slope with ``m g |sin(alpha)|``; the ground holds up to
    ``mu_s m g cos(alpha)``, with the static coefficient of the direction it is pushed: so
    ``tan(alpha) <= mu_static_backward`` uphill and ``-tan(alpha) <= mu_static_forward`` downhill.
    """
    slope = math.tan(math.radians(slope_deg))
    if slope >= 0:
        return slope <= ground.static_backward
    return -slope <= ground.static_forward
