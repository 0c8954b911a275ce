"""Planar runs (worm.body = "planar"): the line worm as the planar body's limit, bitwise; the
two engines against each other; the gaits and the tracker; the summary's speeds; the scenario
checks; the MuJoCo engine's Jacobian."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mjworm.core.params import Scenario
from mjworm.errors import ParameterError, ScenarioError
from mjworm.sim.run import simulate
from mjworm.sim.scenario import check, load

#: The line worm on friction, explicit (the planar body's scheme), short.
LINE = ["integration.scheme=\"explicit\"", "integration.dt=2e-4", "duration=4.0"]


def _planar(friction_set: str, extra: tuple[str, ...] = ()) -> list[str]:
    return LINE + ["worm.body=\"planar\"", "ground.mu_lateral=0.7",
                   f"ground.friction_set=\"{friction_set}\"", *extra]


@pytest.mark.parametrize("friction_set", ["ellipse", "box", "directional"])
def test_a_straight_planar_worm_is_the_line_worm_bitwise(friction_set):
    """The rest-move wave on a straight planar chain along its axis: every force lies on the
    axis, and the run is today's line worm on the same ground, to the bit (x), with y = 0."""
    line = simulate(load("example1_coulomb", LINE), "ode")
    planar = simulate(load("example1_coulomb", _planar(friction_set)), "ode")
    assert line.error is None and planar.error is None
    x_line, x_planar = line.trajectory["x"], planar.trajectory["x"]
    assert x_planar.shape == (*x_line.shape, 2)
    np.testing.assert_array_equal(line.trajectory["t"], planar.trajectory["t"])
    np.testing.assert_array_equal(x_planar[..., 0], x_line)
    assert np.all(x_planar[..., 1] == 0.0)
    assert line.summary["mean_distance"] > 0.5  # it crawled


def test_a_straight_planar_worm_in_mujoco_is_the_line_worm():
    """MuJoCo's planar tree on a straight chain: its joint coordinates are linear in the
    points' positions there, so its Euler step is the ODE's to rounding (as the line worm's
    MuJoCo engine is), and nothing moves across the axis."""
    line = simulate(load("example1_coulomb", LINE), "ode").trajectory["x"]
    planar = simulate(load("example1_coulomb", _planar("directional")), "mujoco").trajectory["x"]
    travel = np.abs(line[-1] - line[0]).max()
    assert travel > 0.5
    assert np.abs(planar[..., 0] - line).max() < 1e-12 * max(1.0, travel)
    assert np.all(planar[..., 1] == 0.0)


def test_the_snake_agrees_on_both_engines_and_with_pyelastica_s_number():
    """The PyElastica snake: the engines' forward speeds within 2 % of each other, and both
    within 10 % of PyElastica 1.0.0's 0.02776 m/s (measured by bench/elastica_snake.py on this
    machine; docs/planar.md)."""
    scenario = load("elastica_snake")
    speeds = {}
    for backend in ("ode", "mujoco"):
        result = simulate(scenario, backend)
        assert result.error is None
        speeds[backend] = result.summary["forward_speed"]
        assert result.summary["speed_window_s"] == [12.0, 22.0]
    assert abs(speeds["mujoco"] / speeds["ode"] - 1) < 0.02
    for speed in speeds.values():
        assert abs(speed / 0.027765 - 1) < 0.10


@pytest.mark.parametrize("backend", ["ode", "mujoco"])
def test_the_tracker_makes_the_serpenoid_and_the_snake_slithers(backend):
    """Lateral undulation tracked by the adaptive controller: as the serpenoid's amplitude
    ramps up the stacked error leaves the lambda-tube and the gain grows; then the error
    comes back to the tube and stays at its edge (lambda-tracking), the bending angles follow
    the serpenoid (their error well below its amplitude), and the snake moves forward."""
    scenario = load("snake_serpenoid", ["duration=8.0"])
    result = simulate(scenario, backend)
    assert result.error is None
    trajectory = result.trajectory
    lam = scenario.controller.lam
    assert trajectory["error_norm"].max() > lam  # it left the tube
    assert trajectory["gain"].max() > scenario.controller.k0
    tail = trajectory["t"] > 4.0
    assert trajectory["error_norm"][tail].max() < 1.1 * lam
    error = trajectory["bending_angle"][tail] - trajectory["bending_angle_ref"][tail]
    assert np.sqrt(np.mean(error ** 2)) < 0.25 * scenario.gait.bending_amplitude
    assert result.summary["forward_speed"] > 0.005


def test_the_serpenoid_agrees_on_both_engines():
    scenario = load("snake_serpenoid", ["duration=6.0"])
    ode, mj = (simulate(scenario, b) for b in ("ode", "mujoco"))
    com_ode = ode.trajectory["x"].mean(axis=1)
    com_mj = mj.trajectory["x"].mean(axis=1)
    travel = np.linalg.norm(com_ode[-1] - com_ode[0])
    assert travel > 0.05
    assert np.abs(com_ode - com_mj).max() < 0.02 * travel


def test_a_bending_offset_steers():
    """The curvature offset turns the snake: to the left (positive lateral drift) for a
    positive offset, to the right for a negative one, and about equally."""
    left = simulate(load("snake_serpenoid", ["duration=8.0", "gait.bending_offset=0.05"]), "ode")
    right = simulate(load("snake_serpenoid", ["duration=8.0", "gait.bending_offset=-0.05"]),
                     "ode")
    straight = simulate(load("snake_serpenoid", ["duration=8.0"]), "ode")
    drift = [r.summary["lateral_distance"] - straight.summary["lateral_distance"]
             for r in (left, right)]
    assert drift[0] > 0.01 and drift[1] < -0.01


def test_the_speeds_of_a_known_motion():
    """A chain moving on a circle-free straight line at 0.3 m/s along its heading (30 deg)
    with a lateral sway: the summary's speeds are 0.3 forward and 0.0 across (the sway has
    whole periods in the window)."""
    from mjworm.core.geometry import planar_speeds

    frequency, heading = 0.5, math.radians(30.0)
    t = np.arange(0.0, 22.02, 0.01)
    forward = np.array([math.cos(heading), math.sin(heading)])
    left = np.array([-forward[1], forward[0]])
    body = -np.arange(5)[:, None] * 0.1 * forward  # head first, the tail behind
    sway = 0.02 * np.sin(2 * math.pi * frequency * t)
    com = (0.3 * t)[:, None] * forward + sway[:, None] * left
    x = com[:, None, :] + body[None] - body.mean(axis=0)
    speeds = planar_speeds(t, x, frequency)
    assert speeds["speed_window_s"] == [12.0, 22.0]
    assert speeds["forward_speed"] == pytest.approx(0.3, rel=1e-9)
    assert speeds["lateral_speed"] == pytest.approx(0.0, abs=1e-6)


def test_the_snake_scenario_is_the_rod_as_a_chain():
    """tasks/elastica_snake.toml's [worm] values are rod_chain's of PyElastica's rod."""
    from mjworm.core.planar_body import rod_chain

    scenario = load("elastica_snake")
    expected = rod_chain(scenario.worm.n, length=0.35, radius=0.011 * 0.35, density=1000.0,
                         youngs_modulus=1e6)
    for key, value in expected.items():
        if isinstance(value, str):
            assert getattr(scenario.worm, key) == value
        else:
            assert getattr(scenario.worm, key) == pytest.approx(value, rel=1e-12), key
    mu = 0.35 / (2.0 ** 2 * 9.80665 * 0.1)  # the Froude-number friction, period 2 s
    ground = scenario.ground
    assert (ground.mu_forward, ground.mu_backward, ground.mu_lateral) == pytest.approx(
        (mu, 1.5 * mu, 2.0 * mu), rel=1e-12)
    assert 1.0 / scenario.gait.frequency == 2.0 and scenario.gait.torque_scale == 1.0


@pytest.mark.parametrize(("overrides", "key"), [
    (["worm.body=\"planar\""], "ground.mu_lateral"),  # on spikes too (issue 30)
    (["worm.body=\"planar\"", "ground.model=\"coulomb\"", "ground.mu_forward=0.1",
      "ground.mu_backward=0.2"], "ground.mu_lateral"),
    (["ground.mu_lateral=0.3"], "ground.mu_lateral"),
    (["worm.bending_stiffness=1.0"], "worm.bending_stiffness"),
    (["gait.reference=\"serpenoid\""], "gait.reference"),
    (["ground.friction_set=\"square\""], "ground.friction_set"),
    # the planar body's keys mean nothing on the line (accepted silently before issue 29)
    (["gait.wave_length=0.5"], "gait.wave_length"),
    (["gait.torque_scale=2.0"], "gait.torque_scale"),
    (["gait.bending_offset=0.1"], "gait.bending_offset"),
    (["gait.bending_amplitude=0.2"], "gait.bending_amplitude"),
    (["gait.ramp_up_periods=2.0"], "gait.ramp_up_periods"),
    (["gait.torque_coefficients=[1e-3, 2e-3]"], "gait.torque_coefficients"),
    (["ground.friction_set=\"box\""], "ground.friction_set"),
    (["ground.mu_static_lateral=1.0"], "ground.mu_static_lateral"),
    (["worm.bending_damping=1.0"], "worm.bending_damping"),
])
def test_a_scenario_that_mixes_the_bodies_names_the_key(overrides, key):
    with pytest.raises((ParameterError, ScenarioError)) as caught:
        check(load("example1", overrides))
    assert caught.value.key == key


@pytest.mark.parametrize(("overrides", "key"), [
    (["integration.scheme=\"implicit\""], "integration.scheme"),
    (["integration.dt=1e-3", "integration.record_dt=0.01", "duration=22.0"], "integration.dt"),
    (["transition.enabled=true"], "gait.reference"),  # the transition shifts the wave's gaits
    (["gait.frequency=\"max\""], "gait.frequency"),
    (["gait.torque_coefficients=[1e-3, 2e-3]"], "gait.torque_coefficients"),
    (["ground.friction_set=\"ellipse\"", "ground.mu_forward=0.0"], "ground.mu_forward"),
])
def test_a_planar_scenario_s_bad_value_is_named(overrides, key):
    with pytest.raises((ParameterError, ScenarioError)) as caught:
        check(load("elastica_snake", overrides))
    assert caught.value.key == key


def test_the_line_scenarios_keep_their_defaults():
    """The planar keys default to the line worm's meaning: a line scenario is unchanged."""
    scenario = Scenario()
    assert scenario.worm.body == "line" and scenario.worm.bending_stiffness == 0.0
    assert scenario.ground.mu_lateral is None and scenario.gait.torque_scale == 1.0


# -- the MuJoCo engine's kinematics: J, its transpose, the forward kinematics ---------------

def _random_chain(seed: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    qpos = np.zeros(2 * n)
    qpos[0:3] = rng.normal(size=3)
    qpos[3::2] = 0.2 * rng.normal(size=n - 1)
    qpos[4::2] = 0.6 * rng.normal(size=n - 2)
    return qpos, rng.normal(size=2 * n)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**31), n=st.integers(3, 9))
def test_the_point_jacobian_is_the_kinematics_derivative_and_its_transpose(seed, n):
    from mjworm.core.planar_body import link_frames_into
    from mjworm.engines.mujoco.planar import (
        chain_positions_into,
        generalized_force_into,
        point_motion_into,
    )

    l0 = 0.7
    qpos, qdot = _random_chain(seed, n)
    x, links = np.zeros((n, 2)), np.zeros((n - 1, 4))
    chain_positions_into(l0, qpos, x)
    link_frames_into(x, np.zeros_like(x), links)
    motion = np.zeros((n, 2))
    point_motion_into(x, links, qdot, motion)
    h = 1e-6
    ahead, behind = np.zeros((n, 2)), np.zeros((n, 2))
    chain_positions_into(l0, qpos + h * qdot, ahead)
    chain_positions_into(l0, qpos - h * qdot, behind)
    np.testing.assert_allclose(motion, (ahead - behind) / (2 * h), atol=1e-7)
    force = np.random.default_rng(seed + 1).normal(size=(n, 2))
    generalized = np.zeros(2 * n)
    generalized_force_into(x, links, force, generalized)
    assert float(np.sum(force * motion)) == pytest.approx(float(generalized @ qdot), abs=1e-10)


def test_the_mujoco_model_starts_where_it_is_put():
    """MuJoCo's own kinematics of the planar model's joint coordinates are the chain's
    positions (the engine checks it for the straight start; here for a bent one)."""
    import mujoco

    from mjworm.engines.mujoco.planar import (
        chain_positions_into,
        planar_scene_spec,
        point_positions,
    )

    scenario = load("elastica_snake")
    n = scenario.worm.n
    model = planar_scene_spec(scenario).compile()
    data = mujoco.MjData(model)
    qpos, _ = _random_chain(7, n)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    x = np.zeros((n, 2))
    chain_positions_into(scenario.worm.rest_length, qpos, x)
    np.testing.assert_allclose(point_positions(model, data, n), x, atol=1e-12)


def test_the_speeds_need_no_recording():
    """A run without a trajectory (a sweep's) reports the same speeds as a recorded one, and
    the recorded one's are those of its samples."""
    from mjworm.core.geometry import planar_speeds

    scenario = load("elastica_snake", ["duration=12.0"])
    recorded = simulate(scenario, "ode")
    bare = simulate(scenario, "ode", record=False)
    assert bare.trajectory == {}
    for key in ("forward_speed", "lateral_speed", "speed_window_s"):
        assert bare.summary[key] == recorded.summary[key]
    from_samples = planar_speeds(recorded.trajectory["t"], recorded.trajectory["x"], 0.5)
    assert from_samples["forward_speed"] == pytest.approx(recorded.summary["forward_speed"],
                                                          rel=1e-12)
    assert recorded.summary["speed_window_s"] == [2.0, 12.0]
