"""The implicit step's ground solve against brute-force solutions of the same problem."""

from __future__ import annotations

import itertools
import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from mjworm.core.ground import COULOMB, SPIKES, GroundLaw, ground_step_into
from mjworm.core.implicit import ROWS, implicit_ground_step_into
from mjworm.core.params import IMPLICIT_THETA

GRAVITY = 9.806
SPIKE_LAW = GroundLaw(model=SPIKES, mu_forward=0.0, mu_backward=math.inf,
                      mu_static_forward=0.0, mu_static_backward=math.inf, gravity=GRAVITY)


def chain_matrix(mass: float, dt: float, beta: np.ndarray) -> np.ndarray:
    """m I + theta dt D^T diag(beta) D, built densely."""
    n = beta.shape[0] + 1
    difference = np.zeros((n - 1, n))
    for j in range(n - 1):
        difference[j, j], difference[j, j + 1] = 1.0, -1.0
    return mass * np.eye(n) + IMPLICIT_THETA * dt * difference.T @ np.diag(beta) @ difference


def brute_force(matrix, rhs, dt, normal, law) -> tuple[np.ndarray, np.ndarray]:
    """Try every assignment of rest / forward / backward; return the consistent one.

    Consistent: resting masses have v = 0 and a holding force within the static limits;
    forward sliders v > 0 with -mu_f N; backward sliders v < 0 with +mu_b N.
    """
    n = rhs.shape[0]
    if law.model == SPIKES:
        mu_f, mu_b, s_f, s_b = 0.0, math.inf, 0.0, math.inf
    else:
        mu_f, mu_b = law.mu_forward, law.mu_backward
        s_f, s_b = law.mu_static_forward, law.mu_static_backward
    found = []
    for states in itertools.product((0, 1, 2), repeat=n):
        states = np.array(states)
        if np.isinf(mu_b) and (states == 2).any():
            continue
        fixed = np.where(states == 1, -mu_f * normal, 0.0)
        fixed = np.where(states == 2, mu_b * normal, fixed)
        moving = states != 0
        v = np.zeros(n)
        if moving.any():
            shifted = rhs + dt * fixed
            v[moving] = np.linalg.solve(matrix[np.ix_(moving, moving)], shifted[moving])
        hold = (matrix @ v - rhs) / dt
        force = np.where(moving, fixed, hold)
        rest_ok = np.all((hold[~moving] >= -s_f * normal - 1e-9)
                         & (hold[~moving] <= s_b * normal + 1e-9))
        if rest_ok and np.all(v[states == 1] >= -1e-12) and np.all(v[states == 2] <= 1e-12):
            found.append((v, force))
    assert found, "no consistent assignment"
    return found


@settings(max_examples=120, deadline=None)
@given(st.integers(2, 6), st.floats(-4, -2.3), st.booleans(), st.integers(0, 2**32 - 1))
def test_implicit_ground_solves_the_coupled_problem(n, log_dt, coulomb, seed) -> None:
    """The result is a consistent assignment of the coupled problem (spikes and Coulomb)."""
    rng = np.random.default_rng(seed)
    mass, dt = float(rng.uniform(0.5, 2.0)), 10.0 ** log_dt
    beta = rng.uniform(0.0, 1500.0, n - 1)
    velocity = rng.normal(size=n) * rng.integers(0, 2, n)
    if not coulomb:
        velocity = np.abs(velocity)
    force = rng.normal(size=n) * 20.0
    cos_slope = np.array([math.cos(math.radians(rng.uniform(-60, 60)))])
    if coulomb:
        mu_f, mu_b = rng.uniform(0.0, 0.5), rng.uniform(0.0, 1.5)
        law = GroundLaw(model=COULOMB, mu_forward=mu_f, mu_backward=mu_b,
                        mu_static_forward=mu_f + rng.uniform(0, 0.3),
                        mu_static_backward=mu_b + rng.uniform(0, 0.3), gravity=GRAVITY)
    else:
        law = SPIKE_LAW
    new, ground = np.zeros((1, n)), np.zeros((1, n))
    implicit_ground_step_into(velocity[None], force[None], mass, dt, beta[None], cos_slope, law,
                              new, ground, np.zeros((ROWS, n, 1)), np.zeros((1, n), dtype=np.int64))
    matrix = chain_matrix(mass, dt, beta)
    rhs = matrix @ velocity + dt * force
    normal = mass * GRAVITY * cos_slope[0]
    candidates = brute_force(matrix, rhs, dt, normal, law)
    scale = 1.0 + np.abs(rhs).max() / dt
    assert any(np.abs(new[0] - v).max() <= 1e-9 and np.abs(ground[0] - f).max() <= 1e-9 * scale
               for v, f in candidates), (new, ground, candidates)
    if not coulomb:
        assert (new >= 0.0).all() and (ground >= -1e-9 * scale).all()


@settings(max_examples=60, deadline=None)
@given(st.booleans(), st.integers(0, 2**32 - 1))
def test_without_damping_it_is_the_per_mass_law(coulomb: bool, seed: int) -> None:
    """beta = 0 decouples the masses: the explicit ground kernel, to rounding."""
    rng = np.random.default_rng(seed)
    shape = (3, 6)
    velocity = rng.normal(size=shape) * rng.integers(0, 2, shape)
    if not coulomb:
        velocity = np.abs(velocity)
    force = rng.normal(size=shape) * 30.0
    cos_slope = np.cos(np.radians(rng.uniform(-50, 50, 3)))
    law = (GroundLaw(model=COULOMB, mu_forward=0.2, mu_backward=0.8, mu_static_forward=0.3,
                     mu_static_backward=1.0, gravity=GRAVITY) if coulomb else SPIKE_LAW)
    explicit_v, explicit_f = np.zeros(shape), np.zeros(shape)
    ground_step_into(velocity, force, 1.3, 1e-3, cos_slope, law, explicit_v, explicit_f)
    implicit_v, implicit_f = np.zeros(shape), np.zeros(shape)
    implicit_ground_step_into(velocity, force, 1.3, 1e-3, np.zeros((3, 5)), cos_slope, law,
                              implicit_v, implicit_f, np.zeros((ROWS, 6, 2)),
                              np.zeros((3, 6), dtype=np.int64))
    assert np.allclose(implicit_v, explicit_v, rtol=0, atol=1e-12)
    assert np.allclose(implicit_f, explicit_f, rtol=1e-10, atol=1e-8)
