"""The ground law (mjworm.core.ground): the kernel, the [ground] table, and analytic checks of
Coulomb friction on both engines (docs/friction.md derives the conditions)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mjworm.core.ground import GroundLaw, coulomb_step_into, ground_law, holds_at_rest
from mjworm.core.params import GroundParams
from mjworm.core.spikes import spike_step_into
from mjworm.errors import ParameterError, ScenarioError
from mjworm.sim import run as runner
from mjworm.sim import scenario as scenarios

G = 9.806
BACKENDS = ("ode", "mujoco")
finite = st.floats(-1e3, 1e3, allow_nan=False)
coefficient = st.floats(0.0, 3.0, allow_nan=False)


def law(mu_f=0.0, mu_b=math.inf, mu_sf=None, mu_sb=None) -> GroundLaw:
    return ground_law(GroundParams(model="coulomb", mu_forward=mu_f, mu_backward=mu_b,
                                   mu_static_forward=mu_sf, mu_static_backward=mu_sb), G)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(finite, finite), min_size=1, max_size=8),
       st.floats(-1.5, 1.5))
def test_spike_limit_is_the_spike_kernel_bitwise(rows, slope):
    v = np.array([[r[0] for r in rows]])
    f = np.array([[r[1] for r in rows]])
    v1, r1, v2, r2 = (np.empty_like(v) for _ in range(4))
    spike_step_into(v, f, 1.0, 2e-4, v1, r1)
    coulomb_step_into(v, f, 1.0, 2e-4, np.array([math.cos(slope)]), law(), v2, r2)
    assert np.array_equal(v1, v2) and np.array_equal(r1, r2)


@settings(max_examples=300, deadline=None)
@given(finite, finite, coefficient, coefficient, coefficient, coefficient,
       st.floats(0.0, 1.5))
def test_coulomb_step_obeys_the_set_valued_law(v, force, mu_f, mu_b, extra_f, extra_b,
                                               slope):
    mass, dt = 1.3, 1e-3
    ground = law(mu_f, mu_b, mu_f + extra_f, mu_b + extra_b)
    normal = mass * G * math.cos(slope)
    new, friction = np.empty((1, 1)), np.empty((1, 1))
    coulomb_step_into(np.array([[v]]), np.array([[force]]), mass, dt,
                      np.array([math.cos(slope)]), ground, new, friction)
    new, friction = float(new[0, 0]), float(friction[0, 0])
    free = v + dt * force / mass
    # momentum balance over the step
    assert new == pytest.approx(free + dt * friction / mass, abs=1e-9 * (1 + abs(free)))
    if new > 0:
        assert friction == pytest.approx(-mu_f * normal)
    elif new < 0:
        assert friction == pytest.approx(mu_b * normal)
    else:  # at rest: held within the static limits
        assert -(mu_f + extra_f) * normal * (1 + 1e-12) <= friction
        assert friction <= (mu_b + extra_b) * normal * (1 + 1e-12)
    # friction never reverses the free motion
    assert new * free >= 0


def test_kinetic_friction_that_would_reverse_ends_at_rest():
    ground = law(0.5, 0.5)
    new, friction = np.empty((1, 1)), np.empty((1, 1))
    # moving forward at 1 mm/s with no other force: friction would reverse it within 1e-3 s
    coulomb_step_into(np.array([[1e-3]]), np.zeros((1, 1)), 1.0, 1e-3, np.ones(1), ground,
                      new, friction)
    assert new[0, 0] == 0.0 and friction[0, 0] == pytest.approx(-1.0)


@pytest.mark.parametrize("overrides, key", [
    (["ground.model=coulomb", "ground.mu_forward=-0.1"], "ground.mu_forward"),
    (["ground.model=coulomb", "ground.mu_backward=nan"], "ground.mu_backward"),
    (["ground.model=coulomb", "ground.mu_forward=0.4", "ground.mu_static_forward=0.3"],
     "ground.mu_static_forward"),
    (["ground.model=coulomb", "ground.mu_backward=0.5", "ground.mu_static_backward=0.4"],
     "ground.mu_static_backward"),
    (["ground.model=coulomb", "ground.mu_forward=inf"], "ground.mu_forward"),
    (["ground.mu_forward=0.3"], "ground.mu_forward"),
    (["ground.model=coulomb", "ground.mu_forward=0.3", "ground.mu_backward=0.6",
      "ground.solver=contact"], "ground.solver"),
    (["ground.model=ice"], "ground.model"),
    (["ground.model=coulomb", "spikes.mode=ratchet"], "spikes.mode"),
    (["controller.enabled=false"], "transition.enabled"),
])
def test_bad_ground_is_refused_with_key_and_value(overrides, key):
    base = "example2" if "controller.enabled=false" in overrides else "example1"
    with pytest.raises(ScenarioError) as info:
        scenarios.load(base, overrides)
    assert info.value.key == key
    assert key in str(info.value)


def test_contact_refusal_says_the_cone_is_symmetric():
    with pytest.raises(ParameterError, match="symmetric along an axis"):
        GroundParams(model="coulomb", mu_forward=0.2, mu_backward=0.5, solver="contact")


def test_infinite_backward_coefficients_are_accepted():
    sc = scenarios.load("example1", ["ground.model=coulomb", "ground.mu_backward=inf",
                                     "ground.mu_static_backward=inf"])
    assert math.isinf(sc.ground.static_backward)


def passive(slope_deg: float, duration: float, n: int = 3, **ground) -> list[str]:
    """Overrides for a passive worm (u = 0) of n masses on a constant slope."""
    out = [f"duration={duration}", f"worm.n={n}", "gait.a=1", "gait.start=[1]",
           "gait.frequency=0.1", "controller.enabled=false", f"ramp.slope_deg={slope_deg}",
           "ground.model=coulomb", "integration.dt=1e-3"]
    return out + [f"ground.{k}={v}" for k, v in ground.items()]


def euler_displacement(acceleration: float, steps: int, dt: float) -> float:
    """m, symplectic Euler from rest under a constant acceleration: a dt^2 n (n + 1) / 2."""
    return acceleration * dt * dt * steps * (steps + 1) / 2


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("slope, mu_b, mu_sb", [
    (20.0, 0.5, None), (30.0, 0.3, None), (30.0, 0.3, 0.6), (30.0, 0.3, 0.55),
    (45.0, 1.0, None), (40.0, math.inf, None)])
def test_passive_worm_on_an_incline_holds_iff_tan_within_static(backend, slope, mu_b, mu_sb):
    ground = {"mu_forward": 0.1, "mu_backward": mu_b}
    if mu_sb is not None:
        ground["mu_static_backward"] = mu_sb
    sc = scenarios.load("example1", passive(slope, 1.0, **ground))
    result = runner.simulate(sc, backend)
    x = np.asarray(result.trajectory["x"])
    moved = x[-1] - x[0]
    alpha = math.radians(slope)
    static = mu_b if mu_sb is None else mu_sb
    assert holds_at_rest(slope, sc.ground) == (math.tan(alpha) <= static)
    if math.tan(alpha) <= static:
        np.testing.assert_allclose(moved, 0.0, atol=1e-12)  # MuJoCo: rounding of qacc
        assert result.summary["max_backward_slip"] == pytest.approx(0.0, abs=1e-12)
    else:
        acceleration = -G * (math.sin(alpha) - mu_b * math.cos(alpha))
        expected = euler_displacement(acceleration, 1000, 1e-3)
        np.testing.assert_allclose(moved, expected, rtol=1e-9)
        assert result.summary["max_backward_slip"] == pytest.approx(-expected, rel=1e-9)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("slope, mu_f, mu_sf", [(-20.0, 0.5, None), (-30.0, 0.3, None),
                                                (-30.0, 0.3, 0.6), (-10.0, 0.0, None)])
def test_passive_worm_downhill_uses_the_forward_coefficients(backend, slope, mu_f, mu_sf):
    ground = {"mu_forward": mu_f, "mu_backward": 2.0}
    if mu_sf is not None:
        ground["mu_static_forward"] = mu_sf
    sc = scenarios.load("example1", passive(slope, 1.0, **ground))
    x = np.asarray(runner.simulate(sc, backend).trajectory["x"])
    alpha = math.radians(slope)
    static = mu_f if mu_sf is None else mu_sf
    if -math.tan(alpha) <= static:
        np.testing.assert_allclose(x[-1], x[0], atol=1e-12)
    else:  # slides forward, down the slope, against mu_forward
        acceleration = -G * math.sin(alpha) - mu_f * G * math.cos(alpha)
        np.testing.assert_allclose(x[-1] - x[0], euler_displacement(acceleration, 1000, 1e-3),
                                   rtol=1e-9)


def overdamped_contraction(t: np.ndarray, tension: float, friction: float, stiffness: float,
                           damping: float, mass: float) -> np.ndarray:
    """l(t) - l0 of a symmetric two-mass worm contracting under a constant tension.

    Each half is ``(m/2) l'' + d l' + c (l - l0) = -(T - mu N)``, from rest at l0: the closed
    form of the overdamped oscillator (Table 4's c, d, m: zeta = 1.118).
    """
    m = mass / 2
    target = -(tension - friction) / stiffness
    disc = math.sqrt(damping**2 - 4 * m * stiffness)
    r1, r2 = (-damping + disc) / (2 * m), (-damping - disc) / (2 * m)
    c1 = -target * r2 / (r2 - r1)
    c2 = target * r1 / (r2 - r1)
    return target + c1 * np.exp(r1 * t) + c2 * np.exp(r2 * t)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("tension", [2.0, 6.0])
def test_worm_pulled_by_a_constant_force_moves_as_the_closed_form(backend, tension):
    """Two masses on flat ground, symmetric friction mu = 0.3, a held link tension T."""
    mu = 0.3
    sc = scenarios.load("example1", passive(0.0, 2.0, n=2, mu_forward=mu, mu_backward=mu)
                        + ["integration.dt=1e-4", "integration.record_dt=0.01"])
    from mjworm.core.loop import ClosedLoop
    from mjworm.sim.recording import Recorder
    loop = ClosedLoop(sc)
    loop.signals.actuator_force[:] = tension
    physics = runner.make_physics(sc, backend, loop.initial_positions())
    recorder = Recorder(100)
    runner.run_loop(sc, physics, loop, recorder=recorder)
    trajectory = recorder.arrays(0)
    t, x = np.asarray(trajectory["t"]), np.asarray(trajectory["x"])
    recorder.close()
    length = x[:, 0] - x[:, 1] - 1.0
    friction = mu * G
    if tension <= friction:
        np.testing.assert_allclose(length, 0.0, atol=1e-12)
    else:
        expected = overdamped_contraction(t, tension, friction, 10.0, 5.0, 1.0)
        np.testing.assert_allclose(length, expected, atol=2e-4 * abs(expected[-1]) + 1e-12)
        # symmetric: the centre stays put
        np.testing.assert_allclose(x.mean(axis=1), -0.5, atol=1e-9)


def zimmermann(slope: float, mu_f: float, mu_b: float, backend: str = "ode",
               frequency: float = 0.05, periods: int = 4) -> tuple[float, float]:
    """(mean speed, executed stroke x f) of the quasi-static two-mass worm, last two periods."""
    sc = scenarios.load("example1", [
        f"duration={periods / frequency}", "worm.n=2", "gait.a=1", "gait.start=[1]",
        f"gait.frequency={frequency}", f"ramp.slope_deg={slope}", "ground.model=coulomb",
        f"ground.mu_forward={mu_f}", f"ground.mu_backward={mu_b}", "integration.dt=1e-3"])
    trajectory = runner.simulate(sc, backend).trajectory
    t, x = np.asarray(trajectory["t"]), np.asarray(trajectory["x"])
    window = t >= (periods - 2) / frequency
    speed = (x[window][-1].mean() - x[window][0].mean()) / (t[window][-1] - t[window][0])
    length = x[window, 0] - x[window, 1]
    return speed, (length.max() - length.min()) * frequency


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("slope, mu_f, mu_b, sign", [
    (10.0, 0.1, 1.0, 1),  # mu_b > mu_f + 2 tan(alpha) = 0.453: the resting mass holds
    (10.0, 0.1, 0.5, 1),
    (10.0, 0.1, 0.4, -1),  # tan(alpha) <= mu_b < 0.453: the resting mass slides back instead
    (10.0, 0.1, 0.25, -1),
    (0.0, 0.3, 0.3, 0),  # symmetric and flat: no net motion
])
def test_zimmermann_steigenberger_two_mass_worm(backend, slope, mu_f, mu_b, sign):
    speed, stroke_rate = zimmermann(slope, mu_f, mu_b, backend)
    assert speed == pytest.approx(sign * stroke_rate, rel=0.03, abs=1e-3 * stroke_rate)


@pytest.mark.slow
def test_spike_limit_reproduces_example1_on_both_engines():
    """mu_forward = 0, mu_backward = inf is the spike model (to rounding; in fact bitwise)."""
    spikes = scenarios.load("example1")
    limit = scenarios.load("example1", ["ground.model=coulomb", "ground.mu_forward=0",
                                        "ground.mu_backward=inf"])
    for backend in BACKENDS:
        a = runner.simulate(spikes, backend)
        b = runner.simulate(limit, backend)
        for key in ("x", "v", "spike_force", "actuator_force", "gain"):
            np.testing.assert_allclose(np.asarray(b.trajectory[key]),
                                       np.asarray(a.trajectory[key]), rtol=1e-12, atol=1e-12)
        assert b.summary["head_distance"] == pytest.approx(a.summary["head_distance"],
                                                           rel=1e-12)


#: MuJoCo's contacts are outside the implicit step: both runs of a comparison step explicitly.
EXPLICIT = ['integration.scheme="explicit"']


def contact_run(overrides: list[str]):
    """The same scenario with the exact law (ODE) and with MuJoCo's own contacts."""
    overrides = EXPLICIT + overrides
    exact = runner.simulate(scenarios.load("example1", overrides), "ode")
    contact = runner.simulate(scenarios.load("example1", overrides + ["ground.solver=contact"]),
                              "mujoco")
    assert contact.error is None
    return exact, contact


def test_mujoco_contacts_creep_little_where_the_exact_law_holds():
    """20 deg, mu = 0.5 (tan/mu = 0.73): the exact law holds; MuJoCo creeps < 1e-5 m/s."""
    exact, contact = contact_run(passive(20.0, 4.0, mu_forward=0.5, mu_backward=0.5)
                                 + ["integration.dt=2e-4"])
    x = np.asarray(contact.trajectory["x"])
    np.testing.assert_allclose(np.asarray(exact.trajectory["x"])[-1], x[0], atol=1e-12)
    assert np.max(np.abs(x - x[0])) < 1e-4  # measured 2.8e-5 m
    t = np.asarray(contact.trajectory["t"])
    late = t >= 3.0
    creep = (x[late][-1] - x[late][0]) / (t[late][-1] - t[late][0])
    assert np.max(np.abs(creep)) < 1e-5  # m/s, measured 6.8e-6


def test_mujoco_contacts_slide_like_the_exact_law():
    """30 deg, mu = 0.3: both slide back at g (sin - mu cos); 19 m in 4 s, within 5 mm."""
    exact, contact = contact_run(passive(30.0, 4.0, mu_forward=0.3, mu_backward=0.3)
                                 + ["integration.dt=2e-4"])
    dx = np.abs(np.asarray(contact.trajectory["x"]) - np.asarray(exact.trajectory["x"]))
    assert np.max(dx) < 5e-3  # measured 1.8e-3 m


@pytest.mark.slow
def test_mujoco_contacts_crawl_like_the_exact_law():
    """A crawling worm (a = 7, 10 deg, mu = 0.6 both ways): 2 % and 2 cm (validate's bounds)."""
    from mjworm.studies import validate
    sc = scenarios.load("example1", [
        "duration=20", "ramp.slope_deg=10", "gait.a=7", "gait.start=[1,2,3,4,5,6,7]",
        "gait.direction=l", "ground.model=coulomb", "ground.mu_forward=0.6",
        "ground.mu_backward=0.6", "ground.solver=contact", *EXPLICIT, "integration.dt=2e-4"])
    report = validate.compare(sc)
    assert report.mode == "contact"
    assert report.ok, validate.format_report(report)
