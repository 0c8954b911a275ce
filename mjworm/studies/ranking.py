"""Gait ranking by the weighting function of eq. 8-9 (section 3, Tables 1-3).

For every number of resting points ``a`` the 2N gaits ``(A0, dir)`` run at ``f = f_max(a)`` on
the base scenario (Example 1: Table 4, 30 deg, 40 s). Per gait and per window

    W = w1 k_max^2 + w2 sum_i F_Z,i,max^2 + w3 sum_j |u_j|_max^2        (eq. 8, w = 1, 4, 4)

where ``k_max`` is the largest gain, ``F_Z,i,max`` the largest spike force on point i and
``|u_j|_max`` the largest absolute actuator force on link j within the window: ``W_T`` over the
transient window (the first period ``[0, T]``, ``T = 1/f``) and ``W_S`` over the stationary one
(the last period of the run, ``[t_end - T, t_end]``); both lengths are configurable in periods.
Within equal ``a`` both are scaled by their minimum, and

    W_tot = (W_T,sc + W_S,sc)/2 + W_T,sc/W_S,sc + W_S,sc/W_T,sc

is minimal for the most advantageous gait. A gait and its head-tail mirror image
(:meth:`~mjworm.core.gait.Gait.mirror`) have identical ``k``, ``F_Z`` and ``|u|`` (up to rounding,
about 1e-13 relative), so they tie: gaits whose ``W_tot`` agree within ``tie_rtol`` share a rank.

All gaits of all ``a`` run at once as one batch: the ODE batch, or one MuJoCo model with many
chains. The weighting itself (:func:`load_weight`, :func:`scaled_weights`, :func:`tie_ranks`)
is pure numpy.
"""

from __future__ import annotations

import csv
import json
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from mjworm.core import gait as gaits
from mjworm.core.gait import Gait
from mjworm.core.loop import ClosedLoop, require, start_frequency
from mjworm.core.params import Scenario
from mjworm.errors import ParameterError
from mjworm.sim import batch, scenario
from mjworm.sim.files import atomic_write

BASE_SCENARIO = "example1"
#: The columns of ranking.csv, in order.
CSV_COLUMNS = ("n", "a", "start", "direction", "label", "frequency", "period", "W_T", "W_S",
               "W_T_sc", "W_S_sc", "W_tot", "rank", "best", "tied", "tied_with", "mirror",
               "mirror_tied", "paper", "gain_max_T", "gain_max_S", "spike_max_T",
               "spike_max_S", "actuator_max_T", "actuator_max_S")


ActuatorLoad = Literal["abs", "tension", "compression"]
ACTUATOR_LOADS = ("abs", "tension", "compression")


@dataclass(frozen=True, kw_only=True)
class RankingParams:
    """The weighting function of eq. 8-9 and its two windows.

    ``actuator_load`` reads ``u_j,max`` of eq. 8 as the largest ``|u_j|`` ("abs", DESIGN.md,
    under which mirror pairs tie), the largest tension ``max(u_j, 0)`` ("tension", the signed
    maximum) or the largest compression ``max(-u_j, 0)``. The signed readings break the mirror
    ties, since the mirror image swaps tension and compression.
    """

    weight_gain: float = 1.0  # (m/N)^2, w1 of eq. 9
    weight_spike: float = 4.0  # 1/N^2, w2 of eq. 9
    weight_actuator: float = 4.0  # 1/N^2, w3 of eq. 9
    transient_periods: float = 1.0  # periods T, the transient window [0, transient_periods T]
    stationary_periods: float = 1.0  # periods T, the stationary window: the run's last ones
    tie_rtol: float = 1e-8  # W_tot within this relative distance tie
    actuator_load: ActuatorLoad = "abs"  # u_j,max from |u_j| (DESIGN) or signed, see above

    def __post_init__(self) -> None:
        if self.actuator_load not in ACTUATOR_LOADS:
            raise ParameterError("ranking.actuator_load", self.actuator_load,
                                 f"must be one of {', '.join(ACTUATOR_LOADS)}")
        for name in ("weight_gain", "weight_spike", "weight_actuator", "tie_rtol"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
                raise ParameterError(f"ranking.{name}", value, "must be a finite number >= 0")
        weights = (self.weight_gain, self.weight_spike, self.weight_actuator)
        if not any(weights):
            raise ParameterError("ranking.weights", list(weights),
                                 "must not all be 0: every W of eq. 8 would be 0")
        for name in ("transient_periods", "stationary_periods"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ParameterError(f"ranking.{name}", value, "must be a finite number > 0")


@dataclass(frozen=True, kw_only=True)
class WindowMaxima:
    """Largest loads of each gait of a batch within one window."""

    gain: np.ndarray  # N/m, max k, (B,)
    spike: np.ndarray  # N, max F_Z,i per point, (B, N)
    actuator: np.ndarray  # N, max |u_j| per link, (B, N-1)


def load_weight(maxima: WindowMaxima, params: RankingParams = RankingParams()) -> np.ndarray:
    """Eq. 8 per gait, (B,): ``w1 k_max^2 + w2 sum_i F_Z,i,max^2 + w3 sum_j |u_j|_max^2``."""
    return (params.weight_gain * np.asarray(maxima.gain, dtype=float) ** 2
            + params.weight_spike * np.sum(np.asarray(maxima.spike, dtype=float) ** 2, axis=-1)
            + params.weight_actuator
            * np.sum(np.asarray(maxima.actuator, dtype=float) ** 2, axis=-1))


def scaled_weights(w_transient: np.ndarray, w_stationary: np.ndarray, groups: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(W_T,sc, W_S,sc, W_tot)`` of eq. 8, scaling by the minimum within equal ``groups`` (a)."""
    w_t = np.asarray(w_transient, dtype=float)
    w_s = np.asarray(w_stationary, dtype=float)
    groups = np.asarray(groups)
    w_t_sc = np.empty_like(w_t)
    w_s_sc = np.empty_like(w_s)
    for group in np.unique(groups):
        member = groups == group
        w_t_sc[member] = w_t[member] / np.min(w_t[member])
        w_s_sc[member] = w_s[member] / np.min(w_s[member])
    total = (w_t_sc + w_s_sc) / 2 + w_t_sc / w_s_sc + w_s_sc / w_t_sc
    return w_t_sc, w_s_sc, total


def tie_ranks(values: np.ndarray, groups: np.ndarray, rtol: float = 1e-8
              ) -> tuple[np.ndarray, np.ndarray]:
    """Competition ranks (1 = smallest) within equal ``groups``, and a tie-class id per entry.

    Sorted neighbours within ``rtol`` (relative to the larger magnitude) fall into one class;
    every member of a class gets the rank of the class's first member (1, 1, 3, ...). A value
    that is not a finite number is not ranked: rank 0, a class of its own.
    """
    values = np.asarray(values, dtype=float)
    groups = np.asarray(groups)
    rank = np.zeros(values.shape, dtype=int)
    tie_class = np.zeros(values.shape, dtype=int)
    next_class = 0
    for group in np.unique(groups):
        members = np.flatnonzero(groups == group)
        for index in members[~np.isfinite(values[members])]:
            tie_class[index] = next_class
            next_class += 1
        members = members[np.isfinite(values[members])]
        order = members[np.argsort(values[members], kind="stable")]
        current_rank = 1
        for position, index in enumerate(order):
            if position > 0:
                previous = values[order[position - 1]]
                scale = max(abs(previous), abs(values[index]))
                if abs(values[index] - previous) > rtol * scale:
                    next_class += 1
                    current_rank = position + 1
            rank[index] = current_rank
            tie_class[index] = next_class
        next_class += 1
    return rank, tie_class


class WindowedLoads:
    """An ``on_step`` hook of :func:`mjworm.sim.run.run_loop`: per-gait windowed load maxima.

    Worm ``b`` has period ``periods[b]``; its transient window is ``(0, transient_periods T_b]``
    and its stationary one ``[t_end - stationary_periods T_b, t_end]``, judged at the end
    time of each step (the spike force and ``u`` of a step, the gain after it).
    """

    def __init__(self, periods: np.ndarray, t_end: float, n: int,
                 params: RankingParams = RankingParams()) -> None:
        periods = np.asarray(periods, dtype=float)
        batch = periods.shape[0]
        self.actuator_load = params.actuator_load
        slack = 1e-9
        self.transient_end = params.transient_periods * periods + slack
        self.stationary_start = t_end - params.stationary_periods * periods - slack
        self._transient_last = float(np.max(self.transient_end))
        self._stationary_first = float(np.min(self.stationary_start))
        self.gain = np.zeros((2, batch))
        self.spike = np.zeros((2, batch, n))
        self.actuator = np.zeros((2, batch, n - 1))

    def __call__(self, t: float, physics: Any, loop: ClosedLoop, spike_force: np.ndarray,
                 u: np.ndarray) -> None:
        for window, active in ((0, t <= self._transient_last),
                               (1, t >= self._stationary_first)):
            if not active:
                continue
            inside = (t <= self.transient_end) if window == 0 else (t >= self.stationary_start)
            if not inside.any():
                continue
            load = self._actuator_load(u)
            if inside.all():
                np.maximum(self.gain[window], loop.gain, out=self.gain[window])
                np.maximum(self.spike[window], spike_force, out=self.spike[window])
                np.maximum(self.actuator[window], load, out=self.actuator[window])
                continue
            rows = np.flatnonzero(inside)
            self.gain[window, rows] = np.maximum(self.gain[window, rows], loop.gain[rows])
            self.spike[window, rows] = np.maximum(self.spike[window, rows], spike_force[rows])
            self.actuator[window, rows] = np.maximum(self.actuator[window, rows], load[rows])

    def idle_span(self) -> tuple[float, float]:
        """s: steps ending strictly between these times touch no window (they run compiled)."""
        return self._transient_last, self._stationary_first

    def _actuator_load(self, u: np.ndarray) -> np.ndarray:
        if self.actuator_load == "abs":
            return np.abs(u)
        return np.maximum(u if self.actuator_load == "tension" else -u, 0.0)

    def maxima(self, window: str) -> WindowMaxima:
        """The maxima of ``"transient"`` or ``"stationary"``."""
        index = {"transient": 0, "stationary": 1}[window]
        return WindowMaxima(gain=self.gain[index].copy(), spike=self.spike[index].copy(),
                            actuator=self.actuator[index].copy())


def ranking_scenario(n: int, overrides: Sequence[str] = (),
                     base: str = BASE_SCENARIO) -> Scenario:
    """The base scenario (Example 1 by default) for N mass points, with ``--set`` overrides."""
    for assignment in overrides:
        key = assignment.split("=", 1)[0].strip()
        if key == "worm.n":
            raise ParameterError("--set", assignment, "give the number of mass points with --n")
    if not isinstance(n, int) or isinstance(n, bool) or n < 2:
        raise ParameterError("--n", n, "must be an integer >= 2")
    start = ["gait.a=1", "gait.start=[0]", 'gait.direction="r"']
    raw_overrides = [f"worm.n={n}", *start, *overrides]
    sc = scenario.load(base, raw_overrides)
    check_ranking_scenario(sc)
    return sc


def check_ranking_scenario(sc: Scenario) -> None:
    """The ranking runs every gait at a fixed frequency on the rest-move wave, on the line."""
    require(sc, "ranking")
    if sc.gait.reference != "wave":
        raise ParameterError("gait.reference", sc.gait.reference,
                             'the ranking needs the rest-move wave, "wave"')
    if sc.transition.enabled:
        raise ParameterError("transition.enabled", True,
                             "the ranking runs every gait at a fixed frequency; set it false")


def gaits_to_rank(n: int, a_values: Sequence[int] | None = None) -> list[Gait]:
    """All 2N gaits of every ``a`` in ``a_values`` (default 1..N-1), a by a."""
    a_values = list(range(1, n)) if a_values is None else list(a_values)
    for a in a_values:
        if not isinstance(a, int) or isinstance(a, bool) or not 1 <= a < n:
            raise ParameterError("--a", a, f"must lie in [1, N-1] = [1, {n - 1}]")
    return [g for a in sorted(set(a_values)) for g in gaits.all_gaits(n, a)]


@dataclass
class BatchLoads:
    """The windowed load maxima of a batch of gaits, simulated together."""

    gaits: list[Gait]
    frequency: np.ndarray  # Hz, (B,)
    transient: WindowMaxima
    stationary: WindowMaxima
    t_end: float  # s
    wall_time_s: float  # s


def simulate_loads(sc: Scenario, gait_list: Sequence[Gait], backend: str = "ode",
                   params: RankingParams = RankingParams(),
                   progress: Callable[[float], None] | None = None,
                   threads: int | None = None) -> BatchLoads:
    """Run every gait at once and collect its windowed maxima.

    The gaits run as one batch on ``backend``, split into ``threads`` shards side by side
    (:func:`mjworm.sim.run.run_batch`). By default MuJoCo uses every core and the ODE one
    thread: inside the windows the steps run in Python, and ODE shards would only take turns
    at the GIL there (measured: 15.5 s against 13.5 s for N = 10). Each gait runs at the
    scenario's frequency, ``f_max(a)`` for ``frequency = "max"``.
    """
    check_ranking_scenario(sc)
    if threads is None:
        threads = 1 if backend == "ode" else batch.available_threads()
    gait_list = list(gait_list)
    frequency = np.array([start_frequency(sc, g) for g in gait_list])
    periods = 1.0 / frequency
    dt = sc.integration.dt
    t_end = math.ceil(sc.duration / dt - 1e-9) * dt
    longest = float(np.max(periods))
    needed = max(params.transient_periods, params.stationary_periods) * longest
    if t_end < needed * (1 - 1e-9):
        raise ParameterError("duration", sc.duration,
                             f"must cover the ranking windows: >= {needed:.6g} s, "
                             f"{max(params.transient_periods, params.stationary_periods):g} "
                             f"period(s) of the slowest gait (T = {longest:.6g} s)")

    def make_hook(loop: ClosedLoop) -> WindowedLoads:
        return WindowedLoads(1.0 / loop.frequency, t_end, sc.worm.n, params)

    start = time.perf_counter()
    shards = batch.run_batch(sc, backend, gait_list, threads=threads, make_hook=make_hook,
                              progress=progress)

    def joined(window: str) -> WindowMaxima:
        parts = [shard.hook.maxima(window) for shard in shards]
        return WindowMaxima(gain=np.concatenate([m.gain for m in parts]),
                            spike=np.concatenate([m.spike for m in parts]),
                            actuator=np.concatenate([m.actuator for m in parts]))

    return BatchLoads(gaits=gait_list, frequency=frequency, transient=joined("transient"),
                      stationary=joined("stationary"), t_end=t_end,
                      wall_time_s=time.perf_counter() - start)


@dataclass
class Ranking:
    """The ranked table of one N: a row per gait (see :data:`CSV_COLUMNS`)."""

    n: int
    rows: list[dict[str, Any]]
    backend: str
    scenario: Scenario
    params: RankingParams
    wall_time_s: float
    t_end: float
    mirror_discrepancy: float = 0.0  # largest relative |W_tot(g) - W_tot(mirror g)|
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def a_values(self) -> list[int]:
        """The ranked numbers of resting points."""
        return sorted({row["a"] for row in self.rows})

    def best(self, a: int) -> list[dict[str, Any]]:
        """The rows of rank 1 for ``a`` (more than one when tied)."""
        return [row for row in self.rows if row["a"] == a and row["rank"] == 1]

    def row(self, g: Gait) -> dict[str, Any]:
        """The row of gait ``g``."""
        for row in self.rows:
            if row["a"] == g.a and tuple(row["start"]) == g.start \
                    and row["direction"] == g.direction:
                return row
        raise KeyError(g.label)

    def paper_comparison(self) -> list[dict[str, Any]]:
        """Per ranked ``a`` with a paper gait (Tables 1-3): best labels, paper's, match, rank."""
        out = []
        for a in self.a_values:
            paper = gaits.paper_gait(self.n, a)
            best = self.best(a)
            entry: dict[str, Any] = {"a": a, "best": [r["label"] for r in best],
                                     "W_tot": best[0]["W_tot"] if best else math.nan,
                                     "paper": None,
                                     "match": None, "paper_rank": None}
            if paper is not None:
                paper_row = self.row(paper)
                entry.update(paper=paper.label, match=paper_row["rank"] == 1,
                             paper_rank=paper_row["rank"], paper_W_tot=paper_row["W_tot"])
            out.append(entry)
        return out

    def matches(self) -> tuple[int, int]:
        """(paper's best gaits reproduced, paper's best gaits compared); a tie counts."""
        compared = [c for c in self.paper_comparison() if c["paper"] is not None]
        return sum(bool(c["match"]) for c in compared), len(compared)


def rank_loads(loads: BatchLoads, params: RankingParams = RankingParams()
               ) -> tuple[list[dict[str, Any]], float]:
    """The ranked rows of simulated loads, and the largest mirror-pair discrepancy of W_tot."""
    gait_list = loads.gaits
    n = gait_list[0].n
    a = np.array([g.a for g in gait_list])
    w_t = load_weight(loads.transient, params)
    w_s = load_weight(loads.stationary, params)
    w_t_sc, w_s_sc, total = scaled_weights(w_t, w_s, a)
    rank, tie_class = tie_ranks(total, a, params.tie_rtol)
    index = {g: i for i, g in enumerate(gait_list)}
    discrepancy = 0.0
    rows = []
    for i, g in enumerate(gait_list):
        mirror = g.mirror()
        j = index.get(mirror)
        tied = [gait_list[k].label for k in np.flatnonzero(tie_class == tie_class[i]) if k != i]
        if j is not None:
            discrepancy = max(discrepancy, abs(total[i] - total[j]) / max(total[i], total[j]))
        rows.append({
            "n": n, "a": g.a, "start": list(g.start), "direction": g.direction,
            "label": g.label, "frequency": float(loads.frequency[i]),
            "period": float(1.0 / loads.frequency[i]),
            "W_T": float(w_t[i]), "W_S": float(w_s[i]), "W_T_sc": float(w_t_sc[i]),
            "W_S_sc": float(w_s_sc[i]), "W_tot": float(total[i]), "rank": int(rank[i]),
            "best": bool(rank[i] == 1), "tied": bool(tied), "tied_with": tied,
            "mirror": mirror.label,
            "mirror_tied": bool(j is not None and tie_class[j] == tie_class[i]),
            "paper": gaits.paper_gait(n, g.a) == g,
            "gain_max_T": float(loads.transient.gain[i]),
            "gain_max_S": float(loads.stationary.gain[i]),
            "spike_max_T": loads.transient.spike[i].tolist(),
            "spike_max_S": loads.stationary.spike[i].tolist(),
            "actuator_max_T": loads.transient.actuator[i].tolist(),
            "actuator_max_S": loads.stationary.actuator[i].tolist(),
        })
    return rows, discrepancy


def rank(sc: Scenario, a_values: Sequence[int] | None = None, backend: str = "ode",
         params: RankingParams = RankingParams(),
         progress: Callable[[float], None] | None = None,
         threads: int | None = None) -> Ranking:
    """Simulate all 2N gaits of every ``a`` in one batch and rank them by eq. 8-9.

    ``threads`` shards the batch over that many cores (default: see
    :func:`simulate_loads`); the table does not depend on it.
    """
    gait_list = gaits_to_rank(sc.worm.n, a_values)
    loads = simulate_loads(sc, gait_list, backend, params, progress, threads)
    rows, discrepancy = rank_loads(loads, params)
    return Ranking(n=sc.worm.n, rows=rows, backend=backend, scenario=sc, params=params,
                   wall_time_s=loads.wall_time_s, t_end=loads.t_end,
                   mirror_discrepancy=discrepancy)


def format_ranking(ranking: Ranking) -> str:
    """The best gait of each ``a`` (ties marked) beside the paper's, and the match count."""
    gaits_total = len(ranking.rows)
    mirrors = (f"mirror pairs agree to {ranking.mirror_discrepancy:.1e} (relative W_tot)"
               if ranking.params.actuator_load == "abs" else
               f"actuator load {ranking.params.actuator_load}: mirror ties are broken")
    lines = [f"N = {ranking.n}: {gaits_total} gaits, {ranking.t_end:g} s each, "
             f"{ranking.backend} batch, {ranking.wall_time_s:.1f} s wall; {mirrors}"]
    comparison = ranking.paper_comparison()
    has_paper = any(c["paper"] is not None for c in comparison)
    best_text = {c["a"]: " = ".join(c["best"]) + (" (tie)" if len(c["best"]) > 1 else "")
                 if c["best"] else "none (W_tot not finite)" for c in comparison}
    width = max([len("best (min W_tot)"), *map(len, best_text.values())])
    paper_width = max([len("paper (Tables 1-3)")]
                      + [len(c["paper"]) for c in comparison if c["paper"] is not None])
    header = f"{'a':>3}  {'best (min W_tot)':<{width}} {'W_tot':>8}"
    if has_paper:
        header += f"  {'paper (Tables 1-3)':<{paper_width}} {'':<7} paper's rank"
    lines.append(header)
    for c in comparison:
        line = f"{c['a']:>3}  {best_text[c['a']]:<{width}} {c['W_tot']:8.4f}"
        if c["paper"] is not None:
            verdict = "match" if c["match"] else "differs"
            place = c["paper_rank"] if c["paper_rank"] else "unranked"
            line += (f"  {c['paper']:<{paper_width}} {verdict:<7} {place} of "
                     f"{2 * ranking.n} (W_tot {c['paper_W_tot']:.4f})")
        lines.append(line)
    if has_paper:
        matched, compared = ranking.matches()
        lines.append(f"reproduces {matched} of {compared} of the paper's best gaits "
                     f"(Table for N = {ranking.n}; a mirror-image tie counts as a match)")
    return "\n".join(lines)


def ranking_json(ranking: Ranking) -> dict[str, Any]:
    """The whole ranking as a JSON-ready dict: metadata, the paper comparison, the rows."""
    matched, compared = ranking.matches()
    return {
        "n": ranking.n, "backend": ranking.backend, "t_end": ranking.t_end,
        "wall_time_s": ranking.wall_time_s, "mirror_discrepancy": ranking.mirror_discrepancy,
        "params": {f: getattr(ranking.params, f) for f in RankingParams.__dataclass_fields__},
        "paper_matches": matched, "paper_compared": compared,
        "comparison": ranking.paper_comparison(),
        "scenario": scenario.to_dict(ranking.scenario), "rows": ranking.rows,
    }


def _csv_cell(value: Any) -> Any:
    if isinstance(value, list):
        if value and isinstance(value[0], float):
            return max(value)
        return ",".join(map(str, value)) if all(isinstance(v, int) for v in value) \
            else ";".join(map(str, value))
    return value


def write_ranking(ranking: Ranking, out_dir: str | Path) -> dict[str, Path]:
    """Write ``ranking.csv`` (per-point maxima reduced to their max) and ``ranking.json``."""
    out = Path(out_dir)
    paths = {"csv": out / "ranking.csv", "json": out / "ranking.json"}

    def write_csv(handle: Any) -> None:
        writer = csv.DictWriter(handle, fieldnames=list(CSV_COLUMNS), lineterminator="\n")
        writer.writeheader()
        for row in ranking.rows:
            writer.writerow({k: _csv_cell(row[k]) for k in CSV_COLUMNS})

    text = json.dumps(ranking_json(ranking), indent=1)
    atomic_write(paths["csv"], write_csv, mode="w")
    atomic_write(paths["json"], lambda f: f.write(text + "\n"), mode="w")
    return paths
