"""Cross-validation: one scenario on the analytic ODE backend and on MuJoCo, compared.

:func:`compare` runs both backends through :func:`mjworm.sim.run.simulate` and measures the
deviations of the head distance, of the largest ``|x_i^mujoco(t) - x_i^ode(t)|`` over every
recorded sample and point, of the largest spike force, of the largest ``|u|``, and of the gain
(final and largest). Tolerances depend on the spike mode (:data:`TOLERANCES`): the exact mode
is the ODE's own scheme and must agree closely; the ratchet (MuJoCo joint limits) is a stiff
but soft constraint and gets looser bounds. ``mjworm validate SCENARIO [--set KEY=VALUE ...]``
prints the table and exits with 1 when any deviation exceeds its tolerance.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from mjworm.core.loop import body_named
from mjworm.core.params import Scenario
from mjworm.sim import run as runner


@dataclass(frozen=True, kw_only=True)
class Tolerance:
    """Allowed deviation: ``|mujoco - ode| <= relative * |ode| + absolute``."""

    relative: float = 0.0  # fraction of the ODE value
    absolute: float = 0.0  # in the quantity's unit


#: Quantities compared, with their units, in table order.
QUANTITIES: dict[str, str] = {
    "head_distance": "m",
    "max_abs_dx": "m",
    "max_spike_force": "N",
    "max_abs_actuator_force": "N",
    "gain_final": "N/m",
    "gain_max": "N/m",
}

#: Quantities compared for a planar body (worm.body = "planar"), with their units.
PLANAR_QUANTITIES: dict[str, str] = {
    "forward_speed": "m/s",
    "mean_distance": "m",
    "max_abs_dx": "m",
    "max_abs_bending_torque": "N m",
    "gain_final": "N/m",
    "gain_max": "N/m",
}
UNITS = {**QUANTITIES, **PLANAR_QUANTITIES}

_FLOOR = 1e-9  # absolute slack for quantities that are zero on both backends


def _tolerances(relative: float, dx: float) -> dict[str, Tolerance]:
    table = {q: Tolerance(relative=relative, absolute=_FLOOR) for q in QUANTITIES}
    table["max_abs_dx"] = Tolerance(absolute=dx)
    return table


def _contact_tolerances() -> dict[str, Tolerance]:
    table = _tolerances(0.02, 0.02)
    # MuJoCo's sliding contacts hop (docs/friction.md): the peak ground force is an impact,
    # and the controller's peak |u| answers the jolt (u has the velocity term k kappa e')
    table["max_spike_force"] = Tolerance(absolute=math.inf)
    table["max_abs_actuator_force"] = Tolerance(absolute=math.inf)
    return table


#: Tolerances per spike mode: 0.5 % and 1 cm for "exact", 2 % and 5 cm for "ratchet"; for
#: MuJoCo's own contact friction ("contact") 2 % and 2 cm, and the peak forces not compared;
#: for a planar body 2 % and 2 cm (its engines agree to first order in dt, docs/planar.md).
TOLERANCES: dict[str, dict[str, Tolerance]] = {
    "exact": _tolerances(0.005, 0.01),
    "ratchet": _tolerances(0.02, 0.05),
    "contact": _contact_tolerances(),
    "planar": {q: Tolerance(relative=0.02, absolute=_FLOOR) if q != "max_abs_dx"
               else Tolerance(absolute=0.02) for q in PLANAR_QUANTITIES},
}


def scenario_mode(scenario: Scenario) -> str:
    """The key of :data:`TOLERANCES` for a scenario: its body's
    (:meth:`mjworm.core.loop.Body.validation_mode`: "planar", "contact", or the spike mode)."""
    return body_named(scenario.worm.body).validation_mode(scenario)


def _spikes_words(sc: Scenario) -> str:
    ground = sc.ground
    return f"spikes = {scenario_mode(sc)}" + (
        f", ground = {ground.model} (mu {ground.mu_forward:g} / {ground.mu_backward:g})"
        if ground.model != "spikes" else "")


#: What the runs of each mode were compared on, for the report's first line.
SETTING_WORDS: dict[str, Callable[[Scenario], str]] = {
    "exact": _spikes_words, "ratchet": _spikes_words, "contact": _spikes_words,
    "planar": lambda sc: f"body = planar ({sc.ground.friction_set} friction)",
}


@dataclass(frozen=True, kw_only=True)
class Row:
    """One compared quantity."""

    quantity: str
    unit: str
    ode: float  # value on the ODE backend (0 for max_abs_dx)
    mujoco: float  # value on MuJoCo (the largest deviation itself for max_abs_dx)
    deviation: float  # |mujoco - ode|
    tolerance: Tolerance
    ok: bool
    defined: bool = True  # False: NaN on both backends, not compared (see _row)

    @property
    def allowed(self) -> float:
        """The largest deviation allowed for this row."""
        return self.tolerance.relative * abs(self.ode) + self.tolerance.absolute


@dataclass(frozen=True, kw_only=True)
class Report:
    """The comparison of one scenario on both backends."""

    scenario: Scenario
    mode: str
    rows: tuple[Row, ...]
    errors: tuple[str, ...]  # divergence or incomplete runs, each failing the report
    summaries: dict[str, dict]  # backend -> summary.json fields

    @property
    def ok(self) -> bool:
        """True when every row is within tolerance and both runs completed."""
        return not self.errors and all(r.ok for r in self.rows)

    def row(self, quantity: str) -> Row:
        """The row of ``quantity``."""
        return next(r for r in self.rows if r.quantity == quantity)


def _row(quantity: str, ode: float, mujoco: float, tolerance: Tolerance) -> Row:
    """A compared quantity. NaN on both backends is a quantity the run does not define (a
    run shorter than the one gait period of ``forward_speed``): reported as undefined and
    not compared, rather than as a disagreement (a run that failed is one of the report's
    errors). NaN on one backend only is a disagreement."""
    deviation = abs(mujoco - ode)
    allowed = tolerance.relative * abs(ode) + tolerance.absolute
    defined = not (math.isnan(ode) and math.isnan(mujoco))
    ok = not defined or (math.isfinite(deviation) and deviation <= allowed)
    return Row(quantity=quantity, unit=UNITS[quantity], ode=ode, mujoco=mujoco,
               deviation=deviation, tolerance=tolerance, ok=ok, defined=defined)


def max_trajectory_deviation(x_ode: np.ndarray, x_mujoco: np.ndarray) -> float:
    """m, the largest ``|x_i(t)|`` difference over the common samples (T, N), or of any
    coordinate of a planar body's (T, N, 2)."""
    samples = min(len(x_ode), len(x_mujoco))
    if samples == 0:
        return math.nan
    return float(np.max(np.abs(x_mujoco[:samples] - x_ode[:samples])))


def compare(scenario: Scenario,
            tolerances: dict[str, Tolerance] | None = None) -> Report:
    """Run ``scenario`` on both backends and compare; tolerances default by spike mode."""
    mode = scenario_mode(scenario)
    tolerances = tolerances or TOLERANCES[mode]
    results = {backend: runner.simulate(scenario, backend) for backend in ("ode", "mujoco")}
    errors = []
    for backend, result in results.items():
        if result.error:
            errors.append(f"{backend}: {result.error}")
        if result.interrupted:
            errors.append(f"{backend}: interrupted")
    ode, mj = results["ode"], results["mujoco"]
    if len(ode.trajectory["t"]) != len(mj.trajectory["t"]):
        errors.append(f"the runs recorded {len(ode.trajectory['t'])} and "
                      f"{len(mj.trajectory['t'])} samples")
    rows = []
    for quantity in tolerances:  # the mode's quantities, in table order
        if quantity == "max_abs_dx":
            dx = max_trajectory_deviation(ode.trajectory["x"], mj.trajectory["x"])
            rows.append(_row(quantity, 0.0, dx, tolerances[quantity]))
        else:
            rows.append(_row(quantity, float(ode.summary[quantity]),
                             float(mj.summary[quantity]), tolerances[quantity]))
    return Report(scenario=scenario, mode=mode, rows=tuple(rows), errors=tuple(errors),
                  summaries={"ode": ode.summary, "mujoco": mj.summary})


def _tolerance_text(row: Row) -> str:
    t = row.tolerance
    if math.isinf(t.absolute) or math.isinf(t.relative):
        return "not compared"
    if t.relative and t.absolute > _FLOOR:
        return f"{100 * t.relative:g} % + {t.absolute:g} {row.unit}"
    if t.relative:
        return f"{100 * t.relative:g} %"
    return f"{t.absolute:g} {row.unit}"


def format_report(report: Report) -> str:
    """The report as a text table with values, deviations, tolerances and a verdict."""
    sc = report.scenario
    lines = [
        f"validate {sc.name}: N = {sc.worm.n}, slope {sc.ramp.slope_deg:g} deg, "
        f"{sc.duration:g} s, dt = {sc.integration.dt:g} s, "
        + SETTING_WORDS[report.mode](sc),
        f"{'quantity':<28}{'ode':>14}{'mujoco':>14}{'deviation':>12}{'rel':>10}"
        f"{'tolerance':>16}  ok",
    ]
    for r in report.rows:
        if r.quantity == "max_abs_dx":
            ode, mj, rel = "", "", ""
        else:
            ode, mj = f"{r.ode:.6g}", f"{r.mujoco:.6g}"
            rel = f"{100 * r.deviation / abs(r.ode):.2g} %" if r.ode else "-"
        name = f"{r.quantity} [{r.unit}]"
        verdict, deviation = ("yes" if r.ok else "NO"), f"{r.deviation:.3g}"
        if not r.defined:
            ode = mj = "undefined"
            rel, deviation, verdict = "", "", "n/a"
        lines.append(f"{name:<28}{ode:>14}{mj:>14}{deviation:>12}{rel:>10}"
                     f"{_tolerance_text(r):>16}  {verdict}")
    lines.extend(f"note: {r.quantity} is not defined by these runs on either backend (too "
                 "short to measure it); not compared" for r in report.rows if not r.defined)
    lines.extend(f"error: {e}" for e in report.errors)
    lines.append("PASS" if report.ok else "FAIL")
    return "\n".join(lines)
