"""The implicit step's linear algebra: the chain's damping taken at the end of the step, with
the spikes solved exactly inside it.

Over a step ``dt`` the velocity terms of the link forces (the dampers ``d`` and the controller's
``k kappa``, together ``beta_j``, N s/m per link) are taken at the end of the step
(backward Euler, as MuJoCo's ``implicitfast`` integrator does), everything else at its start:

    (m I + dt D^T diag(beta) D) v+ = (m I + dt D^T diag(beta) D) v + dt (f + F_Z)

with ``f`` all forces on the masses but the ground at the start of the step and ``D`` the
chain's difference operator, ``(D v)_j = v_j - v_{j+1}``. The matrix ``K`` is tridiagonal,
symmetric and an M-matrix. The ideal spikes make this a linear complementarity problem,
``v+ >= 0``, ``F_Z >= 0``, ``v+ F_Z = 0``, which couples the masses through ``K``; for an
M-matrix it is solved exactly by Chandrasekaran's algorithm: hold every mass, release each
held mass whose spike would have to pull (F_Z < 0), solve for the released ones with the others
held, and repeat until no held mass pulls; the released set only grows, so it ends within N
solves (usually two or three). With ``beta = 0`` the matrix is
diagonal and this is the explicit kernel :func:`mjworm.core.spikes.spike_step_into`.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def _solve_held_into(lower: np.ndarray, diag: np.ndarray, upper: np.ndarray,
                     rhs: np.ndarray, held: np.ndarray, scratch: np.ndarray,
                     out: np.ndarray) -> None:
    """Solve the tridiagonal system with the held unknowns fixed at 0 (Thomas algorithm).

    ``lower[i]`` couples row i to i-1 and ``upper[i]`` to i+1 (lower[0], upper[-1] unused).
    """
    n = diag.shape[0]
    previous_upper = 0.0
    previous_out = 0.0
    for i in range(n):
        if held[i]:
            scratch[i] = 0.0
            out[i] = 0.0
            previous_upper = 0.0
            previous_out = 0.0
            continue
        below = lower[i] if i > 0 and not held[i - 1] else 0.0
        pivot = diag[i] - below * previous_upper
        above = upper[i] if i < n - 1 and not held[i + 1] else 0.0
        scratch[i] = above / pivot
        out[i] = (rhs[i] - below * previous_out) / pivot
        previous_upper = scratch[i]
        previous_out = out[i]
    for i in range(n - 2, -1, -1):
        if not held[i]:
            out[i] -= scratch[i] * out[i + 1]


@njit(cache=True, inline="always")
def _row_times(lower: np.ndarray, upper: np.ndarray, values: np.ndarray, i: int) -> float:
    """Row i of the off-diagonal part of the tridiagonal matrix times ``values``."""
    total = 0.0
    if i > 0:
        total += lower[i] * values[i - 1]
    if i < values.shape[0] - 1:
        total += upper[i] * values[i + 1]
    return total


@njit(cache=True)
def implicit_spike_step_into(velocity: np.ndarray, force: np.ndarray, mass: float, dt: float,
                             link_damping: np.ndarray, new_velocity: np.ndarray,
                             spike_force: np.ndarray, work: np.ndarray,
                             held: np.ndarray) -> None:
    """One implicit step of the chains' velocities with exact spikes, in place, (B, N) arrays.

    ``force`` holds all forces but the spikes at the start of the step, ``link_damping`` the
    velocity gain ``beta_j`` of every link (B, N-1). Writes the velocity after the step
    (``new_velocity``, which may be ``velocity``) and the spike forces. ``work`` is a (6, N)
    buffer and ``held`` an (N,) boolean buffer.
    """
    n = velocity.shape[1]
    lower, diag, upper, rhs, scratch, solution = (work[0], work[1], work[2], work[3], work[4],
                                                  work[5])
    for b in range(velocity.shape[0]):
        for i in range(n):
            diag[i] = mass
            lower[i] = 0.0
            upper[i] = 0.0
        for j in range(n - 1):
            coupling = dt * link_damping[b, j]
            diag[j] += coupling
            diag[j + 1] += coupling
            upper[j] = -coupling
            lower[j + 1] = -coupling
        for i in range(n):
            kv = diag[i] * velocity[b, i]
            if i > 0:
                kv += lower[i] * velocity[b, i - 1]
            if i < n - 1:
                kv += upper[i] * velocity[b, i + 1]
            rhs[i] = kv + dt * force[b, i]
            held[i] = True
        while True:
            _solve_held_into(lower, diag, upper, rhs, held, scratch, solution)
            released = False
            for i in range(n):
                if held[i]:
                    spike_force[b, i] = (_row_times(lower, upper, solution, i) - rhs[i]) / dt
                    if spike_force[b, i] < 0.0:
                        held[i] = False
                        released = True
                else:
                    spike_force[b, i] = 0.0
            if not released:
                break
        for i in range(n):
            new_velocity[b, i] = max(solution[i], 0.0)  # a released mass moves forward
