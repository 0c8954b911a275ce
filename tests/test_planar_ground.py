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


# -- the box and directional friction sets (planar_ground_velocity) -------------------------

def law(friction_set: str, mu_f: float, mu_b: float, mu_l: float, static=(None, None, None)):
    from mjworm.core.params import GroundParams
    from mjworm.core.planar_ground import planar_ground

    s_f, s_b, s_l = static
    return planar_ground(GroundParams(model="coulomb", mu_forward=mu_f, mu_backward=mu_b,
                                      mu_lateral=mu_l, mu_static_forward=s_f,
                                      mu_static_backward=s_b, mu_static_lateral=s_l,
                                      friction_set=friction_set), G)


def step_set(friction_set, free_t, free_n, normal, mu_f, mu_b, mu_l, static=(None,) * 3):
    from mjworm.core.planar_ground import planar_ground_velocity

    return planar_ground_velocity(free_t, free_n, normal, MASS, DT,
                                  law(friction_set, mu_f, mu_b, mu_l, static))


@pytest.mark.parametrize("friction_set", ["ellipse", "box", "directional"])
@given(free=speeds, mu_f=finite_mu, mu_b=st.one_of(finite_mu, st.just(math.inf)),
       extra=st.floats(0.0, 1.0), mu_l=finite_mu)
@settings(max_examples=150, deadline=None)
def test_every_set_is_the_1d_law_along_and_across_the_axis_bitwise(friction_set, free, mu_f,
                                                                   mu_b, extra, mu_l) -> None:
    normal = MASS * G * math.cos(math.radians(20.0))
    static = (mu_f + extra, mu_b + extra, mu_l + extra)
    along = step_set(friction_set, free, 0.0, normal, mu_f, mu_b, mu_l, static)
    line = coulomb_velocity(free, normal, MASS, DT, mu_f, mu_b, mu_f + extra, mu_b + extra)
    assert (along[0], along[2]) == line and along[1] == 0.0 and along[3] == 0.0
    across = step_set(friction_set, 0.0, free, normal, mu_f, mu_b, mu_l, static)
    lateral = coulomb_velocity(free, normal, MASS, DT, mu_l, mu_l, mu_l + extra, mu_l + extra)
    assert (across[1], across[3]) == lateral and across[0] == 0.0 and across[2] == 0.0


@given(free_t=speeds, free_n=speeds, mu_f=finite_mu, mu_b=finite_mu, mu_l=finite_mu)
@settings(max_examples=300, deadline=None)
def test_the_box_dissipates_most_over_its_corners(free_t, free_n, mu_f, mu_b, mu_l) -> None:
    """On the box each sliding part takes its full coefficient against its own velocity (the
    corner of the box that maximises -R . v+), and the step is v+ = v_free + k R."""
    normal = MASS * G
    u, w, force_t, force_n = step_set("box", free_t, free_n, normal, mu_f, mu_b, mu_l)
    k = DT / MASS
    assert u == pytest.approx(free_t + k * force_t, abs=1e-12)
    assert w == pytest.approx(free_n + k * force_n, abs=1e-12)
    if u != 0.0:
        assert force_t == pytest.approx(-math.copysign((mu_f if u > 0 else mu_b) * normal, u))
    else:
        assert -mu_f * normal * (1 + 1e-12) <= force_t <= mu_b * normal * (1 + 1e-12)
    if w != 0.0:
        assert force_n == pytest.approx(-math.copysign(mu_l * normal, w))
    else:
        assert abs(force_n) <= mu_l * normal * (1 + 1e-12)


@given(free_t=st.floats(-2.0, 2.0).filter(lambda f: abs(f) > 1e-6),
       free_n=st.floats(-2.0, 2.0).filter(lambda f: abs(f) > 1e-6), mu_f=finite_mu,
       mu_b=finite_mu, mu_l=finite_mu, dt_scale=st.floats(1.0, 300.0))
@settings(max_examples=300, deadline=None)
def test_the_directional_law_solves_its_step(free_t, free_n, mu_f, mu_b, mu_l, dt_scale):
    """Against an independent root finder (scipy's brentq on the slip speed) and the law
    itself: sliding, R = -N (mu_t u t + mu_l w n) / |v+| with v+ = v_free + k R; at rest,
    the holding force inside the static ellipse."""
    from scipy.optimize import brentq

    from mjworm.core.planar_ground import planar_ground_velocity

    normal = MASS * G
    dt = DT * dt_scale
    u, w, force_t, force_n = planar_ground_velocity(free_t, free_n, normal, MASS, dt,
                                                    law("directional", mu_f, mu_b, mu_l))
    k = dt / MASS
    mu_t = mu_f if free_t > 0 else mu_b
    hold_t, hold_n = -free_t / k, -free_n / k
    if (hold_t / mu_t) ** 2 + (hold_n / mu_l) ** 2 <= normal ** 2 * (1 - 1e-9):
        assert (u, w) == (0.0, 0.0)
        return
    a, c = k * normal * mu_t, k * normal * mu_l

    def excess(rho: float) -> float:
        return (free_t / (rho + a)) ** 2 + (free_n / (rho + c)) ** 2 - 1.0

    rho = brentq(excess, 0.0, math.hypot(free_t, free_n), xtol=1e-15, rtol=1e-14)
    speed = math.hypot(u, w)
    assert speed == pytest.approx(rho, rel=1e-9, abs=1e-12)
    assert u == pytest.approx(free_t + k * force_t, abs=1e-12)
    assert w == pytest.approx(free_n + k * force_n, abs=1e-12)
    if speed > 1e-9:
        assert force_t == pytest.approx(-normal * mu_t * u / speed, rel=1e-7, abs=1e-12)
        assert force_n == pytest.approx(-normal * mu_l * w / speed, rel=1e-7, abs=1e-12)
