"""The results of a run: its maxima, its summary and trajectory, and their files."""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from mjworm.core.loop import ClosedLoop, Maxima, Physics, body_named
from mjworm.core.params import Scenario
from mjworm.errors import ParameterError, UsageError
from mjworm.sim.files import atomic_write_all
from mjworm.sim.recording import read_stream
from mjworm.sim.scenario import from_dict, to_dict


@dataclass
class Instant:
    """Every worm's state at one instant, and the maxima over the steps up to it."""

    t: float  # s
    steps: int
    x: np.ndarray  # m, positions (B, N)
    gain: np.ndarray  # N/m, k (B,)
    maxima: Maxima

    @classmethod
    def capture(cls, t: float, steps: int, x: np.ndarray, gain: np.ndarray,
                maxima: Maxima) -> Instant:
        """A copy of the state given (it stays as it is while the run goes on)."""
        return cls(t=t, steps=steps, x=np.array(x, dtype=float), gain=np.array(gain, dtype=float),
                   maxima=Maxima(*(np.array(m, dtype=float) for m in maxima)))


@dataclass
class RunStats:
    """The largest loads over every integration step, per worm, and how far the run got.

    ``steps``, ``t`` and ``maxima`` always describe one instant, also when the run was
    interrupted; ``last_finite`` is the last instant the divergence guard found all finite
    (a diverged run's summary describes that one).
    """

    maxima: Maxima
    steps: int = 0
    t: float = 0.0
    last_finite: Instant | None = None
    # the positions at the steps the body marked (:meth:`mjworm.core.loop.Body.marks`)
    marked: dict[int, np.ndarray] = field(default_factory=dict)

    @property
    def max_spike_force(self) -> np.ndarray:
        """N, the largest spike force on any point, per worm (B,)."""
        return self.maxima.spike_force.max(axis=1)

    @property
    def max_abs_actuator_force(self) -> np.ndarray:
        """N, the largest |u| on any link, per worm (B,)."""
        return self.maxima.actuator_force.max(axis=1)

    @property
    def gain_max(self) -> np.ndarray:
        """N/m, the largest gain k, per worm (B,)."""
        return self.maxima.gain


@dataclass
class RunResult:
    """A finished (or interrupted, or diverged) run of one worm."""

    scenario: Scenario
    backend: str
    summary: dict[str, Any]
    trajectory: dict[str, np.ndarray]
    error: str | None = None
    interrupted: bool = False
    loop: ClosedLoop | None = field(default=None, repr=False)


def summarize(scenario: Scenario, backend: str, loop: ClosedLoop, physics: Physics,
              trajectory: dict[str, np.ndarray], stats: RunStats | None,
              wall_time: float, worm: int = 0, *, diverged: bool = False) -> dict[str, Any]:
    """The summary.json fields of worm ``worm``, every one of them at one instant.

    That instant is where the run stopped (its end, or where it was interrupted), or for a
    ``diverged`` run the last one the guard found finite; the maxima cover every step up to
    it, and the gait and slope changes those up to it. The fields between ``backend`` and
    ``wall_time_s`` are the body's (:meth:`mjworm.core.loop.Body.summary`).
    """
    if stats is None:  # stopped before its first step
        at = Instant(t=0.0, steps=0, x=loop.initial_positions(), gain=loop.gain,
                     maxima=loop.new_maxima())
    elif diverged and stats.last_finite is not None:
        at = stats.last_finite
    else:
        at = Instant(t=stats.t, steps=stats.steps, x=physics.x, gain=loop.gain,
                     maxima=stats.maxima)
    marked = stats.marked if stats is not None else {}
    marked = {step: x for step, x in marked.items() if step <= at.steps}
    return {"name": scenario.name, "backend": backend,
            **loop.body.summary(scenario, loop, worm, at.t, at.x, at.gain, at.maxima, marked),
            "wall_time_s": wall_time, "scenario": to_dict(scenario)}


def write_outputs(result: RunResult, out_dir: str | os.PathLike) -> dict[str, Path]:
    """Write ``summary.json`` and ``trajectory.npz`` into ``out_dir``: both are written
    beside the old ones and renamed into place only when both are whole."""
    out = Path(out_dir)
    summary_path = out / "summary.json"
    trajectory_path = out / "trajectory.npz"
    text = json.dumps(result.summary, indent=2, allow_nan=True)
    atomic_write_all([
        (trajectory_path, lambda f: np.savez_compressed(f, **result.trajectory), "wb"),
        (summary_path, lambda f: f.write(text + "\n"), "w")])
    return {"summary": summary_path, "trajectory": trajectory_path}


def write_summary(summary: dict[str, Any], out_dir: str | os.PathLike) -> dict[str, Path]:
    """Write ``summary.json`` alone into ``out_dir`` (atomically), e.g. beside the
    ``trajectory.stream/`` folder of a run interrupted while its trajectory was assembled."""
    path = Path(out_dir) / "summary.json"
    text = json.dumps(summary, indent=2, allow_nan=True)
    atomic_write_all([(path, lambda f: f.write(text + "\n"), "w")])
    return {"summary": path}


#: The folder of streamed samples that stands in for trajectory.npz when a run was stopped
#: before it could assemble them (:func:`mjworm.sim.recording.read_stream` reads it).
STREAM_NAME = "trajectory.stream"

#: The summary.json fields a run folder must have to be read back.
SUMMARY_FIELDS = ("name", "backend", "t_end", "scenario")


def read_run(folder: str | os.PathLike) -> tuple[dict[str, Any], dict[str, np.ndarray],
                                                 Scenario]:
    """``(summary, trajectory, scenario)`` of a run folder, each checked.

    Raises FileNotFoundError for a missing file, and UsageError (one line naming the file)
    for a corrupt or truncated one, or a trajectory whose arrays disagree in length or with
    the N of the summary's scenario (a summary and a trajectory of different runs), or which
    is not finite up to the summary's ``t_end`` (a diverged run's samples after its last finite
    instant may be NaN). Without trajectory.npz, a :data:`STREAM_NAME` folder beside the
    summary (a run stopped before it assembled its samples) is read instead.
    """
    run = Path(folder)
    summary_path, trajectory_path = run / "summary.json", run / "trajectory.npz"
    if not trajectory_path.exists() and (run / STREAM_NAME).is_dir() and summary_path.is_file():
        trajectory_path = run / STREAM_NAME
    for path in (summary_path, trajectory_path):
        if not path.exists():
            raise FileNotFoundError(f"{path}: no such file; is {run} the --out of a run?")
        if path.suffix != ".stream" and not path.is_file():
            raise UsageError(f"{path}: is not a file")
    try:
        summary = json.loads(summary_path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise UsageError(f"{summary_path}: not a readable summary ({_one_line(exc)})") from None
    if not isinstance(summary, dict) or any(k not in summary for k in SUMMARY_FIELDS):
        raise UsageError(f"{summary_path}: not a run summary (needs the fields "
                         f"{', '.join(SUMMARY_FIELDS)})")
    try:
        scenario = from_dict(summary["scenario"])
    except ParameterError as exc:
        raise UsageError(f"{summary_path}: its scenario is not valid ({exc})") from None
    try:
        if trajectory_path.suffix == ".stream":
            trajectory = read_stream(trajectory_path)
        else:
            with np.load(trajectory_path, allow_pickle=False) as data:
                trajectory = {key: np.asarray(data[key]) for key in data.files}
    except Exception as exc:  # noqa: BLE001 -- a corrupt archive raises zlib, zip, numpy errors
        raise UsageError(f"{trajectory_path}: not a readable trajectory ({_one_line(exc)})"
                         ) from None
    body = scenario.worm.body
    problem = trajectory_problem(trajectory, scenario.worm.n, body=body) or \
        nonfinite_problem(trajectory, summary["t_end"], body=body) or \
        t_end_problem(summary, trajectory["t"], scenario)
    if problem:
        raise UsageError(f"{trajectory_path}: {problem}")
    return summary, trajectory, scenario


def trajectory_shapes(n: int, body: str = "line") -> dict[str, tuple[int, ...]]:
    """The arrays of a trajectory of one worm of ``n`` points of ``body``, each with its shape
    per sample (the body's record fields, :meth:`mjworm.core.loop.Body.sample_shapes`)."""
    return {name: shape[1:] for name, (shape, _) in body_named(body).sample_shapes(1, n).items()}


def trajectory_fields(body: str = "line") -> tuple[str, ...]:
    """The arrays of a trajectory of ``body`` (worm.body)."""
    return tuple(trajectory_shapes(3, body))


def trajectory_problem(trajectory: dict[str, np.ndarray], n: int, *,
                       body: str = "line") -> str:
    """What is wrong with a trajectory of one worm of ``n`` points of ``body`` ('' if
    nothing)."""
    shapes = trajectory_shapes(n, body)
    missing = [k for k in shapes if k not in trajectory]
    if missing:
        return f"lacks the arrays {', '.join(missing)}"
    t = np.asarray(trajectory["t"])
    if t.ndim != 1 or not np.issubdtype(t.dtype, np.number):
        return f"t has shape {t.shape} and type {t.dtype}: needs one number per sample"
    if len(t) < 2:  # a run records its start and its final state, at least
        return (f"holds {len(t)} sample{'s' if len(t) != 1 else ''}: a run records at least "
                "its start and its end; nothing to draw")
    if t.dtype.kind not in "iuf" or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        return "t is not finite and increasing"
    for key, shape in shapes.items():
        value = np.asarray(trajectory[key])
        expected = (len(t), *shape)
        if value.shape != expected or value.dtype.kind not in "iuf":  # real numbers only
            return (f"{key} has shape {value.shape} and type {value.dtype}, expected "
                    f"{expected} real numbers (one worm of N = {n}, {len(t)} samples)")
    return ""


def t_end_problem(summary: dict[str, Any], t: np.ndarray, scenario: Scenario) -> str:
    """What is wrong with a summary's ``t_end`` against its trajectory's times ``t`` ('' if
    nothing): it is a time of the run (0 <= t_end <= the scenario's duration), at or after
    the first sample, and, unless the run stopped on an ``error`` (a divergence, a full disk:
    its samples may end before or after its last finite instant), the last sample's time,
    since the final state is always recorded."""
    t_end = float(summary["t_end"])  # finite: nonfinite_problem checked it
    first, last = float(t[0]), float(t[-1])
    slack = 1e-9 * max(1.0, abs(last))
    duration = scenario.duration
    if not -slack <= t_end <= duration + slack * max(1.0, duration):
        return (f"its summary's t_end = {t_end:.6g} s is not a time of the run (0 to its "
                f"duration = {duration:g} s)")
    if t_end < first - slack:
        return (f"its summary's t_end = {t_end:.6g} s lies before the first sample, "
                f"t = {first:.6g} s")
    if not summary.get("error") and abs(t_end - last) > slack:
        return (f"its summary's t_end = {t_end:.6g} s is not the last sample's time, "
                f"t = {last:.6g} s: the summary and the trajectory are not of one run")
    return ""


def nonfinite_problem(trajectory: dict[str, np.ndarray], t_end: Any, *,
                      body: str = "line") -> str:
    """What is not finite in a (well-formed) trajectory up to ``t_end``, the last instant its
    run found finite ('' if nothing): a run's samples are finite up to there, so a NaN there
    is a damaged file, which would draw as a blank figure or video."""
    if isinstance(t_end, bool) or not isinstance(t_end, int | float) \
            or not math.isfinite(t_end):
        return f"its summary's t_end = {t_end!r} is not a finite time"
    t = np.asarray(trajectory["t"], dtype=float)
    upto = int(np.searchsorted(t, float(t_end) * (1 + 1e-12) + 1e-12, side="right"))
    for key in trajectory_fields(body):
        value = np.asarray(trajectory[key])[:upto]
        if value.size and not np.all(np.isfinite(value)):
            bad = np.flatnonzero(~np.isfinite(value).reshape(len(value), -1).all(axis=1))[0]
            return (f"{key} is not finite at t = {t[bad]:.6g} s (sample {bad}), before the "
                    f"run's last finite instant t_end = {t_end:.6g} s: nothing to draw there")
    return ""


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__
