"""The results of a run: its maxima, its summary and trajectory, and their files."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from mjworm.core.loop import ClosedLoop, Maxima, Physics
from mjworm.core.params import Scenario
from mjworm.sim.files import atomic_write
from mjworm.sim.scenario import to_dict


@dataclass
class RunStats:
    """The largest loads over every integration step, per worm, and how far the run got."""

    maxima: Maxima
    steps: int = 0
    t: float = 0.0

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


def write_outputs(result: RunResult, out_dir: str | os.PathLike) -> dict[str, Path]:
    """Write ``summary.json`` and ``trajectory.npz`` atomically into ``out_dir``."""
    out = Path(out_dir)
    summary_path = out / "summary.json"
    trajectory_path = out / "trajectory.npz"
    atomic_write(trajectory_path, lambda f: np.savez_compressed(f, **result.trajectory))
    text = json.dumps(result.summary, indent=2, allow_nan=True)
    atomic_write(summary_path, lambda f: f.write(text + "\n"), mode="w")
    return {"summary": summary_path, "trajectory": trajectory_path}
