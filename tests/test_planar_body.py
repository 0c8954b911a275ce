"""The internal forces of the planar chain (mjworm.core.planar_body): minus the gradient of its
elastic energy, internal (no net force or torque), and the line worm's on a straight chain."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mjworm.core.planar_body import bending_angles_into, chain_forces_into

L0, C, KB = 1.0, 10.0, 2.0


def chain(n: int, bends: list[float], stretch: list[float]) -> np.ndarray:
    """Points from the head: each link turned by the bend before it, of length l0 + stretch."""
    x = np.zeros((n, 2))
    heading = 0.3
    for j in range(1, n):
        if j > 1:
            heading -= bends[j - 2]  # theta = phi_j - phi_{j+1}: going back, turn by -theta
        length = L0 + stretch[j - 1]
        x[j] = x[j - 1] - length * np.array([math.cos(heading), math.sin(heading)])
    return x


def energy(x: np.ndarray, rest_angle: np.ndarray) -> float:
    n = x.shape[0]
    links = x[:-1] - x[1:]
    u = 0.5 * C * np.sum((np.linalg.norm(links, axis=1) - L0) ** 2)
    if n > 2:
        angle, rate = np.empty(n - 2), np.empty(n - 2)
        bending_angles_into(x, np.zeros_like(x), angle, rate, np.zeros((len(x) - 1, 4)))
        u += 0.5 * KB * np.sum((angle - rest_angle) ** 2)
    return float(u)


def forces(x, v, rest_angle, axial=None, torque=None, damping=0.0, bending_damping=0.0):
    n = x.shape[0]
    out = np.zeros_like(x)
    chain_forces_into(x, v, L0, C, damping, np.zeros(n - 1) if axial is None else axial, KB,
                      bending_damping, rest_angle,
                      np.zeros(max(n - 2, 0)) if torque is None else torque, out,
                      np.zeros((n - 1, 4)))
    return out


shape = st.integers(2, 9).flatmap(lambda n: st.tuples(
    st.just(n), st.lists(st.floats(-1.2, 1.2), min_size=max(n - 2, 0), max_size=max(n - 2, 0)),
    st.lists(st.floats(-0.3, 0.3), min_size=n - 1, max_size=n - 1),
    st.lists(st.floats(-0.5, 0.5), min_size=max(n - 2, 0), max_size=max(n - 2, 0))))


@given(shape)
@settings(max_examples=120, deadline=None)
def test_the_spring_forces_are_minus_the_energy_gradient(case) -> None:
    n, bends, stretch, rest = case
    x = chain(n, bends, stretch)
    rest_angle = np.array(rest)
    f = forces(x, np.zeros_like(x), rest_angle)
    h = 1e-6
    for k in range(n):
        for axis in range(2):
            plus, minus = x.copy(), x.copy()
            plus[k, axis] += h
            minus[k, axis] -= h
            gradient = (energy(plus, rest_angle) - energy(minus, rest_angle)) / (2 * h)
            assert f[k, axis] == pytest.approx(-gradient, abs=1e-5)


@given(shape, st.data())
@settings(max_examples=120, deadline=None)
def test_the_forces_are_internal(case, data) -> None:
    """Whatever the state, dampers and actuators: no net force and no net torque."""
    n, bends, stretch, rest = case
    x = chain(n, bends, stretch)
    v = np.array(data.draw(st.lists(st.floats(-1, 1), min_size=2 * n, max_size=2 * n))
                 ).reshape(n, 2)
    axial = np.array(data.draw(st.lists(st.floats(-50, 50), min_size=n - 1, max_size=n - 1)))
    torque = np.array(data.draw(st.lists(st.floats(-5, 5), min_size=max(n - 2, 0),
                                         max_size=max(n - 2, 0))))
    f = forces(x, v, np.array(rest), axial, torque, damping=5.0, bending_damping=0.3)
    scale = 1.0 + np.abs(f).max()
    assert np.abs(f.sum(axis=0)).max() <= 1e-9 * scale
    torque_sum = np.sum(x[:, 0] * f[:, 1] - x[:, 1] * f[:, 0])
    assert abs(torque_sum) <= 1e-8 * scale * (1 + np.abs(x).max())


def test_a_straight_chain_has_the_line_worms_link_forces() -> None:
    """Along x, S_j = c (l_j - l0) + d l_j' + u_j, and mass i gets S_i - S_{i+1} (eq. 4)."""
    n = 6
    rng = np.random.default_rng(3)
    positions = -np.arange(n) * L0 + rng.uniform(-0.2, 0.2, n)
    velocities = rng.uniform(-0.5, 0.5, n)
    u = rng.uniform(-20, 20, n - 1)
    x = np.stack([positions, np.zeros(n)], axis=1)
    v = np.stack([velocities, np.zeros(n)], axis=1)
    f = forces(x, v, np.zeros(n - 2), axial=u, damping=5.0)
    link = positions[:-1] - positions[1:]
    rate = velocities[:-1] - velocities[1:]
    tension = C * (link - L0) + 5.0 * rate + u
    expected = np.concatenate([[0.0], tension]) - np.concatenate([tension, [0.0]])
    np.testing.assert_allclose(f[:, 0], expected, rtol=1e-12, atol=1e-12)
    assert np.all(f[:, 1] == 0.0)


def test_the_bending_angle_is_the_turn_between_links() -> None:
    x = chain(4, [0.4, -0.7], [0.0, 0.1, -0.1])
    angle, rate = np.empty(2), np.empty(2)
    bending_angles_into(x, np.zeros_like(x), angle, rate, np.zeros((len(x) - 1, 4)))
    np.testing.assert_allclose(angle, [0.4, -0.7], atol=1e-12)
    assert np.all(rate == 0.0)


@pytest.mark.parametrize("friction_set", ["ellipse", "box", "directional"])
@pytest.mark.parametrize("heading", ["along", "across"])
@pytest.mark.parametrize("slope_deg", [30.0, 40.0])
def test_a_passive_straight_body_slides_down_the_incline_as_the_closed_form(heading, slope_deg,
                                                                            friction_set):
    """Along its axis (head uphill) it slides with mu_backward, across it with mu_lateral:
    every point moves by a dt^2 n (n + 1) / 2 with a = -g (sin - mu cos), or stays (on
    every friction set: each is the 1D law along and across the axis)."""
    from mjworm.core.params import GroundParams
    from mjworm.core.planar_body import planar_step_into
    from mjworm.core.planar_ground import planar_ground

    n, mass, dt, g = 5, 1.0, 1e-3, 9.806
    mu_f, mu_b, mu_l = 0.1, 0.4, 0.6
    law = planar_ground(GroundParams(model="coulomb", mu_forward=mu_f, mu_backward=mu_b,
                                     mu_lateral=mu_l, friction_set=friction_set), g)
    links = np.zeros((n - 1, 4))
    alpha = math.radians(slope_deg)
    if heading == "along":
        x = np.stack([-np.arange(n) * L0, np.zeros(n)], axis=1)
        mu = mu_b
    else:
        x = np.stack([np.zeros(n), -np.arange(n) * L0], axis=1)
        mu = mu_l
    start = x.copy()
    v = np.zeros_like(x)
    internal, ground = np.empty_like(x), np.empty_like(x)
    weight = -mass * g * math.sin(alpha)
    steps = 1500
    for _ in range(steps):
        internal[:, 0], internal[:, 1] = weight, 0.0
        chain_forces_into(x, v, L0, C, 5.0, np.zeros(n - 1), KB, 0.3, np.zeros(n - 2),
                          np.zeros(n - 2), internal, links)
        planar_step_into(x, v, internal, mass, dt, math.cos(alpha), law, ground, links)
    moved = x - start
    if math.tan(alpha) <= mu:
        assert np.abs(moved).max() == 0.0
    else:
        accel = -g * (math.sin(alpha) - mu * math.cos(alpha))
        expected = accel * dt**2 * steps * (steps + 1) / 2
        np.testing.assert_allclose(moved[:, 0], expected, rtol=1e-9)
        assert np.abs(moved[:, 1]).max() <= 1e-12
