"""The adaptive lambda-tracker (eq. 5): every branch and the t_E bookkeeping."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mjworm.core.controller import LambdaTracker
from mjworm.core.params import ControllerParams

PARAMS = ControllerParams(lam=0.05, gamma=500.0, sigma=0.2, t_d=2.0, k0=10.0, kappa=1.0)


def test_force_is_k_times_error_plus_kappa_error_rate() -> None:
    tracker = LambdaTracker(ControllerParams(kappa=0.5, k0=3.0), batch=2)
    error = np.array([[0.1, -0.2], [0.0, 1.0]])
    rate = np.array([[1.0, 2.0], [-1.0, 0.0]])
    assert np.allclose(tracker.force(error, rate), 3.0 * (error + 0.5 * rate))


@settings(max_examples=50, deadline=None)
@given(st.floats(1.0, 50.0))
def test_far_outside_the_tube_the_gain_grows_quadratically(excess: float) -> None:
    tracker = LambdaTracker(PARAMS)
    norm = PARAMS.lam + excess
    rate = tracker.gain_rate(0.0, np.array([norm]))
    assert rate[0] == pytest.approx(PARAMS.gamma * (norm - PARAMS.lam)**2)


@settings(max_examples=50, deadline=None)
@given(st.floats(0.0, 0.999))
def test_just_outside_the_tube_the_gain_grows_with_the_square_root(excess: float) -> None:
    tracker = LambdaTracker(PARAMS)
    norm = PARAMS.lam + excess
    rate = tracker.gain_rate(0.0, np.array([norm]))
    # the excess as the floats hold it (lam + 1e-29 is lam)
    assert rate[0] == pytest.approx(PARAMS.gamma * (norm - PARAMS.lam)**0.5)


def test_inside_the_tube_the_gain_holds_for_t_d_then_decays() -> None:
    tracker = LambdaTracker(PARAMS)
    tracker.gain[:] = 700.0
    inside = np.array([0.5 * PARAMS.lam])
    outside = np.array([2 * PARAMS.lam])
    tracker.gain_rate(0.0, outside)
    # Enter the tube at t = 3: t_E = 3.
    assert tracker.gain_rate(3.0, inside)[0] == 0.0
    assert tracker.entered[0] == 3.0
    assert tracker.gain_rate(3.0 + PARAMS.t_d - 1e-6, inside)[0] == 0.0
    assert tracker.gain_rate(3.0 + PARAMS.t_d, inside)[0] == pytest.approx(-PARAMS.sigma * 700)
    # Staying inside keeps t_E; leaving and coming back moves it.
    assert tracker.entered[0] == 3.0
    tracker.gain_rate(6.0, outside)
    tracker.gain_rate(6.5, inside)
    assert tracker.entered[0] == 6.5
    assert tracker.gain_rate(7.0, inside)[0] == 0.0


def test_initially_inside_with_t_e_zero() -> None:
    tracker = LambdaTracker(PARAMS)
    assert tracker.gain[0] == PARAMS.k0 and tracker.entered[0] == 0.0
    assert tracker.gain_rate(1.0, np.array([0.0]))[0] == 0.0
    assert tracker.gain_rate(2.0, np.array([0.0]))[0] == pytest.approx(-PARAMS.sigma * PARAMS.k0)


def test_decay_is_exponential_under_euler_steps() -> None:
    tracker = LambdaTracker(PARAMS)
    tracker.gain[:] = 100.0
    dt = 1e-4
    steps = 20000
    for i in range(steps):
        tracker.update(PARAMS.t_d + i * dt, np.array([0.0]), dt)
    assert tracker.gain[0] == pytest.approx(100.0 * np.exp(-PARAMS.sigma * steps * dt), rel=1e-3)


def test_batch_worms_adapt_independently() -> None:
    tracker = LambdaTracker(PARAMS, batch=3)
    norms = np.array([0.0, PARAMS.lam + 0.25, PARAMS.lam + 3.0])
    rate = tracker.update(0.5, norms, 0.01)
    assert rate[0] == 0.0
    assert rate[1] == pytest.approx(PARAMS.gamma * 0.5)
    assert rate[2] == pytest.approx(PARAMS.gamma * 9.0)
    assert np.allclose(tracker.gain, PARAMS.k0 + 0.01 * rate)
