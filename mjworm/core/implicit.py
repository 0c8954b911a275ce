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
#: the rows of the work buffer of a block of chains, (ROWS, N, W): each chain's matrix's
#: diagonal and off-diagonal (``-theta dt beta_j``, the matrix is symmetric), right-hand
#: side, right-hand side with the sliders' kinetic forces, the elimination's upper factors,
#: the solution, and 1 for a moving mass, 0 for a resting one; chain w of the block in
#: column w (the block's chains side by side, which the block's solve runs on in vector
#: registers)
_DIAG, _OFF, _RHS, _VALUE, _SCRATCH, _SOLUTION, _MOVING = 0, 1, 2, 3, 4, 5, 6
ROWS = 7

#: worms whose first solve runs interleaved, row by row (their Thomas chains side by side)
BLOCK = 32


@kernel(inline="always")
def _chain_rows(work: np.ndarray, w: int, velocity: np.ndarray, force: np.ndarray, b: int,
                mass: float, theta_dt: float, dt: float, link_damping: np.ndarray,
                state: np.ndarray, dt_forward: float, dt_backward: float, prologue: bool,
                damping: float, gain: np.ndarray, actuator_force: np.ndarray,
                before: np.ndarray, link_gain: np.ndarray, start_force: np.ndarray) -> None:
    """Chain b's tridiagonal matrix (its diagonal and off-diagonal) and right-hand side.

    In column w of ``work``; also the right-hand side with the kinetic forces of the sliders
    of ``state`` (``dt_forward`` and ``dt_backward`` are ``dt mu N``) and which masses move.
    ``theta_dt`` is ``theta dt``. With ``prologue`` it first keeps the chain's velocities
    (``before``), the controller's ``gain`` (``link_gain``) and ``actuator_force``
    (``start_force``), and writes the link velocity gains ``link_damping = damping + gain``.
    """
    n = velocity.shape[1]
    previous = 0.0  # the coupling of the link before mass i
    for i in range(n):
        coupling = 0.0
        if i < n - 1:
            if prologue:
                link_gain[b, i] = gain[b, i]
                start_force[b, i] = actuator_force[b, i]
                beta = damping + gain[b, i]
                link_damping[b, i] = beta
            else:
                beta = link_damping[b, i]
            coupling = theta_dt * beta
        speed = velocity[b, i]
        if prologue:
            before[b, i] = speed
        diag = mass
        if i > 0:
            diag += previous
        if i < n - 1:
            diag += coupling
        work[_DIAG, i, w] = diag
        work[_OFF, i, w] = -coupling
        value = diag * speed
        if i > 0:
            value += -previous * velocity[b, i - 1]
        if i < n - 1:
            value += -coupling * velocity[b, i + 1]
        rhs = value + dt * force[b, i]
        work[_RHS, i, w] = rhs
        mode = state[i]
        work[_VALUE, i, w] = rhs - dt_forward if mode == _FORWARD else rhs + dt_backward
        work[_MOVING, i, w] = 0.0 if mode == _REST else 1.0
        previous = coupling


@kernel(inline="always")
def _eliminate(diag: float, lower: float, upper: float, value: float, moving: bool,
               below_moving: bool, above_moving: bool, previous_upper: float,
               previous_out: float) -> tuple[float, float]:
    """A row of the Thomas algorithm's elimination on the moving masses (resting ones held).

    ``lower`` and ``upper`` are the row's off-diagonal entries, ``value`` its right-hand side
    with the sliders' kinetic forces, the previous values row i - 1's results (0 for the first
    row); returns the row's (0 for a resting mass). Every case is computed and the row's one
    chosen, without branches: the masses' states change from mass to mass and from chain to
    chain, which no branch predictor follows.
    """
    below = lower if below_moving else 0.0
    inverse = 1.0 / (diag - below * previous_upper)
    above = upper if above_moving else 0.0
    upper_out = above * inverse if moving else 0.0
    out = (value - below * previous_out) * inverse if moving else 0.0
    return upper_out, out


@kernel(inline="always")
def _block_solve(work: np.ndarray, n: int, width: int) -> None:
    """The solve of :func:`_solve` for the first ``width`` chains of ``work``, side by side.

    Row by row, each row for all the chains (independent recurrences, in vector registers),
    with the states in ``work[_MOVING]``. The last row's upper factor (never used) takes the
    row's own state for its neighbour's.
    """
    for w in range(width):
        upper, out = _eliminate(work[_DIAG, 0, w], 0.0, work[_OFF, 0, w], work[_VALUE, 0, w],
                                work[_MOVING, 0, w] != 0.0, False,
                                work[_MOVING, min(1, n - 1), w] != 0.0, 0.0, 0.0)
        work[_SCRATCH, 0, w] = upper
        work[_SOLUTION, 0, w] = out
    for i in range(1, n):
        above = min(i + 1, n - 1)
        for w in range(width):
            upper, out = _eliminate(work[_DIAG, i, w], work[_OFF, i - 1, w], work[_OFF, i, w],
                                    work[_VALUE, i, w], work[_MOVING, i, w] != 0.0,
                                    work[_MOVING, i - 1, w] != 0.0,
                                    work[_MOVING, above, w] != 0.0, work[_SCRATCH, i - 1, w],
                                    work[_SOLUTION, i - 1, w])
            work[_SCRATCH, i, w] = upper
            work[_SOLUTION, i, w] = out
    for i in range(n - 2, -1, -1):
        for w in range(width):
            value = work[_SOLUTION, i, w]
            substituted = value - work[_SCRATCH, i, w] * work[_SOLUTION, i + 1, w]
            work[_SOLUTION, i, w] = substituted if work[_MOVING, i, w] != 0.0 else value


@kernel(inline="always")
def _solve(work: np.ndarray, w: int, state: np.ndarray, dt_forward: float,
           dt_backward: float) -> None:
    """Solve for the sliders at their kinetic forces, the resting masses held at 0.

    The Thomas algorithm on the rows of the moving masses for the chain in column w, the
    solution in ``work[_SOLUTION]``.
    """
    n = state.shape[0]
    previous_upper, previous_out = 0.0, 0.0
    for i in range(n):
        mode = state[i]
        if mode == _REST:  # held at 0: what the elimination gives it, without its division
            previous_upper, previous_out = 0.0, 0.0
            work[_SCRATCH, i, w] = 0.0
            work[_SOLUTION, i, w] = 0.0
            continue
        rhs = work[_RHS, i, w]
        value = rhs - dt_forward if mode == _FORWARD else rhs + dt_backward
        lower = work[_OFF, max(i - 1, 0), w] if i > 0 else 0.0
        below_moving = i > 0 and state[max(i - 1, 0)] != _REST
        above_moving = i < n - 1 and state[min(i + 1, n - 1)] != _REST
        previous_upper, previous_out = _eliminate(
            work[_DIAG, i, w], lower, work[_OFF, i, w], value, mode != _REST, below_moving,
            above_moving, previous_upper, previous_out)
        work[_SCRATCH, i, w] = previous_upper
        work[_SOLUTION, i, w] = previous_out
    for i in range(n - 2, -1, -1):
        if state[i] != _REST:
            work[_SOLUTION, i, w] -= work[_SCRATCH, i, w] * work[_SOLUTION, i + 1, w]


@kernel(inline="always")
def _update_mode(work: np.ndarray, w: int, state: np.ndarray, i: int, b: int, dt: float,
                 release_forward: float, release_backward: float, slide_forward: float,
                 slide_backward: float, ground_force: np.ndarray) -> bool:
    """Release mass i if it rests past its static limits, stop it if it slides and would turn.

    ``release_forward`` and ``release_backward`` are the static limits ``-mu_sf N`` and
    ``mu_sb N``, ``slide_forward`` and ``slide_backward`` the sliders' forces ``0 - mu_f N``
    and ``mu_b N``. Writes its ground force if it keeps its state; True if that changed.
    """
    n = state.shape[0]
    if state[i] == _REST:
        coupled = 0.0  # the row's off-diagonal part times the solution
        if i > 0:
            coupled += work[_OFF, i - 1, w] * work[_SOLUTION, i - 1, w]
        if i < n - 1:
            coupled += work[_OFF, i, w] * work[_SOLUTION, i + 1, w]
        hold = (coupled - work[_RHS, i, w]) / dt
        if hold < release_forward:
            state[i] = _FORWARD
            return True
        if hold > release_backward:
            state[i] = _BACKWARD
            return True
        ground_force[b, i] = hold
    elif state[i] == _FORWARD:
        if work[_SOLUTION, i, w] < 0.0:
            state[i] = _REST
            return True
        ground_force[b, i] = slide_forward
    elif work[_SOLUTION, i, w] > 0.0:
        state[i] = _REST
        return True
    else:
        ground_force[b, i] = slide_backward
    return False


@kernel(inline="always")
def _settle(work: np.ndarray, w: int, state: np.ndarray, b: int, dt: float,
            release_forward: float, release_backward: float, slide_forward: float,
            slide_backward: float, ground_force: np.ndarray, new_velocity: np.ndarray,
            epilogue: bool, before: np.ndarray, link_gain: np.ndarray,
            start_force: np.ndarray, saturation: float,
            actuator_force: np.ndarray) -> tuple[bool, bool]:
    """Every mass's :func:`_update_mode` after a solve; the velocities and forces if settled.

    Writes chain b's velocities (:func:`_speed`) and with ``epilogue`` its actuator forces
    (:func:`_applied_force`, without the saturation's changes) from the states before the
    update, in the same pass. Returns (settled: no state changed, done: settled and no
    actuator saturated); unless done the caller writes them again from the final states.
    """
    changed = pending = False
    previous = 0.0  # the change of the velocity of mass i - 1 over the step
    for i in range(state.shape[0]):
        speed = _speed(state, work, i, w)  # of the state before the update
        if _update_mode(work, w, state, i, b, dt, release_forward, release_backward,
                        slide_forward, slide_backward, ground_force):
            changed = True
        new_velocity[b, i] = speed
        if epilogue:
            change = speed - before[b, i]
            if i > 0:
                gain = link_gain[b, i - 1]
                applied = start_force[b, i - 1] + THETA * gain * (previous - change)
                actuator_force[b, i - 1] = applied
                pending |= (gain != 0.0) & (abs(applied) > saturation)
            previous = change
    return not changed, not changed and not pending


@kernel(inline="always")
def _speed(state: np.ndarray, work: np.ndarray, i: int, w: int) -> float:
    """Mass i's velocity after the step: the solution's, 0 at rest, no sign change."""
    mode, value = state[i], work[_SOLUTION, i, w]
    sliding = max(value, 0.0) if mode == _FORWARD else min(value, 0.0)
    return 0.0 if mode == _REST else sliding


@kernel(inline="always")
def _ground_block(velocity: np.ndarray, force: np.ndarray, mass: float, dt: float,
                  link_damping: np.ndarray, cos_slope: np.ndarray, law: GroundLaw,
                  new_velocity: np.ndarray, ground_force: np.ndarray, work: np.ndarray,
                  modes: np.ndarray, start: int, stop: int, prologue: bool, epilogue: bool,
                  damping: float, gain: np.ndarray, actuator_force: np.ndarray,
                  before: np.ndarray, link_gain: np.ndarray, start_force: np.ndarray,
                  saturation: float) -> bool:
    """:func:`implicit_ground_step_into` for the chains ``start`` to ``stop`` (one block).

    With ``prologue`` the chain rows first keep what :func:`implicit_velocity_step_into`
    keeps of the start of the step (:func:`_chain_rows`); with ``epilogue`` each chain's
    actuator forces follow its velocities (:func:`_applied_force`). True if an actuator
    saturated (with ``epilogue``).
    """
    n = velocity.shape[1]
    spikes = law.model == SPIKES
    if spikes:
        mu_forward, mu_backward, static_forward, static_backward = 0.0, np.inf, 0.0, np.inf
    else:
        mu_forward, mu_backward = law.mu_forward, law.mu_backward
        static_forward, static_backward = law.mu_static_forward, law.mu_static_backward
    theta_dt = THETA * dt
    weight = mass * law.gravity
    for b in range(start, stop):
        normal = weight * cos_slope[b]
        _chain_rows(work, b - start, velocity, force, b, mass, theta_dt, dt, link_damping,
                    modes[b], dt * (mu_forward * normal), dt * (mu_backward * normal), prologue,
                    damping, gain, actuator_force, before, link_gain, start_force)
    # the spikes' first solve from the last step's assignment, the block side by side
    # (a lone chain solves alone)
    solved = spikes and stop - start > 1
    if solved:
        _block_solve(work, n, stop - start)
    saturated = False
    for b in range(start, stop):
        w, state = b - start, modes[b]
        normal = weight * cos_slope[b]
        forward, backward = mu_forward * normal, mu_backward * normal
        dt_forward, dt_backward = dt * forward, dt * backward
        release_forward, release_backward = -(static_forward * normal), static_backward * normal
        slide_forward, slide_backward = 0.0 - forward, backward
        settled = done = False
        if solved:  # the block's solve was the first of attempt 0
            settled, done = _settle(work, w, state, b, dt, release_forward, release_backward,
                                    slide_forward, slide_backward, ground_force, new_velocity,
                                    epilogue, before, link_gain, start_force, saturation,
                                    actuator_force)
        # if that does not settle, and for friction, start with every mass at rest
        for attempt in range(2):
            if settled:
                break
            if attempt == 1 or not spikes:
                for i in range(n):
                    state[i] = _REST
            # the block's solve above was the first of attempt 0
            for _ in range(1 if solved and attempt == 0 else 0, 4 * n + 4):
                _solve(work, w, state, dt_forward, dt_backward)
                settled, done = _settle(work, w, state, b, dt, release_forward,
                                        release_backward, slide_forward, slide_backward,
                                        ground_force, new_velocity, epilogue, before,
                                        link_gain, start_force, saturation, actuator_force)
                if settled:
                    break
        if done:
            continue
        previous = 0.0  # the change of the velocity of mass i - 1 over the step
        for i in range(n):
            speed = _speed(state, work, i, w)
            new_velocity[b, i] = speed
            if epilogue:  # the actuator forces as the velocities come
                change = speed - before[b, i]
                if i > 0 and _applied_force(previous - change, force, b, i - 1, link_gain,
                                            start_force, saturation, actuator_force):
                    saturated = True
                previous = change
    return saturated


@kernel(inline="always")
def _applied_force(change: float, force: np.ndarray, b: int, j: int, link_gain: np.ndarray,
                   start_force: np.ndarray, saturation: float,
                   actuator_force: np.ndarray) -> bool:
    """Link j's actuator force ``u + (du/dl') (l'+ - l')`` after the step; True if saturated.

    ``change`` is the change of the link's velocity over the step. An actuator whose force
    would pass ``saturation`` is held at the limit instead: its start-of-step force becomes
    the limit (``force`` changed to match) and its ``du/dl'`` 0, for the step to be solved
    again.
    """
    gain = link_gain[b, j]
    applied = start_force[b, j] + THETA * gain * change
    actuator_force[b, j] = applied
    if gain != 0.0 and abs(applied) > saturation:
        limit = saturation if applied > 0.0 else -saturation
        tension = limit - start_force[b, j]
        force[b, j + 1] += tension
        force[b, j] -= tension
        start_force[b, j] = limit
        link_gain[b, j] = 0.0
        return True
    return False


@kernel(error_model="numpy")
def implicit_ground_step_into(velocity: np.ndarray, force: np.ndarray, mass: float, dt: float,
                              link_damping: np.ndarray, cos_slope: np.ndarray, law: GroundLaw,
                              new_velocity: np.ndarray, ground_force: np.ndarray,
                              work: np.ndarray, modes: np.ndarray) -> None:
    """One implicit step of the chains' velocities with the ground solved exactly, in place.

    (B, N) arrays: ``force`` holds all forces but the ground's at the start of the step,
    ``link_damping`` the velocity gain ``beta_j`` of every link (B, N-1), ``cos_slope`` (B,)
    the normal force's slope. Writes the velocity after the step (``new_velocity``, which may
    be ``velocity``) and the ground forces (positive forward). ``work`` is a (ROWS, N, W)
    buffer for blocks of W chains and ``modes`` a (B, N) int buffer that keeps each mass's rest /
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

    Compiled with numpy's error model: a division by zero (none of the pivots or ``dt`` is
    0) gives inf instead of raising, which spares every division its test.
    """
    block = work.shape[2]
    for start in range(0, velocity.shape[0], block):
        _ground_block(velocity, force, mass, dt, link_damping, cos_slope, law, new_velocity,
                      ground_force, work, modes, start, min(start + block, velocity.shape[0]),
                      False, False, 0.0, link_damping, link_damping, velocity, link_damping,
                      link_damping, np.inf)


class ImplicitWork(NamedTuple):
    """The implicit step's buffers for a batch of B chains of N masses."""

    link_beta: np.ndarray  # N s/m, velocity gain of every link, d + du/dl' (B, N-1)
    link_gain: np.ndarray  # N s/m, the controller's du/dl' as the step uses it (B, N-1)
    start_force: np.ndarray  # N, the actuator forces at the start of the step (B, N-1)
    velocity_before: np.ndarray  # m/s, the velocities at the start of the step (B, N)
    matrix: np.ndarray  # the tridiagonal systems and their solves, a block of W (ROWS, N, W)
    modes: np.ndarray  # rest / forward / backward of each mass, kept between steps (B, N)


def implicit_work(batch: int, n: int) -> ImplicitWork:
    """Fresh :class:`ImplicitWork` buffers."""
    return ImplicitWork(link_beta=np.zeros((batch, n - 1)), link_gain=np.zeros((batch, n - 1)),
                        start_force=np.zeros((batch, n - 1)),
                        velocity_before=np.zeros((batch, n)),
                        matrix=np.zeros((ROWS, n, min(batch, BLOCK))),
                        modes=np.zeros((batch, n), dtype=np.int64))


@kernel(error_model="numpy")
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

    It runs block by block (:data:`BLOCK` chains): the copies of the start of the step, the
    solve and the applied forces of a block at once, a block with a saturated actuator solved
    again on its own. A chain solved again without a change is solved to the same bits (its
    solve starts from the assignment it settled on), so the result is that of solving the
    whole batch again.
    """
    batch, n = velocity.shape
    before, link_gain, start_force = work.velocity_before, work.link_gain, work.start_force
    block = work.matrix.shape[2]
    any_saturated = False
    for start in range(0, batch, block):  # block by block (the chains do not interact)
        stop = min(start + block, batch)
        saturated = False
        for sweep in range(n):
            if sweep > 0:  # solve again from the start of the step, the saturated gains 0
                for b in range(start, stop):
                    for i in range(n):
                        velocity[b, i] = before[b, i]
                    for j in range(n - 1):
                        work.link_beta[b, j] = damping + link_gain[b, j]
            saturated = _ground_block(
                velocity, force, mass, dt, work.link_beta, cos_slope, law, velocity,
                ground_force, work.matrix, work.modes, start, stop, sweep == 0, True, damping,
                link_damping, actuator_force, before, link_gain, start_force, saturation)
            if not saturated:
                break
            any_saturated = True
        if saturated:  # the last sweep saturated: the forces with the gains it left
            for b in range(start, stop):
                for j in range(n - 1):
                    change = ((velocity[b, j] - before[b, j])
                              - (velocity[b, j + 1] - before[b, j + 1]))
                    actuator_force[b, j] = start_force[b, j] + THETA * link_gain[b, j] * change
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
