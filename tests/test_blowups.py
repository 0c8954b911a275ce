"""Issue 31, every blow-up caught: the planar step check counts the dampers, and a chain that
tears stops with SimulationDiverged saying when, on both engines (before, the ODE ran such a
chain to its end and exited 0, its links 10^3 times their rest length)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import mjworm
from mjworm.core.bodies.planar import RUNAWAY_STRETCH, planar_stable_dt
from mjworm.core.params import WormParams
from mjworm.errors import ScenarioError
from mjworm.sim.run import simulate


def _amplification(omega: float, rate: float, dt: float) -> float:
    """The spectral radius of one symplectic Euler step of x'' + rate x' + omega^2 x = 0."""
    step = np.array([[1.0 - (omega * dt) ** 2, dt * (1.0 - rate * dt)],
                     [-dt * omega ** 2, 1.0 - rate * dt]])
    return float(np.max(np.abs(np.linalg.eigvals(step))))


@settings(max_examples=60, deadline=None)
@given(stiffness=st.floats(1.0, 1e4), bending=st.floats(0.0, 1.0),
       damping=st.floats(1e-6, 10.0), bending_damping=st.floats(0.0, 1e-1),
       mass=st.floats(1e-3, 10.0), rest_length=st.floats(1e-2, 1.0))
def test_the_stable_step_is_the_fastest_mode_s_bound(stiffness, bending, damping,
                                                     bending_damping, mass, rest_length):
    """Just below the bound the fastest mode's step neither grows nor rings up; just above it
    grows: the bound is that of the damped mode, not the undamped 2 / omega."""
    worm = WormParams(body="planar", n=5, mass=mass, stiffness=stiffness, damping=damping,
                      rest_length=rest_length, bending_stiffness=bending,
                      bending_damping=bending_damping)
    limit, omega, rate = planar_stable_dt(worm)
    assert _amplification(omega, rate, 0.999 * limit) <= 1.0 + 1e-9
    assert _amplification(omega, rate, 1.001 * limit) > 1.0
    assert limit <= 2.0 / omega * (1 + 1e-12)


def test_a_step_too_long_for_the_dampers_is_refused():
    """The snake with a bending damper of 1e-3 N m s/rad needs dt < 3e-5 s: 4e-4 s is refused
    naming integration.dt (before, it ran and tore the chain without a word)."""
    with pytest.raises(ScenarioError, match=r"integration\.dt.*damped"):
        mjworm.load_scenario("elastica_snake", ["worm.bending_damping=1e-3"])
    mjworm.load_scenario("elastica_snake", ["worm.bending_damping=1e-3",
                                            "integration.dt=2.5e-5"])


@pytest.mark.parametrize("record", [True, False])
@pytest.mark.parametrize("backend", ["ode", "mujoco"])
def test_a_torn_chain_stops_the_run_saying_when(backend, record):
    """Torques 300 times the snake's tear it within a second: the run ends diverged at a
    time inside the run, its summary at the last instant found within bounds."""
    sc = mjworm.load_scenario("elastica_snake", ["gait.torque_scale=300", "duration=1"])
    result = simulate(sc, backend, record=record)
    assert result.error is not None and "diverged at t = " in result.error
    assert 0 < result.summary["t_end"] < 1.0
    if backend == "ode":  # MuJoCo warns of its bad accelerations first
        assert "the chain tore" in result.error


@pytest.mark.parametrize("stretch", [0.9, 1.1])
def test_a_link_past_the_runaway_stretch_is_a_torn_chain(stretch):
    """The planar body's runaway check names the one link past RUNAWAY_STRETCH x l0."""
    from mjworm.core.loop import body_named

    sc = mjworm.load_scenario("elastica_snake")
    l0 = sc.worm.rest_length

    class Physics:
        x = np.zeros((1, sc.worm.n, 2))
    Physics.x[0, :, 0] = -np.arange(sc.worm.n) * l0
    Physics.x[0, 7:, 1] -= stretch * RUNAWAY_STRETCH * l0  # link 7 (points 6 to 7) stretched
    words = body_named("planar").runaway(sc, Physics)
    assert (words.startswith("link 7 is") and "tore" in words) if stretch > 1 else words == ""


def test_a_snake_episode_that_tears_the_chain_ends_diverged():
    """The snake crawl task on the ODE without its bending dampers, under random torques: the
    chain tears (its links pass 10 x their rest length, all finite) and the episode ends as
    terminated with info["diverged"] (before, it ran on with links of 2 m, rewarded)."""
    import gymnasium

    import mjworm  # noqa: F401  (registers the ids)

    env = gymnasium.make("mjworm/SnakeCrawl-v0", backend="ode", bending_damping=None,
                         random=0)
    env.action_space.seed(1)
    env.reset(seed=0)
    for _ in range(1000):
        _, _, terminated, truncated, info = env.step(env.action_space.sample())
        if terminated or truncated:
            break
    assert terminated and not truncated
    assert "tore" in info["diverged"] and "diverged at t = " in info["diverged"]
    env.close()
