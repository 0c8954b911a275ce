"""Numbers the README and the docs quote, measured again: each must be the measurement rounded
to the digits quoted (:func:`tests.test_docs.agrees`). The runs use the command's default
engine; the other engine agrees to rounding (tests/test_examples.py)."""

from __future__ import annotations

import re

import pytest

from mjworm.sim import run as runner
from mjworm.sim.scenario import load
from mjworm.studies import gaits
from tests.test_docs import DOCS, README, agrees


def readme_row(label: str, page=README) -> str:
    """The mjworm cell of the reproduction table (the README's, or ``page``'s) in the row of
    ``label``."""
    for line in page.read_text(encoding="utf-8").splitlines():
        cells = [cell.strip() for cell in re.split(r"(?<!\\)\|", line.strip().strip("|"))]
        if cells and cells[0] == label:
            return cells[2]
    raise AssertionError(f"{page.name} has no table row {label!r}")


def _summary(name: str) -> dict:
    result = runner.simulate(load(name), "mujoco", record=False)
    assert result.error is None, result.error
    return result.summary


PAGES = pytest.mark.parametrize("page", [README, DOCS / "paper.md"], ids=lambda p: p.name)


@PAGES
def test_tables_quote_example1(page):
    cell = readme_row("Example 1", page)
    distance, spike, actuator = re.fullmatch(
        r"([\d.]+) m; k in .*; ([\d.]+) N; ([\d.]+) N", cell).groups()
    summary = _summary("example1")
    assert agrees(distance, summary["head_distance"]), (distance, summary["head_distance"])
    assert agrees(spike, summary["max_spike_force"]), (spike, summary["max_spike_force"])
    assert agrees(actuator, summary["max_abs_actuator_force"])


@PAGES
def test_tables_quote_example4(page):
    """The issue found 117.4 N quoted for 117.35 N."""
    actuator, spike = re.fullmatch(r"max \\\|u\\\| ([\d.]+) N; max F_Z ([\d.]+) N",
                                   readme_row("Example 4", page)).groups()
    summary = _summary("example4")
    assert agrees(actuator, summary["max_abs_actuator_force"])
    assert agrees(spike, summary["max_spike_force"]), (spike, summary["max_spike_force"])
    if page.name == "paper.md":  # the text quotes it too
        text = page.read_text(encoding="utf-8")
        quoted = re.search(r"largest spike force is \*\*([\d.]+) N\*\*, still above", text)
        assert quoted and agrees(quoted.group(1), summary["max_spike_force"])


@pytest.mark.slow
def test_friction_page_quotes_the_best_fixed_gaits():
    """docs/friction.md's best fixed gaits of `mjworm gaits example3_coulomb` (ODE, its
    default), about 7 s."""
    text = " ".join((DOCS / "friction.md").read_text(encoding="utf-8").split())
    quoted = re.findall(r"`a = (\d+)` at (\d+) degrees \(([\d.]+) m/s\)", text)
    assert len(quoted) == 2, quoted
    study = gaits.study(load("example3_coulomb"), "ode")
    best = {slope.slope_deg: slope.best for slope in study.slopes}
    for a, slope, speed in quoted:
        measured = best[float(slope)]
        assert measured["a"] == int(a)
        assert agrees(speed, measured["speed"]), (slope, speed, measured["speed"])
