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
