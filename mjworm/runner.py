"""Running a scenario on a backend: the one stepping loop, recording, summary and output files.

Every backend exposes the same small physics interface (``x``, ``v`` of shape (B, N) and
``step(actuator_force, slope_rad) -> spike_force``); :func:`run_loop` drives it with a
:class:`~mjworm.loop.ClosedLoop`. The ODE backend is always there; the MuJoCo backend is
imported on demand.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from mjworm.gait import Gait
from mjworm.loop import ClosedLoop
from mjworm.ode import OdePhysics
from mjworm.params import Scenario
from mjworm.scenario import to_dict

BACKENDS = ("mujoco", "ode")
DEFAULT_BACKEND = "mujoco"


class Physics(Protocol):
    """What a backend offers the loop."""

    x: np.ndarray  # m, positions (B, N)
    v: np.ndarray  # m/s, velocities (B, N)

    def step(self, actuator_force: np.ndarray, slope_rad: np.ndarray) -> np.ndarray:
        """Advance one step; return the spike forces (B, N) of that step."""
        ...


class SimulationDiverged(RuntimeError):
    """A quantity became NaN or infinite, or the physics engine warned; says when and what."""

    def __init__(self, t: float, quantity: str, detail: str = "") -> None:
        self.t = t
        self.quantity = quantity
        message = f"simulation diverged at t = {t:.6g} s: {quantity}"
        super().__init__(message + (f" ({detail})" if detail else ""))


def make_physics(scenario: Scenario, backend: str, x0: np.ndarray) -> Physics:
    """The physics of ``backend`` ("ode" or "mujoco") for the worms starting at x0 (B, N)."""
    if backend == "ode":
        return OdePhysics(scenario.worm, dt=scenario.integration.dt,
                          gravity=scenario.ramp.gravity, x0=x0)
    if backend == "mujoco":
        try:
            from mjworm.mujoco_backend import MujocoPhysics
        except ImportError as exc:
            raise NotImplementedError(
                f"the MuJoCo backend is not available ({exc}); use --backend ode") from exc
        return MujocoPhysics(scenario, x0=x0)
    raise ValueError(f"backend = {backend!r}: must be one of {', '.join(BACKENDS)}")


#: The arrays of trajectory.npz, with their shapes per sample (N points, L = N-1 links).
TRAJECTORY_FIELDS = ("t", "x", "v", "link_length", "link_length_ref", "error_norm", "gain",
                     "actuator_force", "spike_force", "gait_a", "frequency", "slope_deg")


class Recorder:
    """Samples the run every ``record_dt`` into growing chunks; worm ``b`` of a batch."""

    def __init__(self, record_every: int) -> None:
        self.record_every = max(1, int(record_every))
        self._rows: dict[str, list[np.ndarray]] = {k: [] for k in TRAJECTORY_FIELDS}

    def sample(self, t: float, physics: Physics, loop: ClosedLoop,
               spike_force: np.ndarray) -> None:
        """Record the state at time ``t`` (all worms of the batch)."""
        rows = self._rows
        rows["t"].append(np.array(t))
        rows["x"].append(physics.x.copy())
        rows["v"].append(physics.v.copy())
        rows["link_length"].append(loop.link_length.copy())
        rows["link_length_ref"].append(loop.link_length_ref.copy())
        rows["error_norm"].append(loop.error_norm.copy())
        rows["gain"].append(loop.gain.copy())
        rows["actuator_force"].append(loop.actuator_force.copy())
        rows["spike_force"].append(np.array(spike_force, copy=True))
        rows["gait_a"].append(loop.gait_a.copy())
        rows["frequency"].append(loop.frequency.copy())
        rows["slope_deg"].append(loop.slope_deg.copy())

    def arrays(self, worm: int | None = 0) -> dict[str, np.ndarray]:
        """The recorded arrays, time first; of one worm, or (T, B, ...) for ``worm=None``."""
        out = {}
        for key, rows in self._rows.items():
            if not rows:
                out[key] = np.zeros((0,))
                continue
            stacked = np.stack(rows)
            out[key] = stacked if key == "t" or worm is None else stacked[:, worm]
        return out


@dataclass
class RunStats:
    """Running maxima over every integration step, per worm."""

    max_spike_force: np.ndarray
    max_abs_actuator_force: np.ndarray
    gain_max: np.ndarray
    steps: int = 0
    t: float = 0.0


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


StepHook = Callable[[float, Physics, ClosedLoop, np.ndarray, np.ndarray], None]


def run_loop(scenario: Scenario, physics: Physics, loop: ClosedLoop, *,
             recorder: Recorder | None = None, on_step: StepHook | None = None,
             progress: Callable[[float], None] | None = None) -> RunStats:
    """Step ``physics`` under ``loop`` for the scenario's duration; returns the running maxima.

    Raises :class:`SimulationDiverged` (after recording what it had) on a non-finite state.
    """
    dt = scenario.integration.dt
    steps = int(math.ceil(scenario.duration / dt - 1e-9))
    stats = RunStats(max_spike_force=np.zeros(loop.batch),
                     max_abs_actuator_force=np.zeros(loop.batch),
                     gain_max=loop.gain.copy())
    record_every = recorder.record_every if recorder else 0
    progress_every = max(1, steps // 200)
    spike = np.zeros_like(physics.x)
    if recorder is not None:
        loop.measure(0.0, physics.x, physics.v)
        recorder.sample(0.0, physics, loop, spike)
    for step in range(steps):
        t = step * dt
        u = loop.control(t, physics.x, physics.v)
        spike = physics.step(u, loop.slope_rad)
        t_next = (step + 1) * dt
        loop.observe(t_next, physics.x, spike, u)
        np.maximum(stats.max_spike_force, spike.max(axis=1), out=stats.max_spike_force)
        np.maximum(stats.max_abs_actuator_force, np.abs(u).max(axis=1),
                   out=stats.max_abs_actuator_force)
        np.maximum(stats.gain_max, loop.gain, out=stats.gain_max)
        stats.steps = step + 1
        stats.t = t_next
        if on_step is not None:
            on_step(t_next, physics, loop, spike, u)
        if record_every and (step + 1) % record_every == 0:
            loop.measure(t_next, physics.x, physics.v)
            recorder.sample(t_next, physics, loop, spike)
            _check_finite(t_next, physics, loop)
        if progress is not None and (step + 1) % progress_every == 0:
            progress(t_next)
    _check_finite(stats.t, physics, loop)
    return stats


def _check_finite(t: float, physics: Physics, loop: ClosedLoop) -> None:
    for name, value in (("position x", physics.x), ("velocity v", physics.v),
                        ("actuator force u", loop.actuator_force), ("gain k", loop.gain)):
        if not np.all(np.isfinite(value)):
            raise SimulationDiverged(t, f"{name} is not finite")


def simulate(scenario: Scenario, backend: str = "ode", *,
             gaits: Sequence[Gait] | None = None,
             progress: Callable[[float], None] | None = None,
             record: bool = True) -> RunResult:
    """Run one worm (the scenario's gait) and return its summary and trajectory.

    A divergence or Ctrl-C ends the run early; what was computed is still returned, with
    ``error`` or ``interrupted`` set.
    """
    loop = ClosedLoop(scenario, gaits)
    physics = make_physics(scenario, backend, loop.initial_positions())
    dt = scenario.integration.dt
    recorder = Recorder(round(scenario.integration.record_dt / dt)) if record else None
    start = time.perf_counter()
    error = None
    interrupted = False
    stats = None
    try:
        stats = run_loop(scenario, physics, loop, recorder=recorder, progress=progress)
    except SimulationDiverged as exc:
        error = str(exc)
    except KeyboardInterrupt:
        interrupted = True
    wall = time.perf_counter() - start
    trajectory = recorder.arrays(0) if recorder else {}
    summary = summarize(scenario, backend, loop, physics, trajectory, stats, wall)
    if error:
        summary["error"] = error
    if interrupted:
        summary["interrupted"] = True
    return RunResult(scenario=scenario, backend=backend, summary=summary,
                     trajectory=trajectory, error=error, interrupted=interrupted, loop=loop)


def summarize(scenario: Scenario, backend: str, loop: ClosedLoop, physics: Physics,
              trajectory: dict[str, np.ndarray], stats: RunStats | None,
              wall_time: float, worm: int = 0) -> dict[str, Any]:
    """The summary.json fields of worm ``worm``."""
    x0 = loop.initial_positions()[worm]
    x = physics.x[worm]
    if stats is None and trajectory.get("spike_force") is not None and len(trajectory["t"]):
        max_spike = float(np.max(trajectory["spike_force"]))
        max_u = float(np.max(np.abs(trajectory["actuator_force"])))
        gain_max = float(np.max(trajectory["gain"]))
        t_end = float(trajectory["t"][-1])
    elif stats is not None:
        max_spike = float(stats.max_spike_force[worm])
        max_u = float(stats.max_abs_actuator_force[worm])
        gain_max = float(stats.gain_max[worm])
        t_end = stats.t
    else:
        max_spike = max_u = gain_max = float("nan")
        t_end = 0.0
    return {
        "name": scenario.name,
        "backend": backend,
        "t_end": t_end,
        "head_distance": float(x[0] - x0[0]),
        "mean_distance": float(np.mean(x) - np.mean(x0)),
        "max_spike_force": max_spike,
        "max_abs_actuator_force": max_u,
        "gain_final": float(loop.gain[worm]),
        "gain_max": gain_max,
        "gait_changes": loop.gait_changes[worm],
        "slope_changes": loop.slope_changes[worm],
        "wall_time_s": wall_time,
        "scenario": to_dict(scenario),
    }


def _atomic_write(path: Path, write: Callable[[Any], None], mode: str = "wb") -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, mode) as handle:
            write(handle)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_outputs(result: RunResult, out_dir: str | os.PathLike) -> dict[str, Path]:
    """Write ``summary.json`` and ``trajectory.npz`` atomically into ``out_dir``."""
    out = Path(out_dir)
    summary_path = out / "summary.json"
    trajectory_path = out / "trajectory.npz"
    _atomic_write(trajectory_path, lambda f: np.savez_compressed(f, **result.trajectory))
    text = json.dumps(result.summary, indent=2, allow_nan=True)
    _atomic_write(summary_path, lambda f: f.write(text + "\n"), mode="w")
    return {"summary": summary_path, "trajectory": trajectory_path}
