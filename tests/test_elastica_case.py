"""The PyElastica comparison (mjworm.studies.elastica) without PyElastica: its cases are valid
scenarios with the case's coefficients, a missing PyElastica is named with its install line,
and docs/planar.md quotes the committed measurements (docs/elastica_comparison.json,
docs/bench_planar.json) as they are."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

from mjworm.sim.scenario import check
from mjworm.studies import elastica

DOCS = Path(__file__).resolve().parent.parent / "docs"


@pytest.mark.parametrize("case", elastica.CASES, ids=lambda c: c.name)
def test_each_case_is_a_valid_scenario_with_its_coefficients(case):
    scenario = elastica.mjworm_scenario(case)
    check(scenario)
    ground = scenario.ground
    assert (ground.mu_forward, ground.mu_backward, ground.mu_lateral) == pytest.approx(
        case.coefficients, rel=1e-12)
    assert scenario.gait.frequency == pytest.approx(1.0 / case.period, rel=1e-12)
    assert scenario.gait.torque_scale == case.torque_scale
    assert scenario.duration == pytest.approx(elastica.PERIODS * case.period,
                                              abs=scenario.integration.dt)
    if case.mu is None:  # the Froude number fixes mu from the period
        assert ground.mu_forward == pytest.approx(
            elastica.LENGTH / (case.period ** 2 * elastica.GRAVITY * elastica.FROUDE))


def test_a_missing_pyelastica_is_named_with_its_install_line(monkeypatch):
    monkeypatch.setitem(sys.modules, "elastica", None)
    with pytest.raises(ImportError, match=r"mjworm\[elastica\]"):
        elastica.run_pyelastica(elastica.CASES[0])


def test_the_planar_page_quotes_the_measurements():
    page = (DOCS / "planar.md").read_text(encoding="utf-8")
    comparison = json.loads((DOCS / "elastica_comparison.json").read_text(encoding="utf-8"))
    assert len(comparison["rows"]) == len(elastica.CASES)
    for row in comparison["rows"]:
        line = elastica.format_row(row, ("ode", "mujoco"))
        assert line in page, f"docs/planar.md lacks the row {line}"
        for backend in ("ode", "mujoco"):  # the targets the page claims
            assert abs(row[backend]["forward_ratio"] - 1) < 0.10
        assert abs(row["mujoco"]["forward_speed"] / row["ode"]["forward_speed"] - 1) < 0.02
    bench = json.loads((DOCS / "bench_planar.json").read_text(encoding="utf-8"))["planar"]
    for name, seconds in bench["seconds"].items():
        assert f"| {name} | {seconds:.3f} |" in page, name
    for name, ratio in bench["ratios"].items():
        assert f"| {name} | {ratio:.1f} |" in page, name
    assert bench["ratios"]["PyElastica over ODE"] >= 50
    assert bench["ratios"]["PyElastica over MuJoCo"] >= 5
