"""The implicit step's complementarity solve against a brute-force solution of the same LCP."""

from __future__ import annotations

import itertools

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from mjworm.core.implicit import implicit_spike_step_into
from mjworm.core.spikes import spike_step_into


def chain_matrix(mass: float, dt: float, beta: np.ndarray) -> np.ndarray:
    """m I + dt D^T diag(beta) D, built densely."""
    n = beta.shape[0] + 1
    difference = np.zeros((n - 1, n))
    for j in range(n - 1):
        difference[j, j], difference[j, j + 1] = 1.0, -1.0
    return mass * np.eye(n) + dt * difference.T @ np.diag(beta) @ difference


def brute_force(matrix: np.ndarray, rhs: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """The LCP's solution by trying every resting set: v >= 0, F >= 0, v F = 0."""
    n = rhs.shape[0]
    for mask in itertools.product([False, True], repeat=n):
        resting = np.array(mask)
        moving = ~resting
        v = np.zeros(n)
        if moving.any():
            v[moving] = np.linalg.solve(matrix[np.ix_(moving, moving)], rhs[moving])
        force = (matrix @ v - rhs) / dt
        if (v >= -1e-12).all() and (force[resting] >= -1e-9).all():
            return v, force
    raise AssertionError("no solution: the matrix is not an M-matrix")


@settings(max_examples=150, deadline=None)
@given(st.integers(2, 7), st.floats(-4, -2), st.integers(0, 2**32 - 1))
def test_implicit_spikes_solve_the_lcp_exactly(n: int, log_dt: float, seed: int) -> None:
    rng = np.random.default_rng(seed)
    mass, dt = float(rng.uniform(0.2, 3.0)), 10.0 ** log_dt
    beta = rng.uniform(0.0, 2000.0, n - 1)
    velocity = np.maximum(rng.normal(size=n), 0.0) * rng.integers(0, 2, n)
    force = rng.normal(size=n) * 50.0
    new = np.zeros((1, n))
    spike = np.zeros((1, n))
    implicit_spike_step_into(velocity[None], force[None], mass, dt, beta[None], new, spike,
                             np.zeros((6, n)), np.zeros(n, dtype=np.bool_))
    matrix = chain_matrix(mass, dt, beta)
    expected_v, expected_force = brute_force(matrix, matrix @ velocity + dt * force, dt)
    scale = 1.0 + np.abs(expected_force).max()
    assert np.abs(new[0] - expected_v).max() <= 1e-10
    assert np.abs(spike[0] - expected_force).max() <= 1e-10 * scale
    assert (new >= 0.0).all() and (spike >= 0.0).all()
    assert np.all((new[0] == 0.0) | (spike[0] == 0.0))


def test_without_damping_it_is_the_explicit_spike_law() -> None:
    """beta = 0 decouples the masses: the per-mass law of eq. 2-3, to rounding."""
    rng = np.random.default_rng(3)
    velocity = np.abs(rng.normal(size=(3, 6))) * rng.integers(0, 2, (3, 6))
    force = rng.normal(size=(3, 6)) * 30.0
    explicit_v, explicit_f = np.zeros((3, 6)), np.zeros((3, 6))
    spike_step_into(velocity, force, 1.3, 1e-3, explicit_v, explicit_f)
    implicit_v, implicit_f = np.zeros((3, 6)), np.zeros((3, 6))
    implicit_spike_step_into(velocity, force, 1.3, 1e-3, np.zeros((3, 5)), implicit_v,
                             implicit_f, np.zeros((6, 6)), np.zeros(6, dtype=np.bool_))
    assert np.allclose(implicit_v, explicit_v, rtol=0, atol=1e-14)
    assert np.allclose(implicit_f, explicit_f, rtol=1e-12, atol=1e-10)
