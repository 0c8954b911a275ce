"""Issue 30, the paper's method on the planar worm: spikes that hold each point against sliding
backward along its tangent (Coulomb friction across it), slope changes, and the gait
transition. Straight up the slope the planar worm is the line worm, bitwise on the ODE engine
(the same explicit scheme and dt) and to rounding on MuJoCo."""

from __future__ import annotations

import numpy as np
import pytest

from mjworm.errors import ScenarioError
from mjworm.sim.run import simulate
from mjworm.sim.scenario import load

#: The line worm's explicit scheme at a step that the planar controller's joints also take.
EXPLICIT = ['integration.scheme="explicit"', "integration.dt=5e-5"]
PLANAR = ['worm.body="planar"', "ground.mu_lateral=0.7"]
#: The line's summary fields, which a straight planar worm reproduces.
SHARED = ("t_end", "head_distance", "mean_distance", "max_spike_force",
          "max_abs_actuator_force", "gain_final", "gain_max", "max_backward_slip",
          "no_gait_holds", "gait_changes", "slope_changes")


def _pair(task: str, overrides: list[str], backend: str = "ode"):
    line = simulate(load(task, EXPLICIT + overrides), "ode")
    planar = simulate(load(task, EXPLICIT + overrides + PLANAR), backend)
    assert line.error is None and planar.error is None, (line.error, planar.error)
    return line, planar


@pytest.mark.parametrize(("task", "overrides"), [
    ("example1", ["duration=6"]),  # spikes, one gait
    ("example3", ["duration=24", "ramp.changes=[{at_mean_distance = 2.0, slope_deg = 45.0}]"]),
    ("example3_coulomb", ["duration=24",
                          "ramp.changes=[{at_mean_distance = 2.0, slope_deg = 45.0}]"]),
])
def test_the_straight_planar_worm_is_the_line_worm_bitwise(task, overrides):
    """On spikes and on friction, with its gait shifts and a slope change: every position,
    and the line's summary fields, to the bit; nothing moves across the slope."""
    line, planar = _pair(task, overrides)
    np.testing.assert_array_equal(planar.trajectory["x"][..., 0], line.trajectory["x"])
    assert np.all(planar.trajectory["x"][..., 1] == 0.0)
    for key in SHARED:
        assert planar.summary[key] == line.summary[key], key
    assert line.summary["mean_distance"] > 1.0
    if task != "example1":
        assert len(line.summary["gait_changes"]) > 2 and line.summary["slope_changes"]


def test_the_straight_planar_worm_in_mujoco_is_the_line_worm():
    """MuJoCo's planar chain, its plane tilted at the slope change: within 1e-9 m of the line
    worm's positions."""
    line, planar = _pair("example3", ["duration=24",
                                      "ramp.changes=[{at_mean_distance = 2.0, slope_deg = 45.0}]"],
                         backend="mujoco")
    assert np.abs(planar.trajectory["x"][..., 0] - line.trajectory["x"]).max() < 1e-9
    shifts = [(c["a"], c["t"]) for c in planar.summary["gait_changes"]]
    expected = [(c["a"], c["t"]) for c in line.summary["gait_changes"]]
    assert [a for a, _ in shifts] == [a for a, _ in expected]
    np.testing.assert_allclose([t for _, t in shifts], [t for _, t in expected], atol=1e-9)
    assert len(planar.summary["slope_changes"]) == 1


@pytest.mark.parametrize("backend", ["ode", "mujoco"])
def test_the_spikes_hold_every_point_against_sliding_back_along_its_tangent(backend):
    """A steering planar worm on spikes across a 30 deg ramp: its points slide sideways (the
    lateral friction lets them) but never backward along their tangent, and the ground pushes
    each point forward along it or not at all."""
    from mjworm.core.planar_body import link_frames_into, link_tangent

    sc = load("example1", [*EXPLICIT, 'worm.body="planar"', "ground.mu_lateral=0.3",
                           "gait.bending_offset=0.05", "duration=6"])
    result = simulate(sc, backend)
    assert result.error is None
    x, v, force = (result.trajectory[k][:, 0] if result.trajectory[k].ndim == 4
                   else result.trajectory[k] for k in ("x", "v", "ground_force"))
    links = np.zeros((sc.worm.n - 1, 4))
    along, lateral, holding, turning = [], [], [], []
    for xs, vs, fs in zip(x[1:], v[1:], force[1:], strict=True):
        link_frames_into(xs, vs, links)
        turning.append(np.max(np.abs(links[:, 3])))
        for i in range(sc.worm.n):
            tx, ty = link_tangent(links, i)
            along.append(vs[i, 0] * tx + vs[i, 1] * ty)
            lateral.append(vs[i, 1] * tx - vs[i, 0] * ty)
            holding.append(fs[i, 0] * tx + fs[i, 1] * ty)
    # the spike acts along the tangent at the step's start; a sample's tangent is the step's
    # end's, turned by at most dt times the fastest link's turning rate
    turned = sc.integration.dt * max(turning)
    scale = float(np.max(np.abs(along)))
    assert min(along) >= -2 * turned * scale  # the spikes hold
    assert min(holding) >= -2 * turned * max(holding)
    assert np.max(np.abs(lateral)) > 1e-3 * scale  # it does slide across
    assert result.summary["mean_distance"] > 0.3


@pytest.mark.parametrize(("overrides", "key"), [
    (['ground.friction_set="box"'], "ground.friction_set"),
    (["ground.mu_lateral=-1"], "ground.mu_lateral"),
    (['gait.reference="serpenoid"', "transition.enabled=true", "gait.frequency=0.5"],
     "gait.reference"),
])
def test_a_planar_spike_or_transition_key_that_does_not_fit_is_named(overrides, key):
    with pytest.raises(ScenarioError, match=key.replace(".", r"\.")):
        load("example1", [*EXPLICIT, 'worm.body="planar"', "ground.mu_lateral=0.3",
                          *overrides])


CROSSING_SHORT = ["duration=24"]


def test_a_heading_turns_the_chain_and_the_line_refuses_it():
    """worm.heading_deg turns the starting chain about its head; the line body refuses the
    heading and the steering keys, naming them."""
    sc = load("planar_crossing", CROSSING_SHORT)
    from mjworm.core.bodies.planar import straight_positions

    x = straight_positions(sc)[0]
    assert np.allclose(np.degrees(np.arctan2(*(x[0] - x[-1])[::-1])), 45.0)
    assert np.allclose(np.linalg.norm(np.diff(x, axis=0), axis=1), sc.worm.rest_length)
    for key, value in (("worm.heading_deg", "10"), ("steering.enabled", "true"),
                       ("steering.gain", "1.0")):
        with pytest.raises(ScenarioError, match=key.replace(".", r"\.")):
            load("example1", [f"{key}={value}"])


@pytest.mark.parametrize("gain", [0.0, 0.5])
def test_the_heading_controller_holds_the_course_across_the_ramp(gain):
    """On planar_crossing (friction, 45 deg from the fall line, 30 deg steepening to 45 deg)
    the controller keeps the heading within 2 deg of its course after the first period; with
    gain 0 the weight's part across the body turns it further off, and the centre of mass
    drifts down the slope, across the course (to its left, > 0), either way."""
    sc = load("planar_crossing", [f"steering.gain={gain}"])  # 80 s
    result = simulate(sc, "ode", record=False)
    summary = result.summary
    assert result.error is None
    assert summary["course_deg"] == 45.0 and summary["heading_start_deg"] == pytest.approx(45)
    assert summary["course_drift"] > 0.0  # down the slope: the weight pulls it to its left
    if gain:
        assert summary["heading_error_max_deg"] < 2.0
    else:
        held = simulate(load("planar_crossing"), "ode", record=False).summary
        assert summary["heading_error_max_deg"] > 2.0 * held["heading_error_max_deg"]


def test_the_transition_across_the_ramp_keeps_up_with_the_best_fixed_gait():
    """planar_crossing's 45 deg slope held for 40 s: every gait at its f_max with the same
    heading control, against the slip-aware transition; the transition is at least 0.85 x
    the best fixed gait that holds, along the course, over the last 10 s, and ends in a gait
    that holds (the study at 80 s / 20 s: 1.00 x, docs/transition.md)."""
    from mjworm.studies import gaits as study

    sc = load("planar_crossing", ["duration=40"])
    result = study.study_slope(sc, 45.0, "ode", 10.0)
    best = study.best_row(result.rows)
    assert best is not None and best["a"] > 2  # a = 1, 2 slide back on 45 deg
    assert any(not row["holds"] for row in result.rows)
    assert result.transition["speed"] >= 0.85 * best["speed"]
    assert result.transition["holds"]
