"""The implicit step's linear algebra: the chain's link damping taken inside the step, with
the ground (spikes or Coulomb friction) solved exactly in the same solve.

Over a step ``dt`` the velocity terms of the link forces (the dampers ``d`` and the controller's
``du/dl' = k kappa``, together ``beta_j``, N s/m per link) are taken at the velocity
``v + theta (v+ - v)`` with ``theta`` = :data:`mjworm.core.params.IMPLICIT_THETA` = 1/2 (the
trapezoidal rule), everything else at the start of the step:

    (m I + theta dt D^T diag(beta) D) v+ = (m I + theta dt D^T diag(beta) D) v + dt (f + R)

with ``f`` all forces on the masses but the ground's at the start of the step, ``R`` the
ground's force and ``D`` the chain's difference operator, ``(D v)_j = v_j - v_{j+1}``. The
matrix ``K`` is tridiagonal, symmetric and an M-matrix. The ground law makes this a
complementarity problem that couples the masses through ``K``; for the ideal spikes
(``v+ >= 0``, ``R >= 0``, ``v+ R = 0``) it is solved exactly by Chandrasekaran's algorithm:
hold every mass, release each held mass whose spike would have to pull (R < 0), solve for the
released ones with the others held, and repeat until no held mass pulls; the released set only
grows, so it ends within N solves (usually two or three). Coulomb friction adds sliders with
their kinetic forces (:func:`implicit_ground_step_into`). With ``beta = 0`` the matrix is
diagonal and this is the explicit per-mass law of :mod:`mjworm.core.ground`.

Measured on Example 1 (N = 10) against the explicit scheme at dt = 2.5e-5 s: at dt = 1e-3 s
the end of the step (theta = 1) is 3.6 % off in the peak |u| and moves Example 4's gear shifts
by 3 s; the trapezoidal rule is within 0.01 % and 0.08 s (see docs/timestep.md).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from mjworm.core.ground import SPIKES, GroundLaw
from mjworm.core.kernel import kernel
from mjworm.core.params import IMPLICIT_THETA as THETA

_REST, _FORWARD, _BACKWARD = 0, 1, 2
_LOWER, _DIAG, _UPPER, _RHS, _SCRATCH, _SOLUTION = 0, 1, 2, 3, 4, 5

#: worms whose first solve runs interleaved, row by row (their Thomas chains side by side)
BLOCK = 16


@kernel(inline="always")
def _chain_rows(lower: np.ndarray, diag: np.ndarray, upper: np.ndarray, rhs: np.ndarray,
                velocity: np.ndarray, force: np.ndarray, b: int,
                mass: float, dt: float, link_damping: np.ndarray) -> None:
    """Chain b's tridiagonal matrix (its three diagonals) and right-hand side."""
    n = velocity.shape[1]
    for i in range(n):
        diag[i] = mass
        lower[i] = 0.0
        upper[i] = 0.0
    for j in range(n - 1):
        coupling = THETA * dt * link_damping[b, j]
        diag[j] += coupling
        diag[j + 1] += coupling
        upper[j] = -coupling
        lower[j + 1] = -coupling
    for i in range(n):
        value = diag[i] * velocity[b, i]
        if i > 0:
            value += lower[i] * velocity[b, i - 1]
        if i < n - 1:
            value += upper[i] * velocity[b, i + 1]
        rhs[i] = value + dt * force[b, i]


@kernel(inline="always")
def _forward_row(lower: np.ndarray, diag: np.ndarray, upper: np.ndarray, rhs: np.ndarray,
                 scratch: np.ndarray, solution: np.ndarray, state: np.ndarray, i: int,
                 dt: float, forward: float, backward: float, previous_upper: float,
                 previous_out: float) -> tuple[float, float]:
    """Row i of the Thomas algorithm's elimination on the moving masses (resting ones held).

    ``forward`` and ``backward`` are the kinetic forces ``mu N`` of the sliders, the previous
    values row i - 1's results (0 for the first row); returns row i's, also stored (0 for a
    resting mass). Every case is computed and the row's one chosen, without branches: the
    interleaved solve's masses change from chain to chain, which no branch predictor follows.
    """
    n = state.shape[0]
    mode = state[i]
    value = rhs[i] - dt * forward if mode == _FORWARD else rhs[i] + dt * backward
    below = lower[i] if i > 0 and state[max(i - 1, 0)] != _REST else 0.0
    inverse = 1.0 / (diag[i] - below * previous_upper)
    above = upper[i] if i < n - 1 and state[min(i + 1, n - 1)] != _REST else 0.0
    moving = mode != _REST
    upper_out = above * inverse if moving else 0.0
    out = (value - below * previous_out) * inverse if moving else 0.0
    scratch[i] = upper_out
    solution[i] = out
    return upper_out, out


@kernel(inline="always")
def _back_row(scratch: np.ndarray, solution: np.ndarray, state: np.ndarray, i: int) -> None:
    """Row i (< N - 1) of the Thomas algorithm's back substitution (a resting mass keeps 0)."""
    value = solution[i]
    substituted = value - scratch[i] * solution[i + 1]
    solution[i] = substituted if state[i] != _REST else value


@kernel(inline="always")
def _update_modes(lower: np.ndarray, upper: np.ndarray, rhs: np.ndarray, solution: np.ndarray,
                  state: np.ndarray, b: int, dt: float, normal: float,
                  mu_forward: float, mu_backward: float, static_forward: float,
                  static_backward: float, ground_force: np.ndarray) -> bool:
    """Release the resting masses past their static limits, stop the sliders that would turn.

    Writes the ground forces of the masses that keep their state; True if any changed.
    """
    n = state.shape[0]
    changed = False
    for i in range(n):
        if state[i] == _REST:
            coupled = 0.0  # the row's off-diagonal part times the solution
            if i > 0:
                coupled += lower[i] * solution[i - 1]
            if i < n - 1:
                coupled += upper[i] * solution[i + 1]
            hold = (coupled - rhs[i]) / dt
            if hold < -(static_forward * normal):
                state[i] = _FORWARD
                changed = True
            elif hold > static_backward * normal:
                state[i] = _BACKWARD
                changed = True
            else:
                ground_force[b, i] = hold
        elif state[i] == _FORWARD:
            if solution[i] < 0.0:
                state[i] = _REST
                changed = True
            else:
                ground_force[b, i] = 0.0 - mu_forward * normal
        elif solution[i] > 0.0:
            state[i] = _REST
            changed = True
        else:
            ground_force[b, i] = mu_backward * normal
    return changed


@kernel
def implicit_ground_step_into(velocity: np.ndarray, force: np.ndarray, mass: float, dt: float,
                              link_damping: np.ndarray, cos_slope: np.ndarray, law: GroundLaw,
                              new_velocity: np.ndarray, ground_force: np.ndarray,
                              work: np.ndarray, modes: np.ndarray) -> None:
    """One implicit step of the chains' velocities with the ground solved exactly, in place.

    (B, N) arrays: ``force`` holds all forces but the ground's at the start of the step,
    ``link_damping`` the velocity gain ``beta_j`` of every link (B, N-1), ``cos_slope`` (B,)
    the normal force's slope. Writes the velocity after the step (``new_velocity``, which may
    be ``velocity``) and the ground forces (positive forward). ``work`` is a (W, 6, N) buffer
    for blocks of W chains and ``modes`` a (B, N) int buffer that keeps each mass's rest /
    slide state between steps.

    Each mass rests (``v+ = 0``, its ground force whatever holds it, within the static limits
    ``[-mu_sf N, mu_sb N]``), slides forward (``v+ > 0``, ``-mu_f N``) or backward
    (``v+ < 0``, ``+mu_b N``); the spikes are ``mu_f = mu_sf = 0``, ``mu_b = inf``. Starting
    with every mass at rest it releases each resting mass whose holding force exceeds its
    static limit, solves for the sliders with their kinetic forces, puts back to rest each
    slider whose velocity would turn (no chattering), and repeats until nothing changes. For
    the spikes this is Chandrasekaran's algorithm, exact for the M-matrix; their solution is
    unique, so each step starts from the last step's assignment (usually one solve), and
    falls back to the cold start if that does not settle. That first solve runs for the W
    chains of a block side by side, row by row (their Thomas recurrences are independent, each
    a chain of dependent divisions); a chain whose assignment changes goes on alone. Each
    chain's arithmetic is the same either way. With ``beta = 0`` it is the per-mass law of
    :mod:`mjworm.core.ground`.
    """
    batch, n = velocity.shape
    block = work.shape[0]
    spikes = law.model == SPIKES
    if spikes:
        mu_forward, mu_backward, static_forward, static_backward = 0.0, np.inf, 0.0, np.inf
    else:
        mu_forward, mu_backward = law.mu_forward, law.mu_backward
        static_forward, static_backward = law.mu_static_forward, law.mu_static_backward
    for start in range(0, batch, block):
        stop = min(start + block, batch)
        for b in range(start, stop):
            rows = work[b - start]
            _chain_rows(rows[_LOWER], rows[_DIAG], rows[_UPPER], rows[_RHS], velocity, force, b,
                        mass, dt, link_damping)
        if spikes:  # the first solve from the last step's assignment, the block side by side
            for b in range(start, stop):
                normal = mass * law.gravity * cos_slope[b]
                rows = work[b - start]
                _forward_row(rows[_LOWER], rows[_DIAG], rows[_UPPER], rows[_RHS], rows[_SCRATCH],
                             rows[_SOLUTION], modes[b], 0, dt, mu_forward * normal,
                             mu_backward * normal, 0.0, 0.0)
            for i in range(1, n):
                for b in range(start, stop):
                    rows = work[b - start]
                    normal = mass * law.gravity * cos_slope[b]
                    _forward_row(rows[_LOWER], rows[_DIAG], rows[_UPPER], rows[_RHS],
                                 rows[_SCRATCH], rows[_SOLUTION], modes[b], i, dt,
                                 mu_forward * normal, mu_backward * normal,
                                 rows[_SCRATCH, i - 1], rows[_SOLUTION, i - 1])
            for i in range(n - 2, -1, -1):
                for b in range(start, stop):
                    rows = work[b - start]
                    _back_row(rows[_SCRATCH], rows[_SOLUTION], modes[b], i)
        for b in range(start, stop):
            rows, state = work[b - start], modes[b]
            lower, diag, upper, rhs = rows[_LOWER], rows[_DIAG], rows[_UPPER], rows[_RHS]
            scratch, solution = rows[_SCRATCH], rows[_SOLUTION]
            normal = mass * law.gravity * cos_slope[b]
            forward, backward = mu_forward * normal, mu_backward * normal
            solved = spikes
            settled = spikes and not _update_modes(
                lower, upper, rhs, solution, state, b, dt, normal, mu_forward, mu_backward,
                static_forward, static_backward, ground_force)
            # if that does not settle, and for friction, start with every mass at rest
            for attempt in range(2):
                if settled:
                    break
                if attempt == 1 or not spikes:
                    for i in range(n):
                        state[i] = _REST
                # the block's solve above was the first of attempt 0
                for _ in range(1 if solved and attempt == 0 else 0, 4 * n + 4):
                    # solve for the sliders at their kinetic force, the resting masses held
                    # at 0 (the Thomas algorithm on the rows of the moving masses)
                    previous_upper, previous_out = 0.0, 0.0
                    for i in range(n):
                        previous_upper, previous_out = _forward_row(
                            lower, diag, upper, rhs, scratch, solution, state, i, dt, forward,
                            backward, previous_upper, previous_out)
                    for i in range(n - 2, -1, -1):
                        _back_row(scratch, solution, state, i)
                    if not _update_modes(lower, upper, rhs, solution, state, b, dt, normal,
                                         mu_forward, mu_backward, static_forward,
                                         static_backward, ground_force):
                        settled = True
                        break
            for i in range(n):
                if state[i] == _REST:
                    new_velocity[b, i] = 0.0
                elif state[i] == _FORWARD:
                    new_velocity[b, i] = max(solution[i], 0.0)
                else:
                    new_velocity[b, i] = min(solution[i], 0.0)


class ImplicitWork(NamedTuple):
    """The implicit step's buffers for a batch of B chains of N masses."""

    link_beta: np.ndarray  # N s/m, velocity gain of every link, d + du/dl' (B, N-1)
    link_gain: np.ndarray  # N s/m, the controller's du/dl' as the step uses it (B, N-1)
    start_force: np.ndarray  # N, the actuator forces at the start of the step (B, N-1)
    velocity_before: np.ndarray  # m/s, the velocities at the start of the step (B, N)
    matrix: np.ndarray  # the tridiagonal systems and their solves, a block of W (W, 6, N)
    modes: np.ndarray  # rest / forward / backward of each mass, kept between steps (B, N)


def implicit_work(batch: int, n: int) -> ImplicitWork:
    """Fresh :class:`ImplicitWork` buffers."""
    return ImplicitWork(link_beta=np.zeros((batch, n - 1)), link_gain=np.zeros((batch, n - 1)),
                        start_force=np.zeros((batch, n - 1)),
                        velocity_before=np.zeros((batch, n)),
                        matrix=np.zeros((min(batch, BLOCK), 6, n)),
                        modes=np.zeros((batch, n), dtype=np.int64))


@kernel
def implicit_velocity_step_into(velocity: np.ndarray, force: np.ndarray, mass: float,
                                dt: float, damping: float, link_damping: np.ndarray,
                                saturation: float, cos_slope: np.ndarray, law: GroundLaw,
                                actuator_force: np.ndarray, ground_force: np.ndarray,
                                work: ImplicitWork) -> bool:
    """The implicit step of both engines: new velocities (in place) and the applied forces.

    ``force`` holds every force but the ground's at the start of the step (it is changed
    where an actuator saturates), ``damping`` the links' passive damping d and
    ``link_damping`` the controller's ``du/dl'`` (B, N-1). The link velocity gains
    ``d + du/dl'`` are taken at the end of the step (:func:`implicit_ground_step_into`).
    An actuator whose end-of-step force ``u + (du/dl') (l'+ - l')`` would pass
    ``saturation`` is held at the limit instead (its ``du/dl'`` is then 0) and the step is
    solved again. Afterwards ``work.start_force`` holds the actuator forces of the start of
    the step as used, and ``actuator_force`` the forces the actuators applied. True if an
    actuator saturated (``work.start_force`` then differs from the forces given).
    """
    n = velocity.shape[1]
    before = work.velocity_before
    for b in range(velocity.shape[0]):
        for i in range(n):
            before[b, i] = velocity[b, i]
        for j in range(n - 1):
            work.link_gain[b, j] = link_damping[b, j]
            work.start_force[b, j] = actuator_force[b, j]
            work.link_beta[b, j] = damping + link_damping[b, j]
    any_saturated = False
    for sweep in range(n):
        if sweep > 0:  # solve again from the start of the step, the saturated gains 0
            for b in range(velocity.shape[0]):
                for i in range(n):
                    velocity[b, i] = before[b, i]
                for j in range(n - 1):
                    work.link_beta[b, j] = damping + work.link_gain[b, j]
        implicit_ground_step_into(velocity, force, mass, dt, work.link_beta, cos_slope, law,
                                  velocity, ground_force, work.matrix, work.modes)
        saturated = False
        for b in range(velocity.shape[0]):
            for j in range(n - 1):
                gain = work.link_gain[b, j]
                if gain == 0.0:
                    continue
                change = (velocity[b, j] - before[b, j]) - (velocity[b, j + 1] - before[b, j + 1])
                applied = work.start_force[b, j] + THETA * gain * change
                if abs(applied) > saturation:
                    limit = saturation if applied > 0.0 else -saturation
                    tension = limit - work.start_force[b, j]
                    force[b, j + 1] += tension
                    force[b, j] -= tension
                    work.start_force[b, j] = limit
                    work.link_gain[b, j] = 0.0
                    saturated = True
        if not saturated:
            break
        any_saturated = True
    for b in range(velocity.shape[0]):
        for j in range(n - 1):
            change = (velocity[b, j] - before[b, j]) - (velocity[b, j + 1] - before[b, j + 1])
            actuator_force[b, j] = work.start_force[b, j] + THETA * work.link_gain[b, j] * change
    return any_saturated


@kernel(inline="always")
def damping_correction_into(work: ImplicitWork, velocity: np.ndarray,
                            correction: np.ndarray) -> None:
    """N, the forces that turn the start-of-step damping into the end-of-step one (B, N).

    ``-D^T diag(beta) D (v+ - v)``: added to the start-of-step forces, an explicit velocity
    update lands on the implicit step's velocities (how MuJoCo's Euler step is made to
    integrate the implicit scheme).
    """
    before = work.velocity_before
    for b in range(velocity.shape[0]):
        for i in range(velocity.shape[1]):
            correction[b, i] = 0.0
        for j in range(velocity.shape[1] - 1):
            change = (velocity[b, j] - before[b, j]) - (velocity[b, j + 1] - before[b, j + 1])
            tension = THETA * work.link_beta[b, j] * change
            correction[b, j + 1] += tension
            correction[b, j] -= tension
