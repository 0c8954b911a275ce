"""Figures of a run like the paper's Figs. 5-12, as PNG files (matplotlib, Agg canvas).

:func:`plot_run` draws a :class:`~mjworm.sim.run.RunResult`; :func:`plot_saved` re-draws a
finished run from its ``summary.json`` and ``trajectory.npz``
(``mjworm plot RUN_DIR``). Every figure marks the slope changes with vertical red
lines. The figures, one file each:

- ``gait_frequency.png``: gait a(t) and frequency f(t), with f_max(a(t)) of eq. 12 (Figs. 7a, 9a);
- ``gain_error.png``: gain k(t), and the error norm ||e(t)|| with the lambda tube (Fig. 5b);
- ``positions.png``: positions x_i(t) (Fig. 5c);
- ``velocities.png``: velocities v_i(t) (Fig. 6a);
- ``spike_forces.png``: spike forces F_Z,i(t) with F_Z,max (Fig. 6b), one panel per point
  x_0 (head) ... x_{N-1} (tail) on a shared time axis and force scale, so that the points
  can be told apart (for N > 12 each panel holds a group of neighbouring points);
- ``actuator_forces.png``: actuator forces u_j(t) with +-u_max and the saturation (Fig. 6c).

A planar run (``worm.body = "planar"``, chosen by the scenario's body) has its own figures
(:data:`PLANAR_FIGURES`):

- ``planar_path.png``: the paths of the centre of mass and of the head in the ramp's plane
  (equal axes), with the body's outline at a few instants;
- ``planar_curvature.png``: the curvature theta_i / l0 (1/m) along the body over time, a
  kymograph (time across, arc coordinate s = i/(N-1) up, 0 at the head);
- ``planar_speed.png``: the centre of mass's forward and lateral speed (along the initial
  heading and across it, to the left), as sampled and averaged over one period, with the
  summary's ``forward_speed`` over its window.

The trajectory is sampled every ``record_dt``; the maxima in the titles are the summary's,
taken over every integration step.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib import colormaps
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from mjworm.core import gait as gaits
from mjworm.core.bodies.planar import planar_frequency
from mjworm.core.geometry import centre_of_mass, heading_frame
from mjworm.core.params import Scenario
from mjworm.sim.files import atomic_write
from mjworm.sim.results import read_run

#: The files :func:`plot_run` writes for the line worm, in order.
FIGURES = ("gait_frequency.png", "gain_error.png", "positions.png", "velocities.png",
           "spike_forces.png", "actuator_forces.png")
#: The files :func:`plot_run` writes for a planar body, in order.
PLANAR_FIGURES = ("planar_path.png", "planar_curvature.png", "planar_speed.png")
#: Body outlines drawn on the path figure.
OUTLINES = 6
DPI = 120
SIZE = (8.0, 4.2)  # inches
FACET_HEIGHT = 0.62  # inches per panel of the faceted spike forces
MAX_FACETS = 12  # panels of the faceted figure at most; more points share panels
SLOPE_COLOR = "red"


#: The most samples a figure draws (a longer run is drawn from every k-th sample): about
#: 2000 s at the default record_dt; the paper's Examples stay far below it.
MAX_PLOT_SAMPLES = 200_000


def figure_names(scenario: Scenario) -> tuple[str, ...]:
    """The files :func:`plot_arrays` writes for the scenario's body."""
    return PLANAR_FIGURES if scenario.worm.body == "planar" else FIGURES


def plot_run(result: Any, out_dir: str | os.PathLike) -> list[Path]:
    """Write the figures of a finished run into ``out_dir``; returns their paths."""
    return plot_arrays(result.trajectory, result.summary, result.scenario, out_dir)


def plot_saved(run_dir: str | os.PathLike, out_dir: str | os.PathLike | None = None
               ) -> list[Path]:
    """Re-draw a run from ``run_dir/summary.json`` and ``trajectory.npz`` (into ``run_dir``)."""
    run = Path(run_dir)
    summary, trajectory, scenario = read_run(run)  # each file checked (UsageError if bad)
    return plot_arrays(trajectory, summary, scenario, run if out_dir is None else out_dir)


def plot_arrays(trajectory: dict[str, np.ndarray], summary: dict[str, Any],
                scenario: Scenario, out_dir: str | os.PathLike) -> list[Path]:
    """Write the figures from trajectory arrays (the trajectory.npz fields) and a summary:
    those of :func:`figure_names` for the scenario's body.

    A trajectory of more than :data:`MAX_PLOT_SAMPLES` samples is drawn from every k-th
    sample (and the last), so that a long run's figures fit in memory.
    """
    samples = len(trajectory["t"])
    if samples > MAX_PLOT_SAMPLES:
        rows = np.unique(np.append(np.arange(0, samples, -(-samples // MAX_PLOT_SAMPLES)),
                                   samples - 1))
        trajectory = {key: np.asarray(value[rows]) for key, value in trajectory.items()}
    t = np.asarray(trajectory["t"], dtype=float)
    if t.size == 0:
        raise ValueError("the run recorded no samples: nothing to plot (was record=False?)")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    title = f"{summary.get('name', scenario.name)} [{summary.get('backend', '?')}]"
    if scenario.worm.body == "planar":
        return _planar_figures(t, trajectory, summary, scenario, title, out)
    slope_changes = summary.get("slope_changes", [])
    drawers = (_gait_frequency, _gain_error, _positions, _velocities, _spike_forces,
               _actuator_forces)
    paths = []
    for name, draw in zip(FIGURES, drawers, strict=True):
        if draw is _spike_forces:
            figure, panels = _spike_force_facets(t, trajectory, summary, scenario, title)
        else:
            figure = Figure(figsize=SIZE, dpi=DPI, layout="constrained")
            axes = figure.add_subplot()
            draw(axes, t, trajectory, summary, scenario)
            axes.set_title(f"{title}: {axes.get_title()}", fontsize=10)
            panels = [axes]
        FigureCanvasAgg(figure)
        for axes in panels:
            _mark_slope_changes(axes, slope_changes)
            axes.set_xlim(t[0], t[-1])
            axes.grid(True, alpha=0.3)
        panels[-1].set_xlabel("time t [s]")
        path = out / name
        atomic_write(path, lambda f, figure=figure: figure.savefig(f, format="png"))
        paths.append(path)
    return paths


def _mark_slope_changes(axes: Axes, changes: Sequence[dict]) -> None:
    for change in changes:
        axes.axvline(change["t"], color=SLOPE_COLOR, linewidth=1.2)
        axes.annotate(f"{change['slope_deg']:g}°", (change["t"], 0.0),
                      xycoords=("data", "axes fraction"), xytext=(3, 4),
                      textcoords="offset points", color=SLOPE_COLOR, fontsize=8)


def _lines(axes: Axes, t: np.ndarray, values: np.ndarray, symbol: str, first: int) -> None:
    """One line per column of ``values`` (T, K), coloured along the worm."""
    values = np.asarray(values, dtype=float).reshape(len(t), -1)
    count = values.shape[1]
    colors = _colors(count)
    for k in range(count):
        axes.plot(t, values[:, k], color=colors[k], linewidth=0.8,
                  label=f"${symbol}_{{{k + first}}}$")
    axes.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=7, frameon=False)


def _colors(count: int) -> list:
    cmap = colormaps["viridis"]
    return [cmap(k / max(count - 1, 1) * 0.9) for k in range(count)]


def _f_max_curve(a: np.ndarray, slope_deg: np.ndarray, scenario: Scenario) -> np.ndarray:
    """Hz, f_max(a(t)) of eq. 12 on the slope of each sample (NaN where there is none)."""
    n, worm = scenario.worm.n, scenario.worm
    curve = np.full(len(a), np.nan)
    for k, (gait_a, slope) in enumerate(zip(a, slope_deg, strict=True)):
        radians = math.radians(float(slope))
        if 1 <= gait_a < n and math.sin(radians) > 0:
            curve[k] = gaits.f_max(n, int(gait_a), scenario.gait.epsilon, worm.rest_length,
                                   radians, scenario.ramp.gravity)
    return curve


def _gait_frequency(axes: Axes, t, trajectory, summary, scenario) -> None:
    a = np.asarray(trajectory["gait_a"]).reshape(-1)
    frequency = np.asarray(trajectory["frequency"], dtype=float).reshape(-1)
    axes.step(t, a, where="post", color="black", linewidth=1.2, label="gait a")
    axes.set_ylabel("active spikes a")
    n = scenario.worm.n
    axes.set_ylim(0.5, n - 0.5)
    axes.set_yticks(range(1, n))
    right = axes.twinx()
    right.plot(t, frequency, color="tab:blue", linewidth=1.0, label="f")
    if scenario.gait.reference == "wave":
        right.plot(t, _f_max_curve(a, trajectory["slope_deg"], scenario), color="tab:blue",
                   linewidth=0.8, linestyle=":", label="f_max(a)")
    right.set_ylabel("frequency f [Hz]", color="tab:blue")
    right.set_ylim(bottom=0.0)
    shifts = len(summary.get("gait_changes", [])) - 1
    handles = axes.get_legend_handles_labels()[0] + right.get_legend_handles_labels()[0]
    axes.legend(handles=handles, loc="upper right", fontsize=8)
    axes.set_title(f"gait and frequency, {max(shifts, 0)} shifts")


def _gain_error(axes: Axes, t, trajectory, summary, scenario) -> None:
    axes.plot(t, trajectory["gain"], color="black", linewidth=1.0, label="k")
    axes.set_ylabel("gain k [N/m]")
    right = axes.twinx()
    lam = scenario.controller.lam
    right.plot(t, trajectory["error_norm"], color="tab:orange", linewidth=0.8, label="||e||")
    right.axhspan(0.0, lam, color="tab:green", alpha=0.15, label=f"λ tube ({lam:g} m)")
    right.axhline(lam, color="tab:green", linewidth=0.8)
    right.set_ylabel("error norm ||e|| [m]", color="tab:orange")
    right.set_ylim(bottom=0.0)
    handles = axes.get_legend_handles_labels()[0] + right.get_legend_handles_labels()[0]
    axes.legend(handles=handles, loc="upper right", fontsize=8)
    axes.set_title(f"gain and error, k_max = {summary.get('gain_max', float('nan')):.0f} N/m")


def _positions(axes: Axes, t, trajectory, summary, scenario) -> None:
    _lines(axes, t, trajectory["x"], "x", 0)
    axes.set_ylabel("position x_i [m]")
    axes.set_title(f"positions, head {summary.get('head_distance', float('nan')):.2f} m")


def _velocities(axes: Axes, t, trajectory, summary, scenario) -> None:
    _lines(axes, t, trajectory["v"], "v", 0)
    axes.set_ylabel("velocity v_i [m/s]")
    axes.set_title("velocities")


def _spike_forces(axes: Axes, t, trajectory, summary, scenario) -> None:
    """Stands for the faceted figure (:func:`_spike_force_facets`) in the list of drawers."""
    raise NotImplementedError


def facet_groups(n: int, most: int = MAX_FACETS) -> list[list[int]]:
    """The points of each panel of the faceted spike forces: one each up to ``most`` points,
    else neighbouring points in ``most`` groups at most (as equal as they come)."""
    if n <= most:
        return [[i] for i in range(n)]
    return [list(group) for group in np.array_split(np.arange(n), most)]


def _spike_force_facets(t, trajectory, summary, scenario, title: str
                        ) -> tuple[Figure, list[Axes]]:
    """The spike forces, one panel per point (or group of points), shared axes."""
    forces = np.asarray(trajectory["spike_force"], dtype=float).reshape(len(t), -1)
    n = forces.shape[1]
    groups = facet_groups(n)
    colors = _colors(n)
    figure = Figure(figsize=(SIZE[0], 1.3 + FACET_HEIGHT * len(groups)), dpi=DPI,
                    layout="constrained")
    panels = list(np.atleast_1d(figure.subplots(len(groups), 1, sharex=True, sharey=True)))
    limit = scenario.transition.spike_force_max
    for axes, group in zip(panels, groups, strict=True):
        for i in group:
            axes.plot(t, forces[:, i], color=colors[i], linewidth=0.8, label=f"$x_{{{i}}}$")
        axes.axhline(limit, color="black", linestyle="--", linewidth=0.8)
        name = f"$x_{{{group[0]}}}$" if len(group) == 1 else \
            f"$x_{{{group[0]}}}$–$x_{{{group[-1]}}}$"
        axes.set_ylabel(name, rotation=0, ha="right", va="center", fontsize=9)
        axes.tick_params(labelsize=7)
        axes.set_ylim(bottom=min(0.0, float(np.nanmin(forces, initial=0.0))))
    panels[0].annotate(f"F_Z,max = {limit:g} N (dashed)", (1.0, 1.0),
                       xycoords="axes fraction", xytext=(-4, 2), textcoords="offset points",
                       ha="right", va="bottom", fontsize=8)
    figure.suptitle(f"{title}: spike forces F_Z,i [N] of each point, max "
                    f"{summary.get('max_spike_force', float('nan')):.1f} N", fontsize=10)
    return figure, panels


def _actuator_forces(axes: Axes, t, trajectory, summary, scenario) -> None:
    _lines(axes, t, trajectory["actuator_force"], "u", 1)
    tp = scenario.transition
    for sign in (1.0, -1.0):
        axes.axhline(sign * tp.actuator_force_max, color="black", linestyle="--", linewidth=1.0)
        if tp.actuator_limit is not None:
            axes.axhline(sign * tp.actuator_saturation, color="tab:red", linestyle=":",
                         linewidth=1.0)
    label = f"u_max = {tp.actuator_force_max:g} N"
    if tp.actuator_limit is not None:
        label += f", saturation {tp.actuator_limit:g} u_max = {tp.actuator_saturation:g} N"
    axes.annotate(label, (t[0], tp.actuator_force_max), xytext=(4, 3),
                  textcoords="offset points", fontsize=8)
    axes.set_ylabel("actuator force u_j [N]")
    axes.set_title("actuator forces, max |u| "
                   f"{summary.get('max_abs_actuator_force', float('nan')):.1f} N")


# --- the planar body -------------------------------------------------------------------------

def _planar_figures(t: np.ndarray, trajectory: dict[str, np.ndarray], summary: dict[str, Any],
                    scenario: Scenario, title: str, out: Path) -> list[Path]:
    """Write :data:`PLANAR_FIGURES`; returns their paths."""
    drawers = (_planar_path, _planar_curvature, _planar_speed)
    paths = []
    for name, draw in zip(PLANAR_FIGURES, drawers, strict=True):
        figure = Figure(figsize=SIZE, dpi=DPI, layout="constrained")
        axes = figure.add_subplot()
        draw(figure, axes, t, trajectory, summary, scenario)
        axes.set_title(f"{title}: {axes.get_title()}", fontsize=10)
        FigureCanvasAgg(figure)
        path = out / name
        atomic_write(path, lambda f, figure=figure: figure.savefig(f, format="png"))
        paths.append(path)
    return paths


def outline_times(t: np.ndarray, count: int = OUTLINES) -> np.ndarray:
    """Sample indices of ``count`` instants spread evenly over the run, first and last."""
    return np.unique(np.searchsorted(t, np.linspace(t[0], t[-1], count)).clip(0, len(t) - 1))


def _planar_path(figure: Figure, axes: Axes, t, trajectory, summary, scenario) -> None:
    x = np.asarray(trajectory["x"], dtype=float).reshape(len(t), scenario.worm.n, 2)
    com = centre_of_mass(x)
    rows = outline_times(t)
    colors = _colors(len(rows))
    for colour, i in zip(colors, rows, strict=True):
        axes.plot(x[i, :, 0], x[i, :, 1], color=colour, linewidth=2.0, alpha=0.85,
                  solid_capstyle="round", label=f"body at t = {t[i]:.1f} s")
        axes.plot(x[i, 0, 0], x[i, 0, 1], "o", color=colour, markersize=4)
    axes.plot(x[:, 0, 0], x[:, 0, 1], color="tab:red", linewidth=0.6, alpha=0.8,
              label="head $x_0$")
    axes.plot(com[:, 0], com[:, 1], color="black", linewidth=1.4, label="centre of mass")
    axes.set_aspect("equal", adjustable="datalim")
    axes.set_xlabel("x (up the slope) [m]")
    axes.set_ylabel("y (across) [m]")
    axes.grid(True, alpha=0.3)
    axes.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=7, frameon=False)
    axes.set_title(f"path, {summary.get('mean_distance', float('nan')):.3f} m forward, "
                   f"{summary.get('lateral_distance', float('nan')):.3f} m across")


def _planar_curvature(figure: Figure, axes: Axes, t, trajectory, summary, scenario) -> None:
    worm = scenario.worm
    theta = np.asarray(trajectory["bending_angle"], dtype=float).reshape(len(t), worm.n - 2)
    curvature = theta / worm.rest_length
    s = np.arange(1, worm.n - 1) / (worm.n - 1)
    ds = 1.0 / (worm.n - 1)
    limit = float(np.nanmax(np.abs(curvature), initial=0.0)) or 1.0
    image = axes.imshow(curvature.T, aspect="auto", origin="lower", cmap="RdBu_r",
                        vmin=-limit, vmax=limit, interpolation="nearest",
                        extent=(float(t[0]), float(t[-1]), s[0] - ds / 2, s[-1] + ds / 2))
    bar = figure.colorbar(image, ax=axes, pad=0.01)
    bar.set_label("curvature θ_i / l0 [1/m] (> 0 turns left)", fontsize=8)
    axes.set_xlim(t[0], t[-1])
    axes.set_ylim(0.0, 1.0)
    axes.set_xlabel("time t [s]")
    axes.set_ylabel("arc coordinate s = i/(N-1)\n(0 head, 1 tail)")
    axes.set_title(f"curvature along the body, max |κ| {limit:.1f} 1/m")


def com_speeds(t: np.ndarray, x: np.ndarray, v: np.ndarray, period: float
               ) -> tuple[np.ndarray, np.ndarray]:
    """m/s, the centre of mass's velocity (C, 2) as sampled and averaged over the ``period``
    before each sample (NaN in the first period), both along the initial heading and across
    it (to the left): columns forward, lateral."""
    forward, left = heading_frame(x[0])
    frame = np.stack([forward, left], axis=1)
    sampled = centre_of_mass(v) @ frame
    com = centre_of_mass(x) @ frame
    averaged = np.full_like(sampled, np.nan)
    late = t >= t[0] + period * (1 - 1e-9)
    if late.any():
        before = np.stack([np.interp(t[late] - period, t, com[:, k]) for k in range(2)], axis=1)
        averaged[late] = (com[late] - before) / period
    return sampled, averaged


def _planar_speed(figure: Figure, axes: Axes, t, trajectory, summary, scenario) -> None:
    n = scenario.worm.n
    x = np.asarray(trajectory["x"], dtype=float).reshape(len(t), n, 2)
    v = np.asarray(trajectory["v"], dtype=float).reshape(len(t), n, 2)
    period = 1.0 / planar_frequency(scenario)
    sampled, averaged = com_speeds(t, x, v, period)
    for k, (name, colour) in enumerate((("forward", "tab:blue"), ("lateral", "tab:orange"))):
        axes.plot(t, sampled[:, k], color=colour, linewidth=0.6, alpha=0.45,
                  label=f"{name}, sampled")
        axes.plot(t, averaged[:, k], color=colour, linewidth=1.6,
                  label=f"{name}, mean over one period ({period:g} s)")
    window = summary.get("speed_window_s")
    speed = summary.get("forward_speed")
    if window and speed is not None and math.isfinite(speed):
        axes.hlines(speed, window[0], window[1], color="black", linestyle="--", linewidth=1.0,
                    label=f"forward_speed {speed:.4g} m/s")
    axes.axhline(0.0, color="grey", linewidth=0.6)
    axes.set_xlim(t[0], t[-1])
    axes.set_xlabel("time t [s]")
    axes.set_ylabel("centre-of-mass speed [m/s]")
    axes.grid(True, alpha=0.3)
    axes.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=7, frameon=False)
    lateral = summary.get("lateral_speed", float("nan"))
    axes.set_title(f"speed of the centre of mass, {speed if speed is not None else math.nan:.4f}"
                   f" m/s forward, {lateral:.4f} across")
