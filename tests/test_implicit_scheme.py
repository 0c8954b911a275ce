"""The implicit scheme end to end: analytic decay, both engines alike, accuracy, stability."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mjworm.core import params
from mjworm.core.loop import ClosedLoop
from mjworm.core.params import IMPLICIT_THETA, GroundParams, WormParams
from mjworm.engines.mujoco.physics import MujocoPhysics
from mjworm.engines.ode import OdePhysics
from mjworm.errors import ParameterError
from mjworm.sim import run as runner
from mjworm.sim import scenario
from mjworm.sim.recording import Recorder
from mjworm.studies import validate

IMPLICIT = ['integration.scheme="implicit"']
FRICTIONLESS = GroundParams(model="coulomb", mu_forward=0.0, mu_backward=0.0)


@pytest.mark.parametrize("dt", [1e-3, 1e-2, 0.1])
def test_two_masses_and_a_damper_decay_as_the_trapezoidal_rule(dt: float) -> None:
    """On a level, frictionless ground the links' relative velocity w obeys m w' = -2 d w
    (the springs at rest length act only to first order in the displacement, so they are made
    negligible); each step multiplies w by (1 - theta h r) / (1 + theta h r), r = 2 d / m, at
    any step size: the scheme is stable where the explicit one (|1 - h r| > 1 for h > 0.2 s
    here) is not."""
    worm = WormParams(n=2, mass=2.0, stiffness=1e-15, damping=40.0, rest_length=1.0)
    physics = OdePhysics(worm, dt=dt, gravity=9.806, x0=np.array([[0.0, -1.0]]),
                         ground=FRICTIONLESS, scheme="implicit")
    physics.v[:] = [[1.0, -1.0]]
    rate = 2.0 * worm.damping / worm.mass
    factor = (1.0 - IMPLICIT_THETA * dt * rate) / (1.0 + IMPLICIT_THETA * dt * rate)
    for step in range(1, 20):
        physics.step(np.zeros((1, 1)), np.zeros(1))
        relative = physics.v[0, 0] - physics.v[0, 1]
        assert relative == pytest.approx(2.0 * factor**step, rel=1e-9, abs=1e-12)
        assert physics.v[0].sum() == pytest.approx(0.0, abs=1e-12)  # momentum is kept


def test_implicit_spikes_hold_a_passive_worm_and_release_it_forward() -> None:
    """Pushed back the spikes hold (v = 0, F_Z = the push); pushed forward they let go."""
    worm = WormParams(n=4)
    physics = OdePhysics(worm, dt=1e-3, gravity=9.806, x0=-np.arange(4.0)[None, :],
                         scheme="implicit")
    spike = physics.step(np.zeros((1, 3)), np.radians([30.0]))
    assert np.all(physics.v == 0.0)
    assert spike == pytest.approx(np.full((1, 4), worm.mass * 9.806 * 0.5), rel=1e-12)
    spike = physics.step(np.zeros((1, 3)), np.radians([-30.0]))
    assert np.all(physics.v > 0.0) and np.all(spike == 0.0)


@pytest.mark.parametrize("name", ["example1", "example3"])
def test_mujoco_integrates_the_same_implicit_scheme(name: str) -> None:
    """mjworm validate's tolerances hold for the implicit scheme (Example 3: its first 60 s,
    through the slope change to 60 degrees and the downshifts after it)."""
    overrides = [*IMPLICIT, "integration.dt=1e-3"]
    if name == "example3":
        overrides.append("duration=60")
    report = validate.compare(scenario.load(name, overrides))
    assert report.ok, validate.format_report(report)
    assert report.row("head_distance").deviation < 1e-9


def test_compiled_stretches_equal_single_steps_under_the_implicit_scheme() -> None:
    """With a transition, a saturation and a slope change in play, bitwise, both engines."""
    overrides = [*IMPLICIT, "duration=12.0", "worm.n=5", "gait.a=2", "gait.start=[1,2]",
                 "transition.enabled=true", "transition.actuator_limit=0.9",
                 "ramp.changes=[{at_mean_distance=2.0,slope_deg=45.0}]",
                 "integration.dt=1e-3", "integration.record_dt=0.02"]
    sc = scenario.load("example1", overrides)
    for backend in ("ode", "mujoco"):
        results = []
        for hook in (None, lambda *args: None):
            loop = ClosedLoop(sc)
            physics = runner.make_physics(sc, backend, loop.initial_positions())
            recorder = Recorder(20)
            stats = runner.run_loop(sc, physics, loop, recorder=recorder, on_step=hook)
            results.append((recorder.arrays(0), stats, loop))
        (fused, fused_stats, fused_loop), (stepped, stepped_stats, stepped_loop) = results
        assert len(fused_loop.gait_changes[0]) > 1 and len(fused_loop.slope_changes[0]) == 1
        assert fused_loop.gait_changes == stepped_loop.gait_changes
        for key in fused:
            assert np.array_equal(fused[key], stepped[key]), (backend, key)
        assert np.array_equal(fused_stats.max_spike_force, stepped_stats.max_spike_force)


def test_the_saturated_actuators_stay_at_their_limit() -> None:
    """Example 4's limit 0.99 u_max holds for the forces the implicit step applies."""
    sc = scenario.load("example4", [*IMPLICIT, "integration.dt=1e-3", "duration=90"])
    result = runner.simulate(sc, "ode")
    limit = sc.transition.actuator_saturation
    assert result.summary["max_abs_actuator_force"] <= limit * (1 + 1e-12)
    assert result.summary["max_abs_actuator_force"] >= limit * (1 - 1e-9)  # it saturates


def test_implicit_is_close_to_the_converged_explicit_run() -> None:
    """Example 1 for 12 s: the implicit scheme at 1e-3 and 2e-3 s against the explicit one at
    5e-5 s (converged to better than 0.05 %): head distance, peak loads and gain within 0.1 %
    (the issue asks for 0.5 %)."""
    def numbers(overrides: list[str]) -> np.ndarray:
        summary = runner.simulate(scenario.load("example1", ["duration=12", *overrides]),
                                  "ode", record=False).summary
        return np.array([summary[k] for k in ("head_distance", "max_spike_force",
                                              "max_abs_actuator_force", "gain_max")])

    reference = numbers(["integration.dt=5e-5"])
    coarse = numbers([*IMPLICIT, "integration.dt=2e-3", "integration.record_dt=0.02"])
    fine = numbers([*IMPLICIT, "integration.dt=1e-3"])
    coarse_error = np.abs(coarse / reference - 1)
    fine_error = np.abs(fine / reference - 1)
    assert coarse_error.max() < 1e-3, coarse_error
    assert fine_error.max() < 1e-3, fine_error


def test_stability_bounds_of_the_implicit_scheme() -> None:
    """The explicit bound refuses 2e-3 s at Example 1's gain; the implicit bound is the
    springs' 2 / w; the trapezoidal gain limit is where h^2 w^2 = 4."""
    worm, controller = WormParams(), params.ControllerParams()
    gain = 766.0
    explicit = params.max_stable_dt(worm, controller, gain)
    implicit = params.max_stable_dt(worm, controller, gain, "implicit")
    omega = math.sqrt(params.chain_eigenvalue_max(worm.n) * (worm.stiffness + gain) / worm.mass)
    assert explicit < 1e-3 < 2e-3 < implicit == pytest.approx(2.0 / omega, rel=1e-12)
    limit = params.max_stable_gain(worm, controller, 2e-3, "implicit")
    assert params.max_stable_dt(worm, controller, limit, "implicit") == pytest.approx(2e-3)
    with pytest.raises(ParameterError, match="integration.dt"):
        scenario.load("example1", ['integration.scheme="explicit"', "integration.dt=2e-3",
                                   "integration.record_dt=0.02"])
    scenario.load("example1", [*IMPLICIT, "integration.dt=2e-3", "integration.record_dt=0.02"])


def test_the_implicit_scheme_refuses_what_it_cannot_solve() -> None:
    with pytest.raises(ParameterError, match="spikes.mode"):
        scenario.load("example1", [*IMPLICIT, 'spikes.mode="ratchet"'])
    with pytest.raises(ParameterError, match="integration.scheme = 'trapezoid'"):
        scenario.load("example1", ['integration.scheme="trapezoid"'])


def test_mujoco_single_step_matches_the_ode_engine() -> None:
    """One step from a moving state, through the engines' own step(): to rounding."""
    sc = scenario.load("example1", [*IMPLICIT, "integration.dt=1e-3"])
    x0 = -np.arange(sc.worm.n, dtype=float)[None, :]
    rng = np.random.default_rng(4)
    ode = OdePhysics(sc.worm, dt=1e-3, gravity=sc.ramp.gravity, x0=x0, scheme="implicit")
    mj = MujocoPhysics(sc, x0=x0)
    velocity = np.abs(rng.normal(size=x0.shape)) * rng.integers(0, 2, x0.shape)
    ode.v[:] = velocity
    mj.v[:] = velocity
    slope = np.radians([30.0])
    for _ in range(50):
        u = rng.normal(size=(1, sc.worm.n - 1)) * 20.0
        a = ode.step(u, slope).copy()
        b = mj.step(u, slope)
        assert np.allclose(a, b, rtol=1e-9, atol=1e-9)
        assert np.allclose(ode.x, mj.x, rtol=0, atol=1e-12)
