"""The friction study's heat maps: mean speed and backward slip against mu_backward and slope.

:func:`plot_friction_map` reads the table of ``mjworm sweep`` over ``ground.mu_backward`` and
``ramp.slope_deg`` (``sweep.csv``) and draws both quantities, with the analytic boundary
where the resting masses can no longer hold (:func:`holding_limit`, docs/friction.md).
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

MU_KEY = "ground.mu_backward"
SLOPE_KEY = "ramp.slope_deg"


def holding_limit(slope_deg: float | np.ndarray, n: int, a: int, mu_forward: float
                  ) -> float | np.ndarray:
    """The smallest mu_static_backward at which a resting masses hold the other N - a.

    Quasi-static balance along the ramp: the ground must carry the weight of all N masses,
    ``N m g sin(alpha)``, and the kinetic friction of the N - a moving ones,
    ``(N - a) mu_forward m g cos(alpha)``; the a resting masses give at most
    ``a mu_sb m g cos(alpha)``. So ``mu_sb >= (N tan(alpha) + (N - a) mu_forward) / a``.
    """
    return (n * np.tan(np.radians(slope_deg)) + (n - a) * mu_forward) / a


def read_table(path: str | Path) -> list[dict[str, str]]:
    """The rows of a sweep.csv."""
    with open(path, newline="", encoding="utf-8") as handle:
        return list(csv.DictReader(handle))


def plot_friction_map(table: str | Path, out: str | Path, *, n: int, a: int,
                      mu_forward: float) -> Path:
    """Draw mean speed (m/s) and largest backward slip (m) over (mu_backward, slope); a PNG."""
    rows = read_table(table)
    if not rows or MU_KEY not in rows[0] or SLOPE_KEY not in rows[0]:
        raise ValueError(f"{table}: needs the sweep columns {MU_KEY} and {SLOPE_KEY}")
    mus = sorted({float(r[MU_KEY]) for r in rows})
    slopes = sorted({float(r[SLOPE_KEY]) for r in rows})
    speed = np.full((len(slopes), len(mus)), np.nan)
    slip = np.full_like(speed, np.nan)
    for r in rows:
        i, j = slopes.index(float(r[SLOPE_KEY])), mus.index(float(r[MU_KEY]))
        t_end = float(r["t_end"])
        if t_end > 0 and not r.get("error"):
            speed[i, j] = float(r["mean_distance"]) / t_end
            slip[i, j] = float(r["max_backward_slip"])
    fig = Figure(figsize=(11, 4.2), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, 2)
    columns = np.arange(len(mus))
    fine = np.linspace(min(slopes), max(slopes), 200)
    limit = holding_limit(fine, n, a, mu_forward)
    # the boundary in the index coordinates of the (log-spaced) mu axis
    boundary = np.interp(np.log(limit), np.log(mus), columns, left=-0.5, right=len(mus) - 0.5)
    panels = ((speed, "mean speed [m/s]", "RdBu", True), (slip, "largest backward slip [m]",
                                                          "viridis", False))
    # a passive worm slides away where tan(alpha) > mu_backward: left out of the colour scale
    runaway = np.tan(np.radians(np.array(slopes)))[:, None] > np.array(mus)[None, :]
    for ax, (values, label, cmap, centred) in zip(axes, panels, strict=True):
        shown = np.where(runaway, np.nan, values)
        bound = np.nanmax(np.abs(shown))
        image = ax.imshow(shown, origin="lower", aspect="auto", cmap=cmap,
                          vmin=-bound if centred else 0.0, vmax=bound,
                          extent=(-0.5, len(mus) - 0.5, -0.5, len(slopes) - 0.5))
        fig.colorbar(image, ax=ax, label=label)
        for i in range(len(slopes)):
            for j in range(len(mus)):
                if runaway[i, j]:
                    ax.text(j, i, "slides\naway", ha="center", va="center", fontsize=7)
                elif math.isfinite(values[i, j]):
                    ax.text(j, i, f"{values[i, j]:.2g}", ha="center", va="center", fontsize=7)
        rows_fine = np.interp(fine, slopes, np.arange(len(slopes)))
        ax.plot(boundary, rows_fine, "k--", lw=1.5,
                label=r"$\mu_{sb} = (N\tan\alpha + (N-a)\mu_f)/a$")
        ax.set_xticks(columns, [f"{m:g}" for m in mus])
        ax.set_yticks(np.arange(len(slopes)), [f"{s:g}" for s in slopes])
        ax.set_xlabel(r"$\mu_{backward}$ (log spacing)")
        ax.set_ylabel(r"slope $\alpha$ [deg]")
        ax.set_xlim(-0.5, len(mus) - 0.5)
        ax.legend(loc="upper left", fontsize=8)
    fig.suptitle(f"N = {n}, a = {a}, mu_forward = {mu_forward:g}: left of the dashed line the "
                 "resting mass cannot hold")
    path = Path(out)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    return path


RULES_KEY = "transition.slip_rules"


def _truth(text: str) -> bool:
    return str(text).strip().lower() in ("true", "1")


def plot_transition_map(table: str | Path, out: str | Path) -> Path:
    """The transition's speed over the best fixed gait's, over (mu_backward, slope); a PNG.

    ``table`` is the ``sweep.csv`` of ``mjworm sweep --study gaits`` over
    ``ground.mu_backward``, ``ramp.slope_deg`` and ``transition.slip_rules`` (false: the
    paper's rules of eq. 10-15 alone; true: the slip-aware rules): one panel for each. A cell
    reads the transition's speed over the last window divided by the best fixed gait's, and
    the gait it ended in; where no fixed gait holds it says so.
    """
    rows = read_table(table)
    keys = (MU_KEY, SLOPE_KEY, RULES_KEY)
    if not rows or any(key not in rows[0] for key in keys):
        raise ValueError(f"{table}: needs the sweep columns {', '.join(keys)}")
    mus = sorted({float(r[MU_KEY]) for r in rows})
    slopes = sorted({float(r[SLOPE_KEY]) for r in rows})
    fig = Figure(figsize=(12, 4.6), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, 2)
    image = None
    for ax, rules in zip(axes, (False, True), strict=True):
        ratio = np.full((len(slopes), len(mus)), np.nan)
        labels = {}
        for r in rows:
            if _truth(r[RULES_KEY]) != rules or r.get("error"):
                continue
            i, j = slopes.index(float(r[SLOPE_KEY])), mus.index(float(r[MU_KEY]))
            if not r.get("best_a"):
                labels[i, j] = "no gait\nholds"
                continue
            ratio[i, j] = float(r["transition_relative_speed"])
            labels[i, j] = f"{ratio[i, j]:.2f}\na={r['transition_a']}"
        image = ax.imshow(np.clip(ratio, -1.0, 1.1), origin="lower", aspect="auto",
                          cmap="RdYlGn", vmin=-1.0, vmax=1.1,
                          extent=(-0.5, len(mus) - 0.5, -0.5, len(slopes) - 0.5))
        for (i, j), text in labels.items():
            ax.text(j, i, text, ha="center", va="center", fontsize=7)
        ax.set_xticks(np.arange(len(mus)), [f"{m:g}" for m in mus])
        ax.set_yticks(np.arange(len(slopes)), [f"{s:g}" for s in slopes])
        ax.set_xlabel(r"$\mu_{backward}$")
        ax.set_ylabel(r"slope $\alpha$ [deg]")
        ax.set_title("slip-aware transition (transition.slip_rules = true)" if rules else
                     "the paper's rules alone (eq. 10-15, slip_rules = false)", fontsize=10)
    fig.colorbar(image, ax=axes, label="transition speed / best fixed gait's (last 20 s)")
    path = Path(out)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    return path
