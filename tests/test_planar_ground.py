"""The planar anisotropic Coulomb law (mjworm.core.planar_ground): its 1D limit, closed forms,
and maximum dissipation against an independent convex minimisation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize

from mjworm.core.ground import coulomb_velocity
from mjworm.core.planar_ground import planar_coulomb_velocity

G = 9.806
MASS, DT = 1.0, 1e-3

finite_mu = st.floats(0.05, 3.0)
speeds = st.floats(-2.0, 2.0)


def step(free_t, free_n, normal, mu_f, mu_b, mu_l, static=(None, None, None)):
    s_f, s_b, s_l = (s if s is not None else k for s, k in zip(static, (mu_f, mu_b, mu_l),
                                                               strict=True))
    return planar_coulomb_velocity(free_t, free_n, normal, MASS, DT, mu_f, mu_b, mu_l,
                                   s_f, s_b, s_l)


@given(free=speeds, mu_f=finite_mu, mu_b=st.one_of(finite_mu, st.just(math.inf)),
       extra=st.floats(0.0, 1.0), mu_l=finite_mu)
@settings(max_examples=300, deadline=None)
def test_along_the_axis_it_is_the_1d_law_bitwise(free, mu_f, mu_b, extra, mu_l) -> None:
    normal = MASS * G * math.cos(math.radians(20.0))
    planar = step(free, 0.0, normal, mu_f, mu_b, mu_l, (mu_f + extra, mu_b + extra, mu_l))
    line = coulomb_velocity(free, normal, MASS, DT, mu_f, mu_b, mu_f + extra, mu_b + extra)
    assert planar[0] == line[0] and planar[2] == line[1]
    assert planar[1] == 0.0 and planar[3] == 0.0


@given(free_t=speeds, free_n=speeds, mu=finite_mu)
@settings(max_examples=300, deadline=None)
def test_isotropic_friction_has_the_closed_form(free_t, free_n, mu) -> None:
    normal = MASS * G
    u, w, force_t, force_n = step(free_t, free_n, normal, mu, mu, mu)
    speed = math.hypot(free_t, free_n)
    left = max(0.0, speed - DT * mu * normal / MASS)  # it slows along its own direction
    expected = (left * free_t / speed, left * free_n / speed) if speed > 0 else (0.0, 0.0)
    assert u == pytest.approx(expected[0], abs=1e-9) and w == pytest.approx(expected[1],
                                                                             abs=1e-9)
    assert math.hypot(force_t, force_n) <= mu * normal * (1 + 1e-9)


def dissipation(u: float, w: float, normal: float, mu_f: float, mu_b: float,
                mu_l: float) -> float:
    """N sqrt(a^2 u^2 + c^2 w^2): the support function of the friction set."""
    a = mu_f if u > 0 else mu_b
    return normal * math.sqrt((a * u) ** 2 + (mu_l * w) ** 2)


@given(free_t=speeds, free_n=speeds.filter(lambda v: abs(v) > 1e-3), mu_f=finite_mu,
       mu_b=finite_mu, mu_l=finite_mu)
@settings(max_examples=150, deadline=None)
def test_the_step_minimises_the_convex_energy(free_t, free_n, mu_f, mu_b, mu_l) -> None:
    """v+ = argmin m |v - v_free|^2 / 2 + dt D(v): maximum dissipation, found independently."""
    normal = MASS * G * 50.0  # large enough that the friction matters within one step
    u, w, force_t, force_n = step(free_t, free_n, normal, mu_f, mu_b, mu_l)

    def energy(v: np.ndarray) -> float:
        return 0.5 * MASS * ((v[0] - free_t) ** 2 + (v[1] - free_n) ** 2) + \
            DT * dissipation(v[0], v[1], normal, mu_f, mu_b, mu_l)

    best = min((minimize(energy, start, method="Nelder-Mead",
                         options={"xatol": 1e-12, "fatol": 1e-16, "maxiter": 4000})
                for start in ([free_t, free_n], [0.0, 0.0], [0.5 * free_t, 0.5 * free_n])),
               key=lambda r: r.fun)
    assert energy(np.array([u, w])) <= best.fun + 1e-10
    # the force is what the step applied
    assert u == pytest.approx(free_t + DT / MASS * force_t, abs=1e-12)
    assert w == pytest.approx(free_n + DT / MASS * force_n, abs=1e-12)


def slide(slope_deg: float, along: bool, mu: float, mu_l: float, steps: int) -> float:
    """A passive mass on the incline, its axis along the slope (uphill) or across it: the
    distance it moves in ``steps`` steps (symplectic Euler, as the engines step)."""
    alpha = math.radians(slope_deg)
    normal = MASS * G * math.cos(alpha)
    push = -G * math.sin(alpha)  # the weight's acceleration down the slope
    velocity = position = 0.0
    for _ in range(steps):
        free = velocity + DT * push
        u, w, _, _ = step(free, 0.0, normal, 0.1, mu, mu_l) if along else \
            step(0.0, free, normal, 0.1, mu, mu_l)
        velocity = u if along else w
        position += DT * velocity
    return position


@pytest.mark.parametrize("along", [True, False], ids=["along", "across"])
@pytest.mark.parametrize("slope_deg", [20.0, 30.0, 45.0])
def test_a_passive_body_on_an_incline_slides_as_the_closed_form(slope_deg, along) -> None:
    mu_b, mu_l = 0.3, 0.45  # backward along the axis, and across it
    mu = mu_b if along else mu_l
    alpha = math.radians(slope_deg)
    steps = 2000
    moved = slide(slope_deg, along, mu_b, mu_l, steps)
    if math.tan(alpha) <= mu:
        assert moved == 0.0
    else:  # x_n = a dt^2 n (n + 1) / 2 with a = -g (sin - mu cos)
        accel = -G * (math.sin(alpha) - mu * math.cos(alpha))
        assert moved == pytest.approx(accel * DT**2 * steps * (steps + 1) / 2, rel=1e-9)


def test_a_push_within_the_static_set_holds_and_beyond_it_slides() -> None:
    normal = MASS * G
    hold = 0.5 * DT * normal / MASS  # a free velocity the static set holds in every direction
    assert step(hold, hold, normal, 1.0, 1.0, 1.0)[:2] == (0.0, 0.0)
    # lateral friction weaker than forward: the same push slides sideways only if mu_l small
    u, w, _, _ = step(0.0, 2 * hold, normal, 1.0, 1.0, 0.5)
    assert u == 0.0 and w > 0.0
    # no backward sliding at all (mu_backward = inf): a backward push leaves u = 0
    u, w, force_t, _ = step(-5 * hold, 5 * hold, normal, 0.5, math.inf, 0.5)
    assert u == 0.0 and w > 0.0 and force_t > 0.0
