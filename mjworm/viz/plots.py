"""Figures of a run like the paper's Figs. 5-12, as PNG files (matplotlib, Agg canvas).

:func:`plot_run` draws a :class:`~mjworm.sim.run.RunResult`; :func:`plot_saved` re-draws a
finished run from its ``summary.json`` and ``trajectory.npz``
(``mjworm plot RUN_DIR``); :func:`draw_figures` returns the figures without writing them.
Every figure marks the slope changes with vertical red lines, and every axis holds its data
and its limit lines. The figures, one file each:

- ``gait_frequency.png``: the gait a(t) above; below, the frequency f(t) as the range it
  takes over a period either side (shaded between its least and largest value: f itself
  would be a comb where it swings every period, and is one line where it is held), and
  f_max(a(t)) of eq. 12 dashed on top (Figs. 7a, 9a);
- ``gain_error.png``: gain k(t), and the error norm ||e(t)|| with the lambda tube (Fig. 5b);
- ``positions.png``: positions x_i(t) (Fig. 5c);
- ``velocities.png``: velocities v_i(t) (Fig. 6a), one panel per point;
- ``spike_forces.png``: the ground forces of the points, one panel per point x_0 (head) ...
  x_{N-1} (tail) on a shared time axis and force scale (for N > 12 each panel holds a group
  of neighbouring points). On spikes they are the spike forces F_Z,i with F_Z,max (Fig. 6b);
  on a friction ground the holding (friction) forces R_i, with the static limits
  mu_sb m g cos(alpha) and -mu_sf m g cos(alpha) of the slope at each instant;
- ``actuator_forces.png``: actuator forces u_j(t), one panel per link, with +-u_max and the
  saturation (Fig. 6c).

The figures of a run are those its body's scene names (:func:`figure_names`,
:mod:`mjworm.viz.scenes`), each drawn by the function :func:`drawers` gives for its file. A
planar run (``worm.body = "planar"``) has these (:data:`PLANAR_FIGURES`):

- ``planar_path.png``: the paths of the centre of mass and of the head in the ramp's plane
  (equal axes), with the body's outline at a few instants;
- ``planar_curvature.png``: the curvature theta_i / l0 (1/m) along the body over time, a
  kymograph (time across, arc coordinate s = i/(N-1) up, 0 at the head);
- ``planar_speed.png``: the centre of mass's forward and lateral speed (along the initial
  heading and across it, > 0 to the left), as sampled and averaged over one period, with the
  summary's ``forward_speed`` over its window.

The trajectory is sampled every ``record_dt``; the maxima in the titles are the summary's,
taken over every integration step (the force scales reach them).
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib import colormaps
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from mjworm.core import gait as gaits
from mjworm.core.bodies.planar import planar_frequency
from mjworm.core.geometry import centre_of_mass
from mjworm.core.params import Scenario
from mjworm.sim.files import atomic_write
from mjworm.sim.results import read_run
from mjworm.viz import scenes
from mjworm.viz.scenes import line, planar
from mjworm.viz.scenes.planar import heading_basis
from mjworm.viz.words import ACROSS_SIGN, on_friction

#: The files :func:`plot_run` writes for the line worm, in order (its scene's).
FIGURES = line.FIGURES
#: The files :func:`plot_run` writes for a planar body, in order (its scene's).
PLANAR_FIGURES = planar.FIGURES
#: Body outlines drawn on the path figure.
OUTLINES = 6
DPI = 120
SIZE = (8.0, 4.2)  # inches
FACET_HEIGHT = 0.62  # inches per panel of a faceted figure (one panel per point)
MAX_FACETS = 12  # panels of a faceted figure at most; more points share panels
SLOPE_COLOR = "red"
#: Share of a faceted figure's value range left free above and below its data and limits.
MARGIN = 0.05


#: The most samples a figure draws (a longer run is drawn from every k-th sample): about
#: 2000 s at the default record_dt; the paper's Examples stay far below it.
MAX_PLOT_SAMPLES = 200_000


def figure_names(scenario: Scenario) -> tuple[str, ...]:
    """The files :func:`plot_arrays` writes for the scenario's body (its scene's)."""
    return scenes.of(scenario).figures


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
    those of :func:`figure_names` for the scenario's body (:func:`draw_figures`)."""
    figures = draw_figures(trajectory, summary, scenario)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, figure in figures.items():
        path = out / name
        atomic_write(path, lambda f, figure=figure: figure.savefig(f, format="png"))
        paths.append(path)
    return paths


def draw_figures(trajectory: dict[str, np.ndarray], summary: dict[str, Any],
                 scenario: Scenario) -> dict[str, Figure]:
    """The figures of :func:`figure_names`, drawn on an Agg canvas and not written: file name
    to Figure, in order.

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
    title = f"{summary.get('name', scenario.name)} [{summary.get('backend', '?')}]"
    draw, figures = drawers(), {}
    for name in figure_names(scenario):
        figure, panels = draw[name](t, trajectory, summary, scenario, title)
        FigureCanvasAgg(figure)
        for axes in panels:
            _mark_slope_changes(axes, summary.get("slope_changes", []),
                                named=axes is panels[-1])
            axes.set_xlim(t[0], t[-1])
            axes.grid(True, alpha=0.3)
        if panels:
            panels[-1].set_xlabel("time t [s]")
        figures[name] = figure
    return figures


def _single(title: str, heading: str) -> tuple[Figure, Axes]:
    """A figure of one panel, titled ``title: heading`` above it all (so that a legend
    beside the panel cannot push the title out of the picture)."""
    figure = Figure(figsize=SIZE, dpi=DPI, layout="constrained")
    figure.suptitle(f"{title}: {heading}", fontsize=10)
    return figure, figure.add_subplot()


def _mark_slope_changes(axes: Axes, changes: Sequence[dict], named: bool = True) -> None:
    """A red line at each slope change, with the new slope written beside it if ``named``
    (the bottom panel of a stack only)."""
    for change in changes:
        axes.axvline(change["t"], color=SLOPE_COLOR, linewidth=1.2)
        if named:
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


def period_envelope(t: np.ndarray, frequency: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Hz, the least and the largest frequency within one period either side of each sample
    (1/f, or the time the frequency is held if shorter: the period ends where it changes): a
    band that shows a frequency swinging from period to period without its comb, and that
    stays on a frequency held for many periods."""
    t = np.asarray(t, dtype=float)
    f = np.asarray(frequency, dtype=float)
    if f.size == 0:
        return f.copy(), f.copy()
    starts = np.flatnonzero(np.r_[True, f[1:] != f[:-1]])  # runs of one frequency
    level = f[starts]
    held = np.diff(np.r_[t[starts], t[-1]])  # s, how long each run lasts
    run = np.repeat(np.arange(len(starts)), np.diff(np.r_[starts, len(f)]))
    period = np.minimum(np.divide(1.0, f, out=np.full_like(f, np.inf), where=f > 0),
                        held[run])
    first = np.searchsorted(t[starts], t - period, side="right") - 1
    last = np.searchsorted(t[starts], t + period, side="right") - 1
    first, last = first.clip(0, len(level) - 1), last.clip(0, len(level) - 1)
    return _range_reduce(level, first, last, np.fmin), _range_reduce(level, first, last, np.fmax)


def _range_reduce(values: np.ndarray, first: np.ndarray, last: np.ndarray, op) -> np.ndarray:
    """``op`` (np.fmin or np.fmax) over ``values[first[k]:last[k] + 1]`` for every k, from a
    sparse table (levels of powers of two)."""
    table = [values]
    while 2 ** len(table) <= len(values):
        step, below = 2 ** (len(table) - 1), table[-1]
        table.append(op(below[:-step], below[step:]))
    width = last - first + 1
    level = np.floor(np.log2(width)).astype(int)
    out = np.empty(len(first))
    for k in np.unique(level):
        rows = level == k
        out[rows] = op(table[k][first[rows]], table[k][last[rows] - 2 ** k + 1])
    return out


def gait_axis_label(scenario: Scenario) -> str:
    """The name of the gait number a: the paper's active spikes, or resting points on a
    friction ground (which has no spikes)."""
    return "resting points a" if on_friction(scenario) else "active spikes a"


def _gait_frequency(t, trajectory, summary, scenario, title: str) -> tuple[Figure, list[Axes]]:
    a = np.asarray(trajectory["gait_a"]).reshape(-1)
    frequency = np.asarray(trajectory["frequency"], dtype=float).reshape(-1)
    shifts = max(len(summary.get("gait_changes", [])) - 1, 0)
    figure = Figure(figsize=(SIZE[0], SIZE[1] + 1.4), dpi=DPI, layout="constrained")
    figure.suptitle(f"{title}: gait and frequency, {shifts} shifts", fontsize=10)
    gait, freq = figure.subplots(2, 1, sharex=True, height_ratios=(1, 1.3))
    n = scenario.worm.n
    if scenario.gait.reference == "wave":
        gait.step(t, a, where="post", color="black", linewidth=1.2, label="gait a")
        gait.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=7, frameon=False)
    else:  # the references of eq. 6 make no rest-move gait: there is no a to show
        gait.text(0.5, 0.5, f"{scenario.gait.reference} references (eq. 6): no rest-move gait",
                  transform=gait.transAxes, ha="center", va="center", fontsize=9)
    gait.set_ylabel(gait_axis_label(scenario))
    gait.set_ylim(0.5, n - 0.5)
    gait.set_yticks(range(1, n) if scenario.gait.reference == "wave" else [])
    low, high = period_envelope(t, frequency)
    # f itself would be a comb where it swings every period: its least and largest value
    # over a period either side instead (one line where it is held)
    freq.fill_between(t, low, high, step="post", color="tab:blue", alpha=0.3, linewidth=0,
                      antialiased=False)  # (no seams between the steps)
    freq.step(t, high, where="post", color="tab:blue", linewidth=0.9,
              label="f: its range over a period either side")
    freq.step(t, low, where="post", color="tab:blue", linewidth=0.9, label="_nolegend_")
    top = float(np.nanmax(frequency, initial=0.0))
    if scenario.gait.reference == "wave":
        f_max = _f_max_curve(a, trajectory["slope_deg"], scenario)
        freq.step(t, f_max, where="post", color="black", linewidth=1.4, linestyle="--",
                  zorder=3, label="f_max(a), eq. 12")
        top = max(top, float(np.nanmax(f_max, initial=0.0)))
    freq.set_ylabel("frequency f [Hz]")
    freq.set_ylim(0.0, top * (1 + 2 * MARGIN) or 1.0)
    freq.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=7, frameon=False)
    return figure, [gait, freq]


def _gain_error(t, trajectory, summary, scenario, title: str) -> tuple[Figure, list[Axes]]:
    figure, axes = _single(title, "gain and error, k_max = "
                           f"{summary.get('gain_max', float('nan')):.0f} N/m")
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
    return figure, [axes]


def _positions(t, trajectory, summary, scenario, title: str) -> tuple[Figure, list[Axes]]:
    figure, axes = _single(title, "positions, head "
                           f"{summary.get('head_distance', float('nan')):.2f} m")
    _lines(axes, t, trajectory["x"], "x", 0)
    axes.set_ylabel("position x_i [m]")
    return figure, [axes]


def _velocities(t, trajectory, summary, scenario, title: str) -> tuple[Figure, list[Axes]]:
    values = np.asarray(trajectory["v"], dtype=float).reshape(len(t), -1)
    return _facets(t, values, "v", 0, [], f"{title}: velocities v_i [m/s] of each point")


@dataclass(frozen=True, kw_only=True)
class LimitLine:
    """A limit drawn in every panel of a faceted figure: a constant, or one value per sample
    (a limit that changes with the slope); named in the legend unless ``label`` is empty."""

    value: float | np.ndarray
    label: str
    color: str = "black"
    linestyle: str = "--"


def facet_groups(n: int, most: int = MAX_FACETS) -> list[list[int]]:
    """The points of each panel of a faceted figure: one each up to ``most`` points, else
    neighbouring points in ``most`` groups at most (as equal as they come)."""
    if n <= most:
        return [[i] for i in range(n)]
    return [list(group) for group in np.array_split(np.arange(n), most)]


def value_span(values: np.ndarray, limits: Sequence[LimitLine], extra: Sequence[float] = (),
               margin: float = MARGIN) -> tuple[float, float]:
    """The value axis of a faceted figure: from 0 or the least value to the largest, over the
    data, the finite limit lines and ``extra`` values, widened by ``margin`` of the range."""
    finite = [np.asarray(values, dtype=float).ravel()]
    finite += [np.atleast_1d(np.asarray(limit.value, dtype=float)) for limit in limits]
    finite.append(np.asarray(extra, dtype=float))
    every = np.concatenate(finite)
    every = every[np.isfinite(every)]
    low = min(0.0, float(every.min(initial=0.0)))
    high = max(0.0, float(every.max(initial=0.0)))
    pad = margin * (high - low) or 1.0
    return (low - pad if low < 0 else low), high + pad


def _facets(t: np.ndarray, values: np.ndarray, symbol: str, first: int,
            limits: Sequence[LimitLine], heading: str, extra: Sequence[float] = (),
            exceeds: float | None = None) -> tuple[Figure, list[Axes]]:
    """``values`` (T, K), one panel per column (or group of neighbouring columns, see
    :func:`facet_groups`) named ``symbol_{first + k}``, on shared axes that hold the data,
    the ``limits`` (drawn in every panel, named in a legend above) and ``extra``. A panel
    whose largest magnitude passes ``exceeds`` marks it, with its value."""
    count = values.shape[1]
    groups = facet_groups(count)
    colors = _colors(count)
    figure = Figure(figsize=(SIZE[0], 1.3 + FACET_HEIGHT * len(groups)), dpi=DPI,
                    layout="constrained")
    panels = list(np.atleast_1d(figure.subplots(len(groups), 1, sharex=True, sharey=True)))
    for axes, group in zip(panels, groups, strict=True):
        for k in group:
            axes.plot(t, values[:, k], color=colors[k], linewidth=0.8,
                      label=f"${symbol}_{{{k + first}}}$")
        for limit in limits:
            if np.ndim(limit.value) == 0:
                if math.isfinite(limit.value):
                    axes.axhline(limit.value, color=limit.color, linestyle=limit.linestyle,
                                 linewidth=0.8, label=limit.label or "_nolegend_")
            else:
                axes.step(t, limit.value, where="post", color=limit.color,
                          linestyle=limit.linestyle, linewidth=0.8,
                          label=limit.label or "_nolegend_")
        if exceeds is not None:
            _mark_peak(axes, t, values[:, group], exceeds, t[0] + 0.5 * (t[-1] - t[0]))
        name = f"${symbol}_{{{group[0] + first}}}$" if len(group) == 1 else \
            f"${symbol}_{{{group[0] + first}}}$–${symbol}_{{{group[-1] + first}}}$"
        axes.set_ylabel(name, rotation=0, ha="right", va="center", fontsize=9)
        axes.tick_params(labelsize=7)
    panels[0].set_ylim(*value_span(values, limits, extra))  # shared by every panel
    if limits:
        handles, labels = panels[0].get_legend_handles_labels()
        named = [(h, label) for h, label in zip(handles, labels, strict=True)
                 if label in {limit.label for limit in limits if limit.label}]
        panels[0].legend([h for h, _ in named], [label for _, label in named],
                         loc="lower right", bbox_to_anchor=(1.0, 1.0), ncols=len(named),
                         fontsize=8, frameon=False, borderaxespad=0.1)
    figure.suptitle(heading, fontsize=10)
    return figure, panels


def _mark_peak(axes: Axes, t: np.ndarray, values: np.ndarray, limit: float,
               middle: float) -> None:
    """Mark the largest magnitude of ``values`` (T, K) with a triangle and its value if it
    passes ``limit`` (the value written on the side of the panel's middle)."""
    magnitude = np.abs(np.nan_to_num(values, nan=0.0))
    row, column = np.unravel_index(int(np.argmax(magnitude)), magnitude.shape)
    if not magnitude[row, column] > limit:
        return
    when, value = float(t[row]), float(values[row, column])
    axes.plot([when], [value], marker="v" if value > 0 else "^", color="black", markersize=5,
              linestyle="none", label="_nolegend_")
    axes.annotate(f"{value:.1f}", (when, value), xytext=(-5 if when > middle else 5, 0),
                  textcoords="offset points", ha="right" if when > middle else "left",
                  va="center", fontsize=7)


def ground_force_limits(scenario: Scenario, slope_deg: np.ndarray) -> list[LimitLine]:
    """The limits the ground force of a point meets: F_Z,max on spikes; on a friction ground
    the static limits of the slope at each sample, +mu_sb m g cos(alpha) (the most a resting
    point holds against sliding back) and -mu_sf m g cos(alpha) (the most it holds against
    sliding forward), each where it is finite and not 0."""
    if not on_friction(scenario):
        limit = scenario.transition.spike_force_max
        return [LimitLine(value=limit, label=f"F_Z,max = {limit:g} N")]
    ground, worm = scenario.ground, scenario.worm
    normal = worm.mass * scenario.ramp.gravity * np.cos(np.radians(
        np.asarray(slope_deg, dtype=float).reshape(-1)))
    backward = ground.mu_backward if ground.mu_static_backward is None \
        else ground.mu_static_backward
    forward = ground.mu_forward if ground.mu_static_forward is None \
        else ground.mu_static_forward
    limits = []
    if math.isfinite(backward) and backward > 0:
        limits.append(LimitLine(value=backward * normal,
                                label=f"holding limit μ_sb m g cos α (μ_sb = {backward:g})"))
    if math.isfinite(forward) and forward > 0:
        limits.append(LimitLine(value=-forward * normal, linestyle=":",
                                label=f"−μ_sf m g cos α (μ_sf = {forward:g})"))
    return limits


def _spike_forces(t, trajectory, summary, scenario, title: str) -> tuple[Figure, list[Axes]]:
    forces = np.asarray(trajectory["spike_force"], dtype=float).reshape(len(t), -1)
    peak = summary.get("max_spike_force", float("nan"))
    if on_friction(scenario):
        heading = (f"{title}: holding (friction) forces R_i [N] of each point, > 0 against "
                   f"sliding back; max {peak:.1f} N")
    else:
        heading = f"{title}: spike forces F_Z,i [N] of each point, max {peak:.1f} N"
    return _facets(t, forces, "x", 0, ground_force_limits(scenario, trajectory["slope_deg"]),
                   heading, extra=[peak],
                   exceeds=None if on_friction(scenario) else scenario.transition.spike_force_max)


def _actuator_forces(t, trajectory, summary, scenario, title: str
                     ) -> tuple[Figure, list[Axes]]:
    forces = np.asarray(trajectory["actuator_force"], dtype=float).reshape(len(t), -1)
    tp = scenario.transition
    limits = [LimitLine(value=sign * tp.actuator_force_max, label=label)
              for sign, label in ((1.0, f"±u_max = ±{tp.actuator_force_max:g} N"), (-1.0, ""))]
    if tp.actuator_limit is not None:
        limits += [LimitLine(value=sign * tp.actuator_saturation, label=label,
                             color="tab:purple", linestyle=":")
                   for sign, label in ((1.0, f"saturation ±{tp.actuator_limit:g} u_max = "
                                             f"±{tp.actuator_saturation:.4g} N"),
                                       (-1.0, ""))]
    peak = summary.get("max_abs_actuator_force", float("nan"))
    return _facets(t, forces, "u", 1, limits,
                   f"{title}: actuator forces u_j [N] of each link, max |u| {peak:.1f} N",
                   extra=[peak, -peak], exceeds=tp.actuator_force_max)


# --- the planar body -------------------------------------------------------------------------

def outline_times(t: np.ndarray, count: int = OUTLINES) -> np.ndarray:
    """Sample indices of ``count`` instants spread evenly over the run, first and last."""
    return np.unique(np.searchsorted(t, np.linspace(t[0], t[-1], count)).clip(0, len(t) - 1))


#: How the figures and the console name the lateral direction's sign.


def plane_axis_labels(scenario: Scenario) -> tuple[str, str]:
    """The names of the ramp plane's x and y axes: x points up the slope (on a level plane,
    which has no up, it is just x), y across it."""
    ramp = scenario.ramp
    if ramp.slope_deg == 0 and not ramp.changes:
        return "x [m] (level plane)", "y [m]"
    slope = f"the {ramp.slope_deg:g}° slope" if not ramp.changes else "the slope"
    return f"x [m] (up {slope})", f"y [m] (across {slope})"


def _planar_path(t, trajectory, summary, scenario, title: str) -> tuple[Figure, list[Axes]]:
    figure, axes = _single(title, f"path, {summary.get('mean_distance', float('nan')):.3f} m "
                           f"forward, {summary.get('lateral_distance', float('nan')):.3f} m "
                           f"across\n(along the initial heading and across it, {ACROSS_SIGN})")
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
    steering = scenario.steering
    if steering.enabled:  # the course to hold, from the start as far as the run got along it
        course = steering.target_rad(scenario.worm)
        along = np.array([math.cos(course), math.sin(course)])
        reach = max(0.0, float(np.max((com - com[0]) @ along)))
        ends = com[0] + np.outer([0.0, reach], along)
        axes.plot(ends[:, 0], ends[:, 1], color="tab:green", linestyle="--", linewidth=1.2,
                  label=f"course {math.degrees(course):g} deg")
    if scenario.ramp.slope_deg or scenario.ramp.changes:  # which way is down the slope
        axes.annotate("fall line (downhill)", xy=(0.70, 0.04), xytext=(0.97, 0.04),
                      xycoords="axes fraction", textcoords="axes fraction", fontsize=7,
                      ha="right", va="bottom", color="tab:blue",
                      arrowprops={"arrowstyle": "->", "color": "tab:blue"})
    axes.set_aspect("equal", adjustable="datalim")
    xlabel, ylabel = plane_axis_labels(scenario)
    axes.set_xlabel(xlabel)
    axes.set_ylabel(ylabel)
    axes.grid(True, alpha=0.3)
    axes.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=7, frameon=False)
    return figure, []  # not over time


#: The format of the largest curvature in the curvature figure's title: enough digits to
#: name the colour bar's ends.
CURVATURE_FORMAT = ".3g"


def _planar_curvature(t, trajectory, summary, scenario, title: str
                      ) -> tuple[Figure, list[Axes]]:
    worm = scenario.worm
    theta = np.asarray(trajectory["bending_angle"], dtype=float).reshape(len(t), worm.n - 2)
    curvature = theta / worm.rest_length
    s = np.arange(1, worm.n - 1) / (worm.n - 1)
    ds = 1.0 / (worm.n - 1)
    peak = float(np.nanmax(np.abs(curvature), initial=0.0))
    figure, axes = _single(title, f"curvature along the body, max |κ| {peak:{CURVATURE_FORMAT}}"
                           " 1/m " + ("(the colour bar's ends)" if peak
                                      else "(the body stays straight)"))
    limit = peak or 1.0  # a straight body: a colour bar of +-1 1/m around its zeros
    image = axes.imshow(curvature.T, aspect="auto", origin="lower", cmap="RdBu_r",
                        vmin=-limit, vmax=limit, interpolation="nearest",
                        extent=(float(t[0]), float(t[-1]), s[0] - ds / 2, s[-1] + ds / 2))
    bar = figure.colorbar(image, ax=axes, pad=0.01)
    bar.set_label("curvature θ_i / l0 [1/m] (> 0 turns left)", fontsize=8)
    axes.set_xlim(t[0], t[-1])
    axes.set_ylim(0.0, 1.0)
    axes.set_xlabel("time t [s]")
    axes.set_ylabel("arc coordinate s = i/(N-1)\n(0 head, 1 tail)")
    return figure, []  # an image over time: no grid, no slope changes to mark


def com_speeds(t: np.ndarray, x: np.ndarray, v: np.ndarray, period: float
               ) -> tuple[np.ndarray, np.ndarray]:
    """m/s, the centre of mass's velocity (C, 2) as sampled and averaged over the ``period``
    before each sample (NaN in the first period), both along the initial heading and across
    it (to the left): columns forward, lateral."""
    frame = heading_basis(x[0])
    sampled = centre_of_mass(v) @ frame
    com = centre_of_mass(x) @ frame
    averaged = np.full_like(sampled, np.nan)
    late = t >= t[0] + period * (1 - 1e-9)
    if late.any():
        before = np.stack([np.interp(t[late] - period, t, com[:, k]) for k in range(2)], axis=1)
        averaged[late] = (com[late] - before) / period
    return sampled, averaged


def _planar_speed(t, trajectory, summary, scenario, title: str) -> tuple[Figure, list[Axes]]:
    speed = summary.get("forward_speed")
    forward = speed if speed is not None else math.nan
    figure, axes = _single(title, f"speed of the centre of mass, {forward:.4f} m/s forward, "
                           f"{summary.get('lateral_speed', float('nan')):.4f} m/s across\n"
                           f"({ACROSS_SIGN})")
    n = scenario.worm.n
    x = np.asarray(trajectory["x"], dtype=float).reshape(len(t), n, 2)
    v = np.asarray(trajectory["v"], dtype=float).reshape(len(t), n, 2)
    period = 1.0 / planar_frequency(scenario)
    sampled, averaged = com_speeds(t, x, v, period)
    for k, (name, colour) in enumerate((("forward", "tab:blue"),
                                        ("lateral (> 0 to the left)", "tab:orange"))):
        axes.plot(t, sampled[:, k], color=colour, linewidth=0.6, alpha=0.45,
                  label=f"{name}, sampled")
        axes.plot(t, averaged[:, k], color=colour, linewidth=1.6,
                  label=f"{name}, mean over one period ({period:g} s)")
    window = summary.get("speed_window_s")
    if window and speed is not None and math.isfinite(speed):
        axes.hlines(speed, window[0], window[1], color="black", linestyle="--", linewidth=1.0,
                    label=f"forward_speed {speed:.4g} m/s")
    axes.axhline(0.0, color="grey", linewidth=0.6)
    axes.set_ylabel("centre-of-mass speed [m/s]")
    axes.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=7, frameon=False)
    return figure, [axes]


def drawers() -> dict:
    """The function that draws each figure file (:func:`figure_names`), by its name: it
    returns the figure and its panels over time (to mark the slope changes on)."""
    return {**dict(zip(FIGURES, (_gait_frequency, _gain_error, _positions, _velocities,
                                 _spike_forces, _actuator_forces), strict=True)),
            **dict(zip(PLANAR_FIGURES, (_planar_path, _planar_curvature, _planar_speed),
                       strict=True))}
