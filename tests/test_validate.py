"""Cross-validation of the MuJoCo backend against the ODE backend (mjworm validate)."""

from __future__ import annotations

import argparse
import dataclasses
import math
from pathlib import Path

import pytest

from mjworm import cli
from mjworm.core.params import (
    ControllerParams,
    GaitParams,
    IntegrationParams,
    RampParams,
    Scenario,
    SlopeChange,
    SpikeParams,
    TransitionParams,
    WormParams,
)
from mjworm.studies import validate

EXAMPLE_1 = Scenario(name="example1")  # Table 4 defaults: N=10, A0={1}, r, f_max, 30 deg, 40 s
#: The ratchet is MuJoCo's own constraint, outside the implicit step: it steps explicitly.
EXPLICIT = IntegrationParams(scheme="explicit", dt=2e-4)

CONFIGURATIONS = {
    # N = 7, two resting points, smaller stroke, a slope change from 20 to 45 deg mid-run
    "n7_slope_change": Scenario(
        name="n7_slope_change", duration=6.0, worm=WormParams(n=7),
        gait=GaitParams(a=2, start=(0, 1), direction="r", epsilon=0.3),
        ramp=RampParams(slope_deg=20.0, changes=(SlopeChange(at_mean_distance=0.5,
                                                             slope_deg=45.0),))),
    # N = 4, leftward wave, larger stroke, steep ramp, ratchet spikes
    "n4_steep_ratchet": Scenario(
        name="n4_steep_ratchet", duration=5.0, worm=WormParams(n=4),
        gait=GaitParams(a=1, start=(1,), direction="l", epsilon=0.5),
        ramp=RampParams(slope_deg=45.0), spikes=SpikeParams(mode="ratchet"),
        integration=EXPLICIT),
    # N = 10, a = 3 with frequency control and shifting, coarser step
    "n10_transition": Scenario(
        name="n10_transition", duration=8.0,
        gait=GaitParams(a=3, start=(0, 1, 2), direction="r"),
        transition=TransitionParams(enabled=True),
        integration=IntegrationParams(dt=4e-4, record_dt=0.02)),
    # N = 3, the paper's sinusoidal reference (eq. 6) on a gentle slope. Its error jumps at
    # t = 0, a step load the ratchet answers one step late (spike peak about 20 % high), so
    # this one runs with exact spikes.
    "n3_sinusoid": Scenario(
        name="n3_sinusoid", duration=6.0, worm=WormParams(n=3),
        gait=GaitParams(reference="sinusoid", frequency=0.5, epsilon=0.25),
        ramp=RampParams(slope_deg=10.0), controller=ControllerParams(k0=20.0)),
}


@pytest.mark.parametrize("name", list(CONFIGURATIONS))
def test_validate_passes(name: str) -> None:
    report = validate.compare(CONFIGURATIONS[name])
    assert report.ok, validate.format_report(report)
    ode = report.summaries["ode"]
    assert ode["head_distance"] > 0.05  # the worm crawled: the comparison means something
    if name == "n7_slope_change":
        assert [c["slope_deg"] for c in report.summaries["mujoco"]["slope_changes"]] == [45.0]
        # the same step; the mean distance there agrees to rounding (the implicit step reaches
        # MuJoCo through a correction force, not operation for operation)
        for mujoco_change, ode_change in zip(report.summaries["mujoco"]["slope_changes"],
                                             ode["slope_changes"], strict=True):
            assert mujoco_change["t"] == ode_change["t"]
            assert mujoco_change["mean_distance"] == pytest.approx(ode_change["mean_distance"],
                                                                   abs=1e-12)
    if name == "n10_transition":
        assert report.summaries["mujoco"]["gait_changes"] == ode["gait_changes"]


def test_example_1_exact() -> None:
    """Example 1 on MuJoCo with exact spikes: within 0.5 % of the ODE, |dx| < 1 cm."""
    report = validate.compare(EXAMPLE_1)
    assert report.mode == "exact"
    assert report.ok, validate.format_report(report)
    assert report.row("max_abs_dx").mujoco < 0.01
    for quantity in ("head_distance", "max_spike_force", "max_abs_actuator_force"):
        row = report.row(quantity)
        assert row.deviation <= 0.005 * abs(row.ode), quantity
    mj = report.summaries["mujoco"]
    # the paper's numbers (section 5): 18 m, 98.3 N, 90.3 N
    assert mj["head_distance"] == pytest.approx(18.0, abs=0.1)
    assert mj["max_spike_force"] == pytest.approx(98.3, abs=0.1)
    assert mj["max_abs_actuator_force"] == pytest.approx(90.3, abs=0.1)


def test_example_1_ratchet_first_10_s() -> None:
    sc = dataclasses.replace(EXAMPLE_1, duration=10.0, spikes=SpikeParams(mode="ratchet"),
                             integration=EXPLICIT)
    report = validate.compare(sc)
    assert report.mode == "ratchet"
    assert report.ok, validate.format_report(report)
    for quantity in ("head_distance", "max_spike_force", "max_abs_actuator_force"):
        row = report.row(quantity)
        assert row.deviation <= 0.02 * abs(row.ode), quantity


def test_tolerances_per_mode() -> None:
    exact, ratchet = validate.TOLERANCES["exact"], validate.TOLERANCES["ratchet"]
    assert exact["head_distance"].relative == 0.005
    assert exact["max_abs_dx"].absolute == 0.01
    assert ratchet["max_spike_force"].relative == 0.02
    assert set(exact) == set(ratchet) == set(validate.QUANTITIES)


SHORT = Scenario(name="short", duration=1.0, worm=WormParams(n=4),
                 spikes=SpikeParams(mode="ratchet"), integration=EXPLICIT)


def test_report_fails_beyond_tolerance() -> None:
    """With zero tolerance the ratchet's tiny but real deviations fail the report."""
    zero = {q: validate.Tolerance() for q in validate.QUANTITIES}
    report = validate.compare(SHORT, tolerances=zero)
    assert not report.ok
    assert report.row("max_abs_dx").mujoco > 0.0
    text = validate.format_report(report)
    assert "FAIL" in text and " NO" in text


def test_diverged_run_fails_the_report() -> None:
    sc = Scenario(name="coarse", duration=20.0, worm=WormParams(n=4),
                  integration=IntegrationParams(dt=0.05, record_dt=0.05, scheme="explicit"))
    report = validate.compare(sc)
    assert not report.ok
    assert report.errors
    assert "FAIL" in validate.format_report(report)


def _parse(argv: list[str]) -> argparse.Namespace:
    return cli.build_parser().parse_args(["validate", *argv])


def test_cli_arguments_and_exit_codes(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    path = tmp_path / "tiny.toml"
    path.write_text('name = "tiny"\nduration = 1.0\n[worm]\nn = 4\n', encoding="utf-8")
    argv = [str(path), "--set", "ramp.slope_deg=40", "--set", "spikes.mode=ratchet",
            "--set", "integration.scheme=explicit", "--set", "integration.dt=2e-4"]
    args = _parse(argv)
    assert args.scenario == str(path)
    assert args.overrides == ["ramp.slope_deg=40", "spikes.mode=ratchet",
                              "integration.scheme=explicit", "integration.dt=2e-4"]
    assert cli.main(["validate", *argv]) == 0
    out = capsys.readouterr().out
    assert "spikes = ratchet" in out and "slope 40 deg" in out and "PASS" in out
    for quantity in validate.QUANTITIES:
        assert quantity in out
    assert "2 %" in out and "0.05 m" in out  # the tolerances are printed
    assert cli.main(["validate", str(path), "--set", "worm.n=1"]) == 2
    assert "worm.n" in capsys.readouterr().err


def test_a_planar_scenario_is_validated_on_its_own_quantities():
    """A planar body compares its speeds, distances and torques (not the line's spike forces),
    and passes on the snake."""
    from mjworm.sim.scenario import load
    from mjworm.studies.validate import PLANAR_QUANTITIES, compare, format_report

    report = compare(load("elastica_snake", ["duration=12.0"]))
    assert report.mode == "planar"
    assert [r.quantity for r in report.rows] == list(PLANAR_QUANTITIES)
    assert report.ok, format_report(report)
    assert report.row("forward_speed").ode > 0.01
    assert "body = planar" in format_report(report)


def test_a_quantity_no_run_defines_is_reported_undefined_not_failed(capsys) -> None:
    """Issue 33: ``validate planar_worm --set duration=2`` failed on ``forward_speed`` NaN
    against NaN (the run is shorter than one gait period), every other row agreeing."""
    from mjworm.sim.scenario import load

    sc = load("planar_worm", ["duration=2"])
    report = validate.compare(sc)
    speed = report.row("forward_speed")
    assert math.isnan(speed.ode) and math.isnan(speed.mujoco)  # what the runs define
    assert not speed.defined and speed.ok
    assert all(r.ok for r in report.rows if r.defined) and report.ok
    text = validate.format_report(report)
    assert "forward_speed is not defined" in text and text.endswith("PASS")
    assert cli.main(["validate", "planar_worm", "--set", "duration=2"]) == 0
    assert "n/a" in capsys.readouterr().out


@pytest.mark.parametrize(("ode", "mujoco"), [(math.nan, 1.0), (1.0, math.nan),
                                             (math.inf, math.inf), (math.nan, math.inf)])
def test_a_quantity_one_backend_misses_is_a_disagreement(ode, mujoco) -> None:
    row = validate._row("forward_speed", ode, mujoco, validate.Tolerance(relative=1.0))
    assert row.defined and not row.ok


def test_a_quantity_both_miss_is_undefined() -> None:
    row = validate._row("forward_speed", math.nan, math.nan, validate.Tolerance())
    assert not row.defined and row.ok
