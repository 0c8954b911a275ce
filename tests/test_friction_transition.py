"""The slip-aware transition on a Coulomb ground, against the best fixed gait (issue targets).

The reference is the study of :mod:`mjworm.studies.gaits`, on the same engine: every allowed
gait at its f_max on the same ground and constant slope, simulated. The transition starts as
Example 2 does (the slowest gait at its f_max) and must reach, over the last 20 s of 80 s, at
least 0.85 x the best fixed gait's speed, in a gait that holds.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from mjworm import cli
from mjworm.cli.run import format_summary
from mjworm.sim import run as runner
from mjworm.sim import scenario
from mjworm.studies import gaits
from mjworm.suite import worm

#: Of the best fixed gait's speed, the least the transition must reach (the issue's target).
TARGET = 0.85


def friction_example2(n: int, slope_deg: float, mu_forward: float, mu_backward: float,
                      duration: float = 80.0):
    """Example 2 (all gaits, from a = N - 1 at f_max) on a constant slope of a Coulomb ground."""
    allowed = list(range(1, n))
    return scenario.load("example2", [
        f"duration={duration}", 'ground.model="coulomb"', f"ground.mu_forward={mu_forward}",
        f"ground.mu_backward={mu_backward}", f"ramp.slope_deg={slope_deg}", f"worm.n={n}",
        f"gait.a={n - 1}", f"gait.start={allowed}", f"transition.gaits={allowed}"])


CASES = [(10, 30.0, 0.1, 1.5), (10, 20.0, 0.2, 1.0), (10, 60.0, 0.1, 3.0),
         (7, 30.0, 0.1, 2.0), (7, 10.0, 0.1, 1.0), (4, 45.0, 0.1, 3.0)]


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["ode", "mujoco"])
@pytest.mark.parametrize("n, slope_deg, mu_forward, mu_backward", CASES)
def test_the_transition_climbs_near_the_best_fixed_gait(backend: str, n: int, slope_deg: float,
                                                         mu_forward: float,
                                                         mu_backward: float) -> None:
    sc = friction_example2(n, slope_deg, mu_forward, mu_backward)
    study = gaits.study(sc, backend).slopes[0]
    best = study.best
    assert best is not None, "a case where some gait climbs"
    run = study.transition
    assert run["speed"] >= TARGET * best["speed"], (run, best)
    assert run["holds"]
    held = {row["a"] for row in study.rows if row["holds"]}
    assert run["a"] in held
    assert run["no_gait_holds_since"] is None
    # the paper's transition alone (eq. 10-15, no slip rules) misses the target here
    paper = dataclasses.replace(sc, transition=dataclasses.replace(sc.transition,
                                                                   slip_rules=False))
    assert gaits.study(paper, backend).slopes[0].transition["speed"] < TARGET * best["speed"]


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["ode", "mujoco"])
def test_example3_coulomb_crosses_the_steep_section(backend: str) -> None:
    sc = scenario.load("example3_coulomb")
    result = runner.simulate(sc, backend)
    changes = result.summary["slope_changes"]
    assert [c["slope_deg"] for c in changes] == [60.0, 30.0]  # reached 25 m, then 50 m
    assert changes[1]["t"] < sc.duration
    t = np.asarray(result.trajectory["t"])
    x = np.asarray(result.trajectory["x"])
    after = x[t >= 10.0]
    slip = float(np.max(np.maximum.accumulate(after, axis=0) - after))
    assert slip <= 2.0, f"backward slip after 10 s: {slip:.3f} m"
    # on 60 degrees it climbs in a gait that holds there (a >= 6, the holding condition)
    a_on_60 = [c["a"] for c in result.summary["gait_changes"]
               if changes[0]["t"] < c["t"] < changes[1]["t"]]
    assert a_on_60 and min(a_on_60) >= 6
    assert result.summary["no_gait_holds"] is None


@pytest.mark.parametrize("n, slope_deg, mu_backward", [(10, 30.0, 0.5), (10, 60.0, 2.0),
                                                        (4, 45.0, 1.0)])
def test_where_no_gait_holds_it_settles_and_says_so(n: int, slope_deg: float,
                                                     mu_backward: float, tmp_path,
                                                     capsys) -> None:
    sc = friction_example2(n, slope_deg, 0.1, mu_backward, duration=40.0)
    result = runner.simulate(sc, "ode", record=False)
    no_hold = result.summary["no_gait_holds"]
    assert no_hold is not None and no_hold["slope_deg"] == slope_deg
    later = [c for c in result.summary["gait_changes"] if c["t"] > no_hold["t"]]
    assert len(later) <= 1  # it settles: at most the one shift into the settled gait
    assert no_hold["a"] == result.summary["gait_changes"][-1]["a"]
    assert "no gait holds" in format_summary(result.summary)
    overrides = [part for o in [f"duration={40.0}", 'ground.model="coulomb"',
                                f"ground.mu_backward={mu_backward}",
                                f"ramp.slope_deg={slope_deg}", f"worm.n={n}",
                                f"gait.a={n - 1}", f"gait.start={list(range(1, n))}",
                                f"transition.gaits={list(range(1, n))}"]
                 for part in ("--set", o)]
    code = cli.main(["run", "example2", "--backend", "ode", "--out", str(tmp_path / "run"),
                     *overrides])
    assert code == 0
    assert f"no gait holds          from t = {no_hold['t']:.1f} s" in capsys.readouterr().out


def test_on_spikes_the_slip_settings_change_nothing() -> None:
    base = ["duration=20"]
    odd = [*base, "transition.hold_margin=3", "transition.speed_margin=0.5",
           "transition.settle_periods=4"]
    for backend in ("ode", "mujoco"):
        a = runner.simulate(scenario.load("example2", base), backend)
        b = runner.simulate(scenario.load("example2", odd), backend)
        assert a.summary["gait_changes"] == b.summary["gait_changes"]
        for key in a.trajectory:
            np.testing.assert_array_equal(a.trajectory[key], b.trajectory[key])


@pytest.mark.slow
@pytest.mark.parametrize("egocentric", [False, True], ids=["v0", "v1"])
def test_the_gait_tasks_transition_policy_is_slip_aware(egocentric: bool) -> None:
    from mjworm import suite

    overrides = ["duration=50", 'ground.model="coulomb"', "ground.mu_forward=0.1",
                 "ground.mu_backward=1.5"]
    env = suite.load("worm", "gait", task_kwargs={"scenario": "example2",
                                                  "overrides": overrides,
                                                  "physical_actions": True,
                                                  "exact_start": True,
                                                  "egocentric": egocentric})
    policy = suite.TransitionPolicy(worm.task_scenario("example2", overrides=overrides))
    step = env.reset()
    while not step.last():
        step = env.step(policy(step))
    # the paper's rules alone end in a = 1 and slide back; with slip, a gait that holds
    assert policy.transition.slip is not None
    assert policy.transition.slip.no_hold_since is None  # it measured progress
    assert policy.transition.gait.a in (6, 7, 8)  # the fastest holding gaits (mjworm gaits)
    assert env.physics.head_position() > 2.0


def test_the_gaits_command_writes_the_study(tmp_path, capsys) -> None:
    import csv

    out = tmp_path / "study"
    args = ["gaits", "example2_coulomb", "--set", "duration=20", "--window", "10",
            "--out", str(out)]
    assert cli.main(args) == 0
    printed = capsys.readouterr().out
    rows = list(csv.DictReader((out / "gaits.csv").open()))
    fixed = [r for r in rows if r["run"] == "fixed"]
    assert [int(r["a"]) for r in fixed] == list(range(1, 10))
    assert [r["run"] for r in rows].count("transition") == 1
    holding = [r for r in fixed if r["holds"] == "True"]
    best = max(holding, key=lambda r: float(r["speed"]))
    assert [r["a"] for r in fixed if r["best"] == "True"] == [best["a"]]
    for r in fixed:  # holds: no net backward motion over the last period
        assert (r["holds"] == "True") == (float(r["last_period_advance"]) >= 0)
    summary = json.loads((out / "gaits.json").read_text())
    assert summary["slopes"]["slope_30"]["best_a"] == int(best["a"])
    assert f"best fixed gait at 30 deg: a = {best['a']}" in printed
    assert cli.main(args) == 2  # an existing study is kept without --force
    assert "--force" in capsys.readouterr().err
    assert cli.main([*args[:-2], "--window", "30", "--out", str(tmp_path / "x")]) == 2
    assert "--window" in capsys.readouterr().err


def test_a_sweep_runs_the_study_at_each_point(tmp_path) -> None:
    from mjworm.studies import sweep

    result = sweep.run_sweep("example2_coulomb", ["ground.mu_backward=1,3"], tmp_path,
                             base_overrides=["duration=20"], backend="ode", workers=1,
                             study="gaits")
    assert [row["ground.mu_backward"] for row in result.rows] == [1, 3]
    for row in result.rows:
        speeds = {a: row[f"speed_a{a}"] for a in range(1, 10)}
        holding = json.loads(row["holding_gaits"])
        assert row["best_a"] == max(holding, key=lambda a: speeds[a])
        assert row["transition_relative_speed"] == pytest.approx(
            row["transition_speed"] / row["best_speed"])
