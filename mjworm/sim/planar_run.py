"""Running a planar scenario (``worm.body = "planar"``) on an engine: the stretches of the
compiled planar loop, the record columns, and the summary with the snake's speeds.

:func:`mjworm.sim.run.simulate` hands a planar scenario to :func:`simulate_planar`; the result
is the same :class:`mjworm.sim.results.RunResult` with the planar trajectory
(:data:`mjworm.core.planar_loop.PLANAR_SAMPLE_FIELDS`, positions ``x`` as (C, N, 2)).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from mjworm.core.loop import StopReason
from mjworm.core.params import Scenario
from mjworm.core.planar_loop import PlanarLoop, PlanarPhysics, straight_positions
from mjworm.errors import SimulationDiverged
from mjworm.sim.results import RunResult
from mjworm.sim.scenario import step_count, to_dict

#: Full periods at the end of a run over which the summary's speeds are measured.
SPEED_PERIODS = 5
#: Steps of one compiled stretch between progress reports and Ctrl-C checks.
STRETCH_STEPS = 20_000


def make_planar_physics(scenario: Scenario, backend: str, x0: np.ndarray) -> PlanarPhysics:
    """The planar physics of ``backend`` ("ode" or "mujoco") for chains starting at x0."""
    if backend == "ode":
        from mjworm.engines.ode_planar import PlanarOdePhysics

        return PlanarOdePhysics(scenario, x0=x0)
    if backend == "mujoco":
        from mjworm.engines.mujoco.planar import PlanarMujocoPhysics

        return PlanarMujocoPhysics(scenario, x0=x0)
    raise ValueError(f"backend = {backend!r}: must be one of mujoco, ode")


def planar_max_gain(scenario: Scenario) -> float:
    """N/m, the largest gain k at which the planar chain's explicit step stays stable: the
    bending joints' fastest mode with the controller's stiffness ``k l0^2`` added
    (``16 (k_b + k l0^2) / (m l0^2) < (2 / dt)^2``), the links' with ``k`` added
    (``4 (c + k) / m < (2 / dt)^2``) and the controller's damping ``k kappa`` (``16 k kappa / m
    < 2 / dt``)."""
    worm, dt = scenario.worm, scenario.integration.dt
    l0, m = worm.rest_length, worm.mass
    bending = m / (4.0 * dt * dt) - worm.bending_stiffness / (l0 * l0)
    axial = m / (dt * dt) - worm.stiffness
    damping = m / (8.0 * dt * scenario.controller.kappa)
    return max(0.0, min(bending, axial, damping))


def planar_frequency(scenario: Scenario) -> float:
    """Hz, the frequency of a planar scenario's gait: its bending wave's, or the rest-move
    wave's at the start."""
    return float(PlanarLoop(scenario).frequency)


def check_stretch(t: float, reason: StopReason, loop: PlanarLoop,
                  physics: PlanarPhysics) -> None:
    """After a stretch of the planar loop that ended at ``t``: the engine's fault, a state or
    gain that is not finite, or (with the tracker) a gain past :func:`planar_max_gain`,
    each raised as :class:`SimulationDiverged`; the runner and the live viewer call it."""
    if reason == StopReason.FAULT:
        physics.raise_fault(t)
    if not (np.all(np.isfinite(physics.x)) and np.all(np.isfinite(physics.v))
            and np.all(np.isfinite(loop.tracker.gain))):
        raise SimulationDiverged(t, "the planar state is not finite")
    if not loop.controlled:
        return
    gain, limit = float(np.max(loop.tracker.gain)), planar_max_gain(loop.scenario)
    if gain > limit:
        raise SimulationDiverged(
            t, f"the gain k = {gain:.4g} N/m passed the explicit step's stable limit "
            f"{limit:.4g} N/m (mjworm.sim.planar_run.planar_max_gain); take a smaller "
            "integration.dt or controller.kappa")


def centre_of_mass(x: np.ndarray) -> np.ndarray:
    """m, the centre of mass of equal point masses, (..., 2) from positions (..., N, 2)."""
    return np.mean(x, axis=-2)


def heading_frame(x0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The unit vectors of a chain's initial heading (tail to head) and across it (to its
    left), from its initial positions (N, 2)."""
    forward = x0[0] - x0[-1]
    forward = forward / np.linalg.norm(forward)
    return forward, np.array([-forward[1], forward[0]])


def speed_window(duration: float, frequency: float,
                 periods: int = SPEED_PERIODS) -> tuple[float, float]:
    """s, (start, end) of the last ``periods`` full periods of a run of ``duration``; from 0
    if the run is shorter."""
    period = 1.0 / frequency
    end = math.floor(duration / period + 1e-9) * period
    return max(0.0, end - periods * period), end


def speeds_between(start: float, end: float, com_start: np.ndarray, com_end: np.ndarray,
                   x0: np.ndarray) -> dict[str, Any]:
    """m/s, ``forward_speed`` and ``lateral_speed``: the centre of mass's displacement from
    ``com_start`` (at ``start``, s) to ``com_end`` (at ``end``) divided by ``end - start``,
    along the chain's initial heading and across it (to the left), from its initial positions
    x0 (N, 2); NaN for an empty window."""
    if not end > start:
        return {"forward_speed": math.nan, "lateral_speed": math.nan,
                "speed_window_s": [float(start), float(end)]}
    forward, left = heading_frame(x0)
    displacement = np.asarray(com_end) - np.asarray(com_start)
    return {"forward_speed": float(displacement @ forward / (end - start)),
            "lateral_speed": float(displacement @ left / (end - start)),
            "speed_window_s": [float(start), float(end)]}


def planar_speeds(t: np.ndarray, x: np.ndarray, frequency: float,
                  periods: int = SPEED_PERIODS) -> dict[str, Any]:
    """:func:`speeds_between` over the last ``periods`` full periods of samples (t (C,),
    x (C, N, 2)), the centre of mass interpolated at the window's ends."""
    start, end = speed_window(float(t[-1]), frequency, periods)
    com = centre_of_mass(x)
    at = [np.array([np.interp(s, t, com[:, k]) for k in range(2)]) for s in (start, end)]
    return speeds_between(start, end, at[0], at[1], x[0])


def simulate_planar(scenario: Scenario, backend: str = "ode", *,
                    progress: Callable[[float], None] | None = None,
                    record: bool = True) -> RunResult:
    """Run one planar chain for the scenario's duration; its summary and trajectory."""
    steps = step_count(scenario)
    loop = PlanarLoop(scenario)
    x0 = straight_positions(scenario)
    physics = make_planar_physics(scenario, backend, x0)
    record_every = scenario.integration.record_every if record else 0
    rows = 2 + (steps // record_every if record_every else 0)  # t = 0, every sample, the end
    samples = loop.new_samples(rows)
    loop.sample(0.0, physics, samples)
    error, interrupted = None, False
    step = 0
    # the speed window's ends as steps: each stretch stops there, and the centre of mass is
    # taken (with or without a recording)
    window = speed_window(scenario.duration, loop.frequency)
    marks = [round(bound / loop.dt) for bound in window]
    com_at: dict[int, np.ndarray] = {}
    if marks[0] == 0:
        com_at[0] = centre_of_mass(physics.x[0])
    start = time.perf_counter()
    try:
        while step < steps:
            stop = min([steps, step + STRETCH_STEPS] + [m for m in marks if m > step])
            step, reason = loop.advance(physics, step, stop, record_every, samples)
            check_stretch(step * loop.dt, reason, loop, physics)
            if step in marks:
                com_at[step] = centre_of_mass(physics.x[0])
            if progress is not None:
                progress(step * loop.dt)
    except SimulationDiverged as exc:
        error = str(exc)
    except KeyboardInterrupt:
        interrupted = True
    wall = time.perf_counter() - start
    if record_every and samples.t[samples.count[0] - 1] != step * loop.dt:
        loop.sample(step * loop.dt, physics, samples)  # the final state, always
    count = int(samples.count[0])
    trajectory = {name: np.array(getattr(samples, name)[:count][:, 0])
                  if name != "t" else np.array(samples.t[:count])
                  for name in samples._fields if name != "count"}
    if not record_every:
        trajectory = {}
    if all(m in com_at for m in marks):
        speeds = speeds_between(*window, com_at[marks[0]], com_at[marks[1]], x0[0])
    else:  # stopped before the window's end
        speeds = speeds_between(window[0], window[0], x0[0], x0[0], x0[0])
    summary = planar_summary(scenario, backend, loop, physics, step * loop.dt, trajectory,
                             x0[0], speeds, wall)
    if error:
        summary["error"] = error
    if interrupted:
        summary["interrupted"] = True
    return RunResult(scenario=scenario, backend=backend, summary=summary,
                     trajectory=trajectory, error=error, interrupted=interrupted)


def planar_summary(scenario: Scenario, backend: str, loop: PlanarLoop,
                   physics: PlanarPhysics, t_end: float, trajectory: dict[str, np.ndarray],
                   x0: np.ndarray, speeds: dict[str, Any], wall_time: float) -> dict[str, Any]:
    """The summary.json fields of a planar run, with its speeds (:func:`speeds_between`)."""
    x = physics.x[0]
    forward, left = heading_frame(x0)
    com = centre_of_mass(x) - centre_of_mass(x0)
    summary: dict[str, Any] = {
        "name": scenario.name,
        "backend": backend,
        "body": "planar",
        "t_end": float(t_end),
        "head_distance": float((x[0] - x0[0]) @ forward),
        "mean_distance": float(com @ forward),
        "lateral_distance": float(com @ left),
    }
    summary.update(speeds)
    summary.update({
        "max_abs_actuator_force": float(np.max(np.abs(trajectory["axial_force"])))
        if trajectory else 0.0,
        "max_abs_bending_torque": float(np.max(np.abs(trajectory["bending_torque"])))
        if trajectory else 0.0,
        "gain_final": float(loop.tracker.gain[0]),
        "gain_max": float(np.max(trajectory["gain"])) if trajectory else
        float(loop.tracker.gain[0]),
        "wall_time_s": wall_time,
        "scenario": to_dict(scenario),
    })
    return summary
