"""The best fixed gait on a scenario's ground: every allowed gait at its f_max, and the
transition beside them (``mjworm gaits``).

On ideal spikes the fastest gait is the one with the fewest resting points; on a friction
ground a gait with too few of them slides back, and the one that climbs fastest lies in
between (docs/friction.md). For each slope of the scenario (its start slope and those of its
``ramp.changes``, each held constant) every allowed gait (``transition.gaits``, the gaits of
the transition's table) runs at its ``f_max`` (eq. 12) as one batch, and, where the scenario
enables the transition, the transition runs from the scenario's start on the same slope.
Per run:

- ``speed``: the mean position's advance over the last ``window`` seconds, per second (along
  the body's course: up the ramp, or a planar body's held heading, ``steering``);
- ``last_period_advance``: the mean position's advance over the run's last period (of the
  final frequency); the gait **holds** when it is not negative;
- ``backward_slip``: the largest drop of any mass below its running maximum (summary.json's
  ``max_backward_slip``), and the peak ground and actuator forces.

The best fixed gait of a slope is the fastest one that holds; the transition's speed is
also given relative to it. This is the table the slip-aware transition is judged by.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mjworm.core import gait as gaits
from mjworm.core.loop import ClosedLoop, scenario_gait
from mjworm.core.params import Scenario
from mjworm.core.transition import GaitTransition
from mjworm.errors import ParameterError
from mjworm.sim.files import atomic_write_all
from mjworm.sim.recording import Recorder
from mjworm.sim.run import make_physics, run_loop
from mjworm.sim.scenario import step_count, to_dict

#: s, the default window of the speed: the last 20 s of the run.
DEFAULT_WINDOW = 20.0
#: The columns of gaits.csv, in order.
CSV_COLUMNS = ("slope_deg", "run", "a", "start", "direction", "frequency", "speed",
               "nominal_speed", "relative_speed", "last_period_advance", "holds",
               "backward_slip", "max_spike_force", "max_abs_actuator_force", "best",
               "gait_shifts")
#: The files the study writes into its folder.
STUDY_FILES = ("gaits.csv", "gaits.json")


@dataclass(frozen=True, kw_only=True)
class SlopeStudy:
    """The study of one constant slope: a row per fixed gait, and the transition's row."""

    slope_deg: float  # deg
    rows: list[dict[str, Any]]  # the fixed gaits, a ascending
    transition: dict[str, Any] | None  # the transition's run (None where it is disabled)

    @property
    def best(self) -> dict[str, Any] | None:
        """The fastest fixed gait that holds, or None where none holds."""
        return best_row(self.rows)


def best_row(rows: list[dict[str, Any]]) -> dict[str, Any] | None:
    """The fastest of the rows that hold, or None where none holds."""
    return max((row for row in rows if row["holds"] and math.isfinite(row["speed"])),
               key=lambda row: row["speed"], default=None)


@dataclass(frozen=True, kw_only=True)
class GaitStudy:
    """The study of a scenario: one :class:`SlopeStudy` per slope."""

    scenario: Scenario
    backend: str
    window: float  # s
    duration: float  # s
    slopes: list[SlopeStudy]
    wall_time_s: float  # s

    def summary(self) -> dict[str, Any]:
        """The study's summary (gaits.json without the rows; a sweep's record): per slope the
        best fixed gait, the gaits that hold, and the transition's speed against the best."""
        per_slope = {}
        for study in self.slopes:
            best = study.best
            entry: dict[str, Any] = {
                "slope_deg": study.slope_deg,
                "best_a": best["a"] if best else None,
                "best_speed": best["speed"] if best else None,
                "holding_gaits": [row["a"] for row in study.rows if row["holds"]],
                "speeds": {str(row["a"]): row["speed"] for row in study.rows},
            }
            if study.transition is not None:
                run = study.transition
                entry.update(transition_speed=run["speed"], transition_a=run["a"],
                             transition_holds=run["holds"],
                             transition_relative_speed=run["relative_speed"],
                             transition_backward_slip=run["backward_slip"],
                             no_gait_holds_since=run["no_gait_holds_since"])
            per_slope[_slope_key(study.slope_deg)] = entry
        return {"name": self.scenario.name, "backend": self.backend, "study": "gaits",
                "window_s": self.window, "duration": self.duration, "slopes": per_slope,
                "wall_time_s": self.wall_time_s}


    def flat_summary(self) -> dict[str, Any]:
        """:meth:`summary` with one column per value (a sweep's row): a study of one slope
        unprefixed, of several with ``slope_<deg>.`` before each; with the scenario."""
        summary = self.summary()
        flat: dict[str, Any] = {k: v for k, v in summary.items() if k != "slopes"}
        slopes = summary["slopes"]
        for key, entry in slopes.items():
            prefix = "" if len(slopes) == 1 else f"{key}."
            for name, value in entry.items():
                if name == "speeds":
                    for a, speed in value.items():
                        flat[f"{prefix}speed_a{a}"] = speed
                elif isinstance(value, list):
                    flat[f"{prefix}{name}"] = json.dumps(value)
                else:
                    flat[f"{prefix}{name}"] = value
        flat["scenario"] = to_dict(self.scenario)
        return flat


def _slope_key(slope_deg: float) -> str:
    return f"slope_{slope_deg:g}"


def scenario_slopes(sc: Scenario) -> list[float]:
    """deg, the slopes of a scenario: the start slope, then those of its changes, once each."""
    slopes = [float(sc.ramp.slope_deg)] + [float(c.slope_deg) for c in sc.ramp.changes]
    return list(dict.fromkeys(slopes))


def constant_slope(sc: Scenario, slope_deg: float, *, transition: bool) -> Scenario:
    """The scenario on a constant ``slope_deg`` (no changes), with the transition on or off."""
    ramp = dataclasses.replace(sc.ramp, slope_deg=float(slope_deg), changes=())
    return dataclasses.replace(
        sc, ramp=ramp,
        transition=dataclasses.replace(sc.transition, enabled=transition and
                                       sc.transition.enabled))


def allowed_gaits(sc: Scenario) -> list[gaits.Gait]:
    """The transition's gaits: one per allowed a, from its table (the paper's Tables 1-3)."""
    box = GaitTransition(dataclasses.replace(sc.transition, enabled=True),
                         start=scenario_gait(sc), epsilon=sc.gait.epsilon,
                         rest_length=sc.worm.rest_length, gravity=sc.ramp.gravity)
    return [box.table[a] for a in box.allowed]


def _motion(loop: ClosedLoop, arrays: dict[str, np.ndarray], worm: int, window: float
            ) -> dict[str, Any]:
    """Speed over the window, the last period's advance and the slip of one worm."""
    t = np.asarray(arrays["t"])
    # the mean of the points' coordinates along the course (the body's: x itself on the line)
    mean = loop.body.course_positions(loop.scenario,
                                      np.asarray(arrays["x"])[:, worm]).mean(axis=1)
    t_end = float(t[-1])
    start = int(np.searchsorted(t, t_end - window - 1e-9))
    speed = float((mean[-1] - mean[start]) / (t_end - t[start]))
    frequency = float(loop.frequency[worm])
    period_start = int(np.searchsorted(t, t_end - 1.0 / frequency - 1e-9))
    advance = float(mean[-1] - mean[period_start])
    return {"speed": speed, "last_period_advance": advance, "holds": bool(advance >= 0),
            "backward_slip": float(np.max(loop.slip.backward_slip[worm])),
            "frequency": frequency}


def _run(sc: Scenario, backend: str, loop: ClosedLoop) -> tuple[dict[str, np.ndarray], Any]:
    physics = make_physics(sc, backend, loop.initial_positions())
    recorder = Recorder(sc.integration.record_every)
    try:
        stats = run_loop(sc, physics, loop, recorder=recorder)
        arrays = {key: np.array(value) for key, value in recorder.arrays(None).items()
                  if key in ("t", "x")}
    finally:
        recorder.close()
    return arrays, stats


def study_slope(sc: Scenario, slope_deg: float, backend: str = "ode",
                window: float = DEFAULT_WINDOW) -> SlopeStudy:
    """Every allowed gait at its f_max on a constant ``slope_deg``, and the transition."""
    gait_list, frequencies = gait_frequencies(sc, slope_deg)
    fixed = constant_slope(sc, slope_deg, transition=False)
    loop = ClosedLoop(fixed, gait_list, frequencies)
    arrays, stats = _run(fixed, backend, loop)
    rows = []
    for worm, (g, frequency) in enumerate(zip(gait_list, frequencies, strict=True)):
        motion = _motion(loop, arrays, worm, window)
        nominal = gaits.mean_velocity(sc.worm.n, g.a, sc.gait.epsilon, sc.worm.rest_length,
                                      frequency)
        rows.append({
            "slope_deg": float(slope_deg), "run": "fixed", "a": g.a, "start": list(g.start),
            "direction": g.direction, **motion, "nominal_speed": nominal,
            "max_spike_force": float(np.max(stats.maxima.spike_force[worm])),
            "max_abs_actuator_force": float(np.max(stats.maxima.actuator_force[worm])),
            "gait_shifts": 0})
    best = best_row(rows)
    for row in rows:
        row["best"] = row is best
        row["relative_speed"] = _relative(row["speed"], best)
    transition = None
    if sc.transition.enabled:
        moving = constant_slope(sc, slope_deg, transition=True)
        run_loop_ = ClosedLoop(moving)
        arrays, stats = _run(moving, backend, run_loop_)
        motion = _motion(run_loop_, arrays, 0, window)
        box = run_loop_.transitions[0]
        no_hold = box.slip.no_hold_since if box.slip is not None else None
        transition = {
            "slope_deg": float(slope_deg), "run": "transition", "a": box.gait.a,
            "start": list(box.gait.start), "direction": box.gait.direction, **motion,
            "nominal_speed": gaits.mean_velocity(sc.worm.n, box.gait.a, sc.gait.epsilon,
                                                 sc.worm.rest_length, motion["frequency"]),
            "relative_speed": _relative(motion["speed"], best),
            "max_spike_force": float(np.max(stats.maxima.spike_force[0])),
            "max_abs_actuator_force": float(np.max(stats.maxima.actuator_force[0])),
            "best": False, "gait_shifts": max(len(run_loop_.gait_changes[0]) - 1, 0),
            "no_gait_holds_since": no_hold}
    return SlopeStudy(slope_deg=float(slope_deg), rows=rows, transition=transition)


def _relative(speed: float, best: dict[str, Any] | None) -> float:
    """A speed relative to the best fixed gait's; NaN where there is none, or it is 0."""
    return speed / best["speed"] if best and best["speed"] else math.nan


def check_window(sc: Scenario, window: float) -> float:
    """s, the speed window: a number > 0 within the run's duration, and at least one
    recorded interval (``integration.record_dt``), over which a speed is defined."""
    if isinstance(window, bool) or not isinstance(window, int | float) \
            or not math.isfinite(window) or window <= 0:
        raise ParameterError("--window", window, "must be a finite number of seconds > 0")
    duration = step_count(sc) * sc.integration.dt
    if window > duration * (1 + 1e-12):
        raise ParameterError("--window", window,
                             f"must lie within the run's duration, {duration:g} s")
    record_dt = sc.integration.record_dt
    if window < record_dt * (1 - 1e-12):
        raise ParameterError("--window", window,
                             f"must hold at least one recorded interval, integration.record_dt"
                             f" = {record_dt:g} s (a shorter window has no speed)")
    return float(window)


def gait_frequencies(sc: Scenario, slope_deg: float) -> tuple[list[gaits.Gait], list[float]]:
    """The study's gaits (:func:`allowed_gaits`) and each one's f_max (eq. 12) in Hz on a
    constant ``slope_deg``, checked as a scenario's frequency is: a finite slope in
    (0, 90) deg (f_max needs an uphill slope), and f_max finite and > 0 with intervals T/N
    of at least one step ``integration.dt``. A ParameterError on ``--slope`` if not."""
    if isinstance(slope_deg, bool) or not isinstance(slope_deg, int | float) \
            or not (0 < slope_deg < 90):  # also refuses NaN and inf
        raise ParameterError("--slope", slope_deg,
                             "must be a slope in (0, 90) degrees: the study runs each gait at "
                             "f_max (eq. 12), which needs an uphill slope > 0")
    gait_list = allowed_gaits(sc)
    n, dt = sc.worm.n, sc.integration.dt
    frequencies = []
    for g in gait_list:
        try:
            f = gaits.f_max(n, g.a, sc.gait.epsilon, sc.worm.rest_length,
                            math.radians(slope_deg), sc.ramp.gravity)
            interval = 1.0 / (f * n)
        except ArithmeticError:
            f, interval = math.inf, 0.0
        if not (math.isfinite(f) and f > 0) or interval < dt:
            raise ParameterError("--slope", slope_deg,
                                 f"gives f_max(a = {g.a}) = {f:.4g} Hz, whose interval T/N = "
                                 f"{interval:.3g} s is shorter than integration.dt = {dt:g} s;"
                                 " take a steeper slope or a smaller integration.dt")
        frequencies.append(float(f))
    return gait_list, frequencies


def check_slopes(sc: Scenario, slopes: Sequence[float] | None) -> list[float]:
    """deg, the study's slopes (default :func:`scenario_slopes`, whose errors name
    ``ramp.slope_deg``), each checked by :func:`gait_frequencies`; at least one."""
    own = slopes is None
    slopes = scenario_slopes(sc) if own else list(slopes)
    if not slopes:
        raise ParameterError("--slope", [], "give at least one slope")
    for slope in slopes:
        try:
            gait_frequencies(sc, slope)
        except ParameterError as exc:
            if not own:
                raise
            raise ParameterError("ramp.slope_deg", exc.value, exc.reason) from None
    return [float(s) for s in slopes]


def study(sc: Scenario, backend: str = "ode", *, slopes: Sequence[float] | None = None,
          window: float = DEFAULT_WINDOW) -> GaitStudy:
    """The study of ``sc`` on each of ``slopes`` (deg; default :func:`scenario_slopes`)."""
    if sc.gait.reference != "wave":
        raise ParameterError("gait.reference", sc.gait.reference,
                             'the study runs the rest-move wave\'s gaits, "wave"')
    window = check_window(sc, window)
    slopes = check_slopes(sc, slopes)
    start = time.perf_counter()
    results = [study_slope(sc, slope, backend, window) for slope in slopes]
    return GaitStudy(scenario=sc, backend=backend, window=window,
                     duration=step_count(sc) * sc.integration.dt, slopes=results,
                     wall_time_s=time.perf_counter() - start)


def table_rows(result: GaitStudy) -> list[dict[str, Any]]:
    """Every row of every slope (the fixed gaits, then the transition), for gaits.csv."""
    rows = []
    for slope in result.slopes:
        rows += slope.rows + ([slope.transition] if slope.transition is not None else [])
    return rows


def write_study(result: GaitStudy, out: str | Path) -> dict[str, Path]:
    """Write ``gaits.csv`` (a row per run) and ``gaits.json`` (the summary and the rows)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rows = table_rows(result)

    def write_csv(handle: Any) -> None:
        writer = csv.DictWriter(handle, fieldnames=CSV_COLUMNS, extrasaction="ignore",
                                lineterminator="\n")
        writer.writeheader()
        for row in rows:
            writer.writerow({key: json.dumps(value) if isinstance(value, list) else value
                             for key, value in row.items()})

    data = {**result.summary(), "rows": rows}
    text = json.dumps(data, indent=1, allow_nan=True)
    paths = {"csv": out / "gaits.csv", "json": out / "gaits.json"}
    atomic_write_all([(paths["csv"], write_csv, "w"),
                      (paths["json"], lambda f: f.write(text + "\n"), "w")])
    return paths


def format_study(result: GaitStudy) -> str:
    """The study as a console table: one block per slope, the best gait and the transition."""
    sc = result.scenario
    ground = sc.ground
    if ground.model == "coulomb":
        where = (f"coulomb ground, mu_forward {ground.mu_forward:g}, mu_backward "
                 f"{ground.mu_backward:g}")
    else:
        where = "ideal spikes"
    lines = [f"fixed gaits of {sc.name} [{result.backend}], N = {sc.worm.n}, {where}: speed "
             f"over the last {result.window:g} s of {result.duration:g} s"]
    header = (f"{'slope':>6} {'gait':>10} {'f (Hz)':>7} {'speed':>7} {'nominal':>7} "
              f"{'last T':>7} {'slip':>6} {'F_Z':>6} {'|u|':>6}  holds")
    for slope in result.slopes:
        lines += ["", header]
        for row in slope.rows + ([slope.transition] if slope.transition else []):
            label = f"a = {row['a']}" if row["run"] == "fixed" else f"trans.->{row['a']}"
            mark = "yes" if row["holds"] else "no"
            if row["best"]:
                mark += "  best"
            lines.append(
                f"{row['slope_deg']:>6g} {label:>10} {row['frequency']:>7.3f} "
                f"{row['speed']:>+7.3f} {row['nominal_speed']:>7.3f} "
                f"{row['last_period_advance']:>+7.2f} {row['backward_slip']:>6.2f} "
                f"{row['max_spike_force']:>6.1f} {row['max_abs_actuator_force']:>6.1f}  {mark}")
        best = slope.best
        if best is None:
            lines.append(f"at {slope.slope_deg:g} deg no fixed gait holds")
        else:
            lines.append(f"best fixed gait at {slope.slope_deg:g} deg: a = {best['a']}, "
                         f"{best['speed']:.3f} m/s")
        run = slope.transition
        if run is not None:
            text = (f"transition: {run['speed']:+.3f} m/s in a = {run['a']}"
                    f" ({run['gait_shifts']} shifts)")
            if best is not None:
                text += f", {run['relative_speed']:.2f} x the best fixed gait"
            if run["no_gait_holds_since"] is not None:
                text += f"; no gait holds (from t = {run['no_gait_holds_since']:.1f} s)"
            lines.append(text)
    lines.append("units: f Hz; speed, nominal (eq. 13) m/s; last T: advance over the last "
                 "period, m; slip m; F_Z, |u| N (peaks)")
    return "\n".join(lines)
