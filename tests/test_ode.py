"""The analytic backend against closed-form solutions and model invariants."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mjworm.core.params import WormParams
from mjworm.engines.ode import OdePhysics, spike_step_into


@settings(max_examples=100, deadline=None)
@given(st.lists(st.floats(-10, 10), min_size=1, max_size=8),
       st.lists(st.floats(-100, 100), min_size=8, max_size=8))
def test_spike_step_is_the_complementarity_of_eq2(velocity, force) -> None:
    v = np.array(velocity)
    f = np.array(force[: len(velocity)])
    dt, mass = 1e-3, 2.0
    v = np.maximum(v, 0.0)
    new, spike = np.empty_like(v), np.empty_like(v)
    spike_step_into(v[None], f[None], mass, dt, new[None], spike[None])
    assert np.all(new >= 0.0)
    assert np.all(spike >= -1e-12)
    assert np.allclose(new * spike, 0.0, atol=1e-9)
    # Momentum balance: m (v+ - v) = dt (F + F_Z).
    assert np.allclose(mass * (new - v), dt * (f + spike), atol=1e-9)


@pytest.mark.parametrize("slope_deg", [5.0, 30.0, 60.0])
@pytest.mark.parametrize("n", [2, 3, 10])
def test_static_hold_every_spike_carries_m_g_sin_alpha(n: int, slope_deg: float) -> None:
    worm = WormParams(n=n, mass=1.3)
    x0 = -np.arange(n)[None, :] * worm.rest_length
    physics = OdePhysics(worm, dt=1e-3, gravity=9.806, x0=x0)
    slope = np.array([math.radians(slope_deg)])
    for _ in range(500):
        spike = physics.step(np.zeros((1, n - 1)), slope)
    assert np.allclose(spike, worm.mass * 9.806 * math.sin(slope[0]), rtol=1e-12)
    assert np.array_equal(physics.x, x0)
    assert np.all(physics.v == 0.0)


def test_downhill_free_fall_is_analytic() -> None:
    """Downhill the spikes never act: every point accelerates at g sin|alpha|."""
    worm = WormParams(n=4)
    dt, steps = 1e-4, 20000
    physics = OdePhysics(worm, dt=dt, gravity=9.806, x0=-np.arange(4)[None, :] * 1.0)
    slope = np.array([math.radians(-20.0)])
    for _ in range(steps):
        spike = physics.step(np.zeros((1, 3)), slope)
        assert np.all(spike == 0.0)
    t = steps * dt
    acceleration = 9.806 * math.sin(math.radians(20.0))
    assert np.allclose(physics.v, acceleration * t, rtol=1e-9)
    # Symplectic Euler: x_n = x_0 + a dt^2 n (n + 1) / 2.
    assert np.allclose(physics.x + np.arange(4), 0.5 * acceleration * t * (t + dt), rtol=1e-9)


def test_compressed_link_pushes_the_head_as_a_damped_oscillator() -> None:
    """While link 1 pushes on the tail, the tail is held by its spike and the head is a damped
    oscillator against it: y'' + (d/m) y' + (c/m) y = 0 with y = l - l0."""
    worm = WormParams(n=2, mass=1.0, stiffness=10.0, damping=5.0)
    dt = 1e-5
    delta = 0.3
    physics = OdePhysics(worm, dt=dt, gravity=9.806, x0=np.array([[-delta, -1.0]]))
    omega = math.sqrt(worm.stiffness / worm.mass)
    zeta = worm.damping / (2 * math.sqrt(worm.stiffness * worm.mass))
    omega_d = omega * math.sqrt(1 - zeta**2)
    slope = np.array([0.0])
    t = 0.0
    checked = 0
    def link_force() -> float:
        length = physics.x[0, 0] - physics.x[0, 1]
        rate = physics.v[0, 0] - physics.v[0, 1]
        return worm.stiffness * (length - worm.rest_length) + worm.damping * rate

    while link_force() < 0:
        physics.step(np.zeros((1, 1)), slope)
        t += dt
        y = -delta * math.exp(-zeta * omega * t) * (
            math.cos(omega_d * t) + zeta * omega / omega_d * math.sin(omega_d * t))
        assert physics.x[0, 0] - physics.x[0, 1] - worm.rest_length == pytest.approx(y, abs=2e-4)
        assert physics.x[0, 1] == -1.0
        checked += 1
    assert checked > 1000

