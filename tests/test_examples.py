"""Acceptance of the paper's Examples 2-5 (section 5) as shipped in tasks/example2..5.toml.

Each example runs once per backend (session fixture), at the files' own dt. The expected
numbers are the paper's (with the tolerance stated at each test) or model invariants:
period boundaries are where every reference link is l0 again, and eq. 15 keeps the mean
reference velocity (N - a) eps l0 f.
"""

from __future__ import annotations

import numpy as np
import pytest

from mjworm.sim import results
from mjworm.sim import run as runner
from mjworm.sim.scenario import load

pytestmark = pytest.mark.slow  # every example on both backends
EXAMPLES = ("example2", "example3", "example4", "example5")


@pytest.fixture(scope="session")
def example_run():
    """``example_run(name, backend="ode")``: the example's RunResult, simulated once."""
    cache: dict[tuple[str, str], results.RunResult] = {}

    def get(name: str, backend: str = "ode") -> results.RunResult:
        key = (name, backend)
        if key not in cache:
            if backend == "mujoco":
                pytest.importorskip("mjworm.engines.mujoco.physics")
            result = runner.simulate(load(name), backend, record=backend == "ode")
            assert result.error is None, result.error
            assert result.summary["t_end"] == pytest.approx(result.scenario.duration)
            cache[key] = result
        return cache[key]

    return get


def shifts(result: results.RunResult) -> list[dict]:
    """The gait changes after the start: [{t, a, f}, ...]."""
    return result.summary["gait_changes"][1:]


def a_at(result: results.RunResult, t: float) -> int:
    """The gait in force at time t, from the gait changes."""
    a = result.summary["gait_changes"][0]["a"]
    for change in shifts(result):
        if change["t"] <= t:
            a = change["a"]
    return a


# ---- Example 2: constant 30 degrees, from a = 9 -------------------------------------------

def test_example2_climbs_one_gait_at_a_time_from_9_to_1(example_run):
    result = example_run("example2")
    sequence = [c["a"] for c in result.summary["gait_changes"]]
    assert sequence == list(range(9, 0, -1))
    reached = shifts(result)[-1]["t"]
    print(f"example2: a = 1 reached at {reached:.2f} s")
    assert 34.0 <= reached <= 42.0  # paper: "40 s to change from a = 9 to a = 1"


def test_example2_shifts_fall_on_period_boundaries(example_run):
    """At a period boundary every reference link is l0; within a period some link is off by
    up to eps l0, even at interval boundaries. The recorded gait changes there too."""
    result = example_run("example2")
    trajectory = result.trajectory
    t = trajectory["t"]
    l0 = result.scenario.worm.rest_length
    eps = result.scenario.gait.epsilon
    for change in shifts(result):
        k = int(np.argmin(np.abs(t - change["t"])))
        deviation = np.max(np.abs(trajectory["link_length_ref"][k] - l0))
        assert deviation < 1e-3 * eps * l0, (change, deviation)
        before = t < change["t"] - 1e-9
        after = t > change["t"] + result.scenario.integration.dt
        assert trajectory["gait_a"][before][-1] != change["a"]
        assert trajectory["gait_a"][after][0] == change["a"]


def test_example2_mean_reference_velocity_is_continuous_across_shifts(example_run):
    result = example_run("example2")
    trajectory = result.trajectory
    t, a, f = trajectory["t"], trajectory["gait_a"], trajectory["frequency"]
    sc = result.scenario
    velocity = (sc.worm.n - a) * sc.gait.epsilon * sc.worm.rest_length * f  # eq. 13
    jumps = []
    for change in shifts(result):
        before = velocity[t < change["t"] - 1e-9][-1]
        after = velocity[t > change["t"] + sc.integration.dt][0]
        jumps.append(abs(after - before) / before)
    print(f"example2: largest relative jump of the mean reference velocity {max(jumps):.2e}")
    assert max(jumps) < 0.02


# ---- Example 3: 30 -> 60 -> 30 degrees ----------------------------------------------------

def test_example3_slope_changes_by_mean_distance(example_run):
    result = example_run("example3")
    changes = result.summary["slope_changes"]
    assert [c["slope_deg"] for c in changes] == [60.0, 30.0]
    for change, distance in zip(changes, (25.0, 50.0), strict=True):
        assert distance <= change["mean_distance"] < distance + 1e-3
    assert result.summary["mean_distance"] > 50.0


def test_example3_shifts_down_on_60_degrees_and_up_after_the_return(example_run):
    result = example_run("example3")
    up_slope, back = (c["t"] for c in result.summary["slope_changes"])
    on_steep = [c for c in shifts(result) if up_slope <= c["t"] < back]
    after = [c for c in shifts(result) if c["t"] >= back]
    print("example3 shifts: " + ", ".join(f"{c['t']:.1f} s a={c['a']}"
                                          for c in shifts(result)))
    assert a_at(result, up_slope) == 3  # paper: "from a = 3 to a = 9"
    assert on_steep and on_steep[0]["a"] > a_at(result, up_slope)  # downshift first
    assert after and after[0]["a"] < a_at(result, back)  # upshift first
    assert a_at(result, result.scenario.duration) < a_at(result, back)


def test_example3_takes_about_53_s_from_a3_to_a9(example_run):
    result = example_run("example3")
    up_slope = result.summary["slope_changes"][0]["t"]
    later = [c for c in shifts(result) if c["t"] >= up_slope]
    left_a3 = later[0]["t"]
    reached_a9 = next(c["t"] for c in later if c["a"] == 9)
    print(f"example3: a=3 left at {left_a3:.2f} s, a=9 reached at {reached_a9:.2f} s: "
          f"{reached_a9 - left_a3:.2f} s ({reached_a9 - up_slope:.2f} s after the change)")
    assert reached_a9 - left_a3 == pytest.approx(53.0, rel=0.15)  # paper: 53 s


# ---- Example 4: actuators saturated at 0.99 u_max -----------------------------------------

def test_example4_actuator_force_stays_below_the_limit(example_run):
    result = example_run("example4")
    limit = 0.99 * 90.0
    measured = result.summary["max_abs_actuator_force"]  # over every integration step
    print(f"example4: max |u| {measured:.3f} N, max spike force "
          f"{result.summary['max_spike_force']:.2f} N")
    assert measured <= limit + 1e-9
    assert np.max(np.abs(result.trajectory["actuator_force"])) <= limit + 1e-9
    assert measured > 0.95 * limit  # the limit is reached, so it is what holds u
    # Paper, Fig. 11c: the spike forces still exceed F_Z,max = 100 N.
    assert result.summary["max_spike_force"] > 100.0


# ---- Example 5: only a in {2, 5, 8} -------------------------------------------------------

def test_example5_uses_only_three_gaits_and_shifts_less_than_example3(example_run):
    five, three = example_run("example5"), example_run("example3")
    used = {c["a"] for c in five.summary["gait_changes"]}
    assert used <= {2, 5, 8}
    assert set(np.unique(five.trajectory["gait_a"])) <= {2, 5, 8}
    assert len(five.summary["slope_changes"]) == 2
    print(f"example5: {len(shifts(five))} shifts, example3: {len(shifts(three))} shifts")
    assert len(shifts(five)) < len(shifts(three))
    assert used == {2, 5, 8}  # it does react to the slope


# ---- Both backends ------------------------------------------------------------------------

@pytest.mark.parametrize("name", EXAMPLES)
def test_backends_give_the_same_gait_timeline(example_run, name):
    ode, mujoco = example_run(name, "ode"), example_run(name, "mujoco")
    ode_changes, mujoco_changes = shifts(ode), shifts(mujoco)
    assert [c["a"] for c in mujoco_changes] == [c["a"] for c in ode_changes]
    worst = 0.0
    for a, b in zip(ode_changes, mujoco_changes, strict=True):
        period = 1.0 / a["f"]
        worst = max(worst, abs(a["t"] - b["t"]) / period)
        assert abs(a["t"] - b["t"]) < period, (a, b)
    print(f"{name}: {len(ode_changes)} shifts, largest time difference {worst:.3g} periods")
