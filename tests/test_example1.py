"""The paper's Example 1 on the analytic backend, through the command line, and the 3-mass demo.

Paper (section 5, Example 1): x_0 travels 18 m in 40 s; k is stationary after about 7 s and
oscillates around 700 N/m; max spike force 98.3 N; max actuator force 90.3 N.
"""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from mjworm import cli
from mjworm.sim import run as runner
from mjworm.sim import scenario


@pytest.fixture(scope="module")
def example1_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("example1")
    assert cli.main(["run", "example1", "--backend", "ode", "--out", str(out), "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    with np.load(out / "trajectory.npz") as data:
        trajectory = {k: data[k] for k in data.files}
    return summary, trajectory


def test_example1_head_distance(example1_run) -> None:
    summary, _ = example1_run
    assert summary["head_distance"] == pytest.approx(18.0, abs=0.4)


def test_example1_max_spike_force(example1_run) -> None:
    summary, _ = example1_run
    assert summary["max_spike_force"] == pytest.approx(98.3, abs=1.0)


def test_example1_max_actuator_force(example1_run) -> None:
    summary, _ = example1_run
    assert summary["max_abs_actuator_force"] == pytest.approx(90.3, abs=1.5)


def test_example1_gain_is_stationary_from_10s(example1_run) -> None:
    _, trajectory = example1_run
    gain = trajectory["gain"][trajectory["t"] >= 10.0]
    assert gain.min() > 550.0 and gain.max() < 850.0


def test_example1_trajectory_file_has_the_schema(example1_run) -> None:
    summary, trajectory = example1_run
    n, samples = 10, len(trajectory["t"])
    assert samples == 4001
    shapes = {"x": (samples, n), "v": (samples, n), "link_length": (samples, n - 1),
              "link_length_ref": (samples, n - 1), "error_norm": (samples,),
              "gain": (samples,), "actuator_force": (samples, n - 1),
              "spike_force": (samples, n), "gait_a": (samples,), "frequency": (samples,),
              "slope_deg": (samples,)}
    for key, shape in shapes.items():
        assert trajectory[key].shape == shape, key
    assert np.all(trajectory["v"] >= 0.0)
    assert np.all(trajectory["spike_force"] >= -1e-9)
    # The summary's maxima cover every step, so they bound the recorded samples.
    assert summary["max_spike_force"] >= trajectory["spike_force"].max()
    assert summary["max_abs_actuator_force"] >= np.abs(trajectory["actuator_force"]).max()
    assert summary["head_distance"] == pytest.approx(
        trajectory["x"][-1, 0] - trajectory["x"][0, 0])
    assert summary["scenario"]["gait"]["start"] == [1]
    assert summary["gait_changes"] == [{"t": 0.0, "a": 1, "f": pytest.approx(0.147, abs=5e-4)}]


def test_example1_is_converged_at_the_default_step(example1_run) -> None:
    """Halving dt changes the Example 1 numbers by less than 0.5 %."""
    summary, _ = example1_run
    sc = scenario.load("example1")
    half = replace(sc, integration=replace(sc.integration, dt=sc.integration.dt / 2))
    fine = runner.simulate(half, "ode", record=False).summary
    for key in ("head_distance", "max_spike_force", "max_abs_actuator_force", "gain_final",
                "gain_max"):
        assert fine[key] == pytest.approx(summary[key], rel=5e-3), key


def test_demo3_moves_forward_with_nonnegative_velocities() -> None:
    sc = scenario.load("demo3", ["duration=20.0"])
    result = runner.simulate(sc, "ode")
    assert result.error is None
    v = result.trajectory["v"]
    assert np.all(v >= 0.0)
    assert result.summary["head_distance"] > 1.0
    x = result.trajectory["x"]
    assert np.all(np.diff(x, axis=0) >= 0.0)
    # Eq. 6 for N = 3: l_ref,1 = l0 + l0/4 sin(w t), l_ref,2 = l0 + l0/4 sin(w t + pi/2).
    t = result.trajectory["t"]
    omega = 2 * np.pi * 0.2
    expected = np.stack([1 + 0.25 * np.sin(omega * t), 1 + 0.25 * np.cos(omega * t)], axis=1)
    assert np.allclose(result.trajectory["link_length_ref"], expected)
