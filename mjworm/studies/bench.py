"""``mjworm bench``: speed, measured side by side in one run and reported as ratios.

The machine is shared and noisy, so every quantity is measured several times, interleaved
with the others (round-robin), and the best of each is kept; a ratio compares two numbers of
the same run. The per-step rates run Example 1 (N = 10) with the explicit scheme at
dt = 2e-4 s, the step of the paper's runs, so that raw ``mj_step`` steps the same model;
the end-to-end runs take each scenario's own (implicit, 1e-3 s) step. What is measured:

- ``raw mj_step``: MuJoCo stepping the same model in C (``mj_step(m, d, nstep)``), no Python
  between steps: the limit.
- the single-worm closed loop of mjworm on MuJoCo, exact and ratchet spikes, and on the ODE;
- the batch rate in worm-steps/s: ranking N = 10, all 180 gaits in one simulation;
- the plain implementation (:mod:`mjworm.studies.plain`), a per-step numpy loop at the same step;
- Example 1 end to end (40 s, with recording) against the plain implementation at its
  converged step 2e-4 s, and the implicit scheme against the explicit one: Example 1 and
  Example 3 end to end, and the ranking of N = 10 (``--quick`` leaves these out);
- rendering in frames per second;
- how the closed loop's cost grows with N, and the batch rate with the number of worms.

``mjworm bench --planar`` (:func:`measure_planar`) times the planar snake (tasks/elastica_snake
.toml, PyElastica's continuum snake as a chain of 21 points, its whole 22.02 s) the same way:
raw ``mj_step`` of the same planar model (no ground, no control), mjworm's closed loop on
MuJoCo and on the ODE (a user's ``mjworm run elastica_snake``), the plain implementation
(:func:`mjworm.studies.plain.plain_planar_snake`, for a shorter stretch, scaled) and PyElastica
1.0 on its own case (:mod:`mjworm.studies.elastica`) when it is installed.
"""

from __future__ import annotations

import math
import os
import platform
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import mujoco
import numba
import numpy as np

from mjworm.core import gait as gaits
from mjworm.core import params
from mjworm.core.params import Scenario
from mjworm.core.planar_gait import arc_coordinates, muscle_torque_profile
from mjworm.engines.mujoco import model as mjcf
from mjworm.engines.mujoco.planar import planar_scene_spec
from mjworm.sim import batch, scenario
from mjworm.sim import run as runner
from mjworm.studies import elastica, ranking
from mjworm.studies.plain import plain_planar_snake, plain_run
from mjworm.viz import video as render


@dataclass
class Measurement:
    """One timed quantity: work units per second, best of the repeats."""

    name: str
    unit: str  # what is counted: "steps", "worm-steps", "frames", "runs"
    work: float  # units of work per repeat
    seconds: list[float] = field(default_factory=list)

    @property
    def best(self) -> float:
        """s, the fastest repeat."""
        return min(self.seconds)

    @property
    def rate(self) -> float:
        """Units per second of the fastest repeat."""
        return self.work / self.best


#: The per-step benchmarks' step: the explicit scheme at the paper's 2e-4 s.
EXPLICIT = ('integration.scheme="explicit"', "integration.dt=2e-4")


def _scenario(duration: float, overrides: tuple[str, ...] = EXPLICIT,
              name: str = "example1") -> Scenario:
    return scenario.load(name, [f"duration={duration}", *overrides])


def ranking_run(backend: str, overrides: tuple[str, ...] = ()) -> Callable[[], float]:
    """A timer of ``mjworm rank --n 10`` (every gait of every a) on ``backend``."""
    def run() -> float:
        start = time.perf_counter()
        ranking.rank(ranking.ranking_scenario(10, overrides), backend=backend)
        return time.perf_counter() - start

    return run


def raw_step_rate(sc: Scenario, steps: int, batch: int = 1) -> Callable[[], float]:
    """A timer of MuJoCo's own stepping of the scenario's model (zero controls)."""
    m = mjcf.build_model(sc, batch)
    d = mujoco.MjData(m)

    def run() -> float:
        mujoco.mj_resetData(m, d)
        start = time.perf_counter()
        mujoco.mj_step(m, d, nstep=steps)
        return time.perf_counter() - start

    return run


def closed_loop(sc: Scenario, backend: str, record: bool = False) -> Callable[[], float]:
    """A timer of one mjworm run of the scenario."""

    def run() -> float:
        start = time.perf_counter()
        runner.simulate(sc, backend, record=record)
        return time.perf_counter() - start

    return run


def batch_loop(sc: Scenario, backend: str, worms: int | None = None,
               threads: int = 1) -> Callable[[], float]:
    """A timer of the ranking batch: every gait of every a at f_max(a) in one simulation.

    ``threads`` > 1 splits it into that many shards side by side (:func:`batch.run_batch`).
    """
    family = [g for a in range(1, sc.worm.n) for g in gaits.all_gaits(sc.worm.n, a)]
    if worms is not None:
        family = [family[i % len(family)] for i in range(worms)]

    def run() -> float:
        shards = batch.batch_shards(sc, backend, family, threads=threads)
        start = time.perf_counter()
        batch.run_shards(sc, shards)
        return time.perf_counter() - start

    return run


def plain_loop(duration: float, n: int = 10) -> Callable[[], float]:
    """A timer of the plain per-step numpy implementation."""
    def run() -> float:
        start = time.perf_counter()
        plain_run(duration=duration, n=n, a=1, start=1 % n)
        return time.perf_counter() - start

    return run


def render_rate(frames: int = 30) -> tuple[Callable[[], float], int]:
    """A timer of rendering ``frames`` frames of an Example 1 trajectory (640x360)."""
    sc = _scenario(frames / 30.0)
    result = runner.simulate(sc, "ode")
    options = render.VideoOptions(fps=30, speed=1.0)

    counted: list[int] = []

    def run() -> float:
        start = time.perf_counter()
        counted.append(sum(1 for _ in render.iter_frames(sc, result.trajectory, options)))
        return time.perf_counter() - start

    run()
    return run, counted[0]


def measure(quick: bool = False, repeats: int = 3, with_render: bool = True,
            report: Callable[[str], None] = print) -> dict:
    """Run every benchmark, interleaved, and return the results with their ratios."""
    dt = 2e-4
    loop_duration = 4.0 if quick else 10.0
    batch_duration = 0.4 if quick else 1.0
    steps = round(loop_duration / dt)
    batch_steps = round(batch_duration / dt)
    base = _scenario(loop_duration)
    ratchet = _scenario(loop_duration, (*EXPLICIT, 'spikes.mode="ratchet"'))
    implicit = _scenario(loop_duration, ("integration.dt=2e-4",))
    batch_sc = _scenario(batch_duration)
    cores = batch.available_threads()
    items: list[tuple[Measurement, Callable[[], float]]] = [
        (Measurement("raw mj_step (exact model)", "steps", steps), raw_step_rate(base, steps)),
        (Measurement("raw mj_step (ratchet model)", "steps", steps),
         raw_step_rate(ratchet, steps)),
        (Measurement("closed loop, MuJoCo exact", "steps", steps), closed_loop(base, "mujoco")),
        (Measurement("closed loop, MuJoCo ratchet", "steps", steps),
         closed_loop(ratchet, "mujoco")),
        (Measurement("closed loop, ODE", "steps", steps), closed_loop(base, "ode")),
        (Measurement("closed loop, MuJoCo implicit", "steps", steps),
         closed_loop(implicit, "mujoco")),
        (Measurement("closed loop, ODE implicit", "steps", steps), closed_loop(implicit, "ode")),
        (Measurement("plain numpy loop", "steps", steps), plain_loop(loop_duration)),
        (Measurement("raw mj_step, 180 chains in one model", "worm-steps", 180 * batch_steps),
         raw_step_rate(batch_sc, batch_steps, 180)),
        (Measurement("batch 180 worms, MuJoCo exact", "worm-steps", 180 * batch_steps),
         batch_loop(batch_sc, "mujoco")),
        (Measurement(f"batch 180 worms, MuJoCo exact, {cores} threads", "worm-steps",
                     180 * batch_steps), batch_loop(batch_sc, "mujoco", threads=cores)),
        (Measurement("batch 180 worms, ODE", "worm-steps", 180 * batch_steps),
         batch_loop(batch_sc, "ode")),
        (Measurement(f"batch 180 worms, ODE, {cores} threads", "worm-steps",
                     180 * batch_steps), batch_loop(batch_sc, "ode", threads=cores)),
    ]
    if not quick:
        items.append((Measurement("Example 1 end to end, plain", "runs", 1), plain_loop(40.0)))
        # each under its default (implicit) scheme and the explicit one at 2e-4 s
        runs = {"Example 1 end to end": lambda backend, extra: closed_loop(
                    _scenario(40.0, extra), backend, True),
                "Example 3 end to end": lambda backend, extra: closed_loop(
                    _scenario(240.0, extra, name="example3"), backend, True),
                "ranking N = 10": lambda backend, extra: ranking_run(backend, extra)}
        for what, timer in runs.items():
            for suffix, extra in (("", ()), (" explicit", EXPLICIT)):
                for engine, backend in (("ODE", "ode"), ("MuJoCo", "mujoco")):
                    items.append((Measurement(f"{what}, {engine}{suffix}", "runs", 1),
                                  timer(backend, extra)))
    if with_render:
        timer, frames = render_rate(15 if quick else 60)
        items.append((Measurement("rendering 640x360", "frames", frames), timer))
    report(f"warming up (compiling) {len(items)} benchmarks ...")
    for _, timer in items:
        timer()
    interleaved(items, repeats, lambda r, _: report(f"round {r + 1}/{repeats}"))
    rates = {item.name: item for item, _ in items}
    scaling = measure_scaling(quick, repeats)

    def ratio(a: str, b: str) -> float:
        return rates[a].rate / rates[b].rate

    ratios = {
        "closed loop MuJoCo exact / raw mj_step": ratio("closed loop, MuJoCo exact",
                                                        "raw mj_step (exact model)"),
        "closed loop MuJoCo ratchet / raw mj_step": ratio("closed loop, MuJoCo ratchet",
                                                          "raw mj_step (ratchet model)"),
        "batch MuJoCo / raw single-worm mj_step": ratio("batch 180 worms, MuJoCo exact",
                                                        "raw mj_step (exact model)"),
        f"batch MuJoCo, {cores} threads / raw single-worm mj_step": ratio(
            f"batch 180 worms, MuJoCo exact, {cores} threads", "raw mj_step (exact model)"),
        "raw 180-chain mj_step / raw single-worm mj_step": ratio(
            "raw mj_step, 180 chains in one model", "raw mj_step (exact model)"),
        "batch MuJoCo / raw 180-chain mj_step": ratio("batch 180 worms, MuJoCo exact",
                                                      "raw mj_step, 180 chains in one model"),
        "batch ODE / raw single-worm mj_step": ratio("batch 180 worms, ODE",
                                                     "raw mj_step (exact model)"),
        f"batch ODE, {cores} threads / raw single-worm mj_step": ratio(
            f"batch 180 worms, ODE, {cores} threads", "raw mj_step (exact model)"),
        "closed loop ODE / plain numpy loop": ratio("closed loop, ODE", "plain numpy loop"),
        "closed loop MuJoCo exact / plain numpy loop": ratio("closed loop, MuJoCo exact",
                                                             "plain numpy loop"),
    }
    if not quick:
        ratios["Example 1 end to end: ODE vs plain"] = ratio(
            "Example 1 end to end, ODE", "Example 1 end to end, plain")
        ratios["Example 1 end to end: MuJoCo vs plain"] = ratio(
            "Example 1 end to end, MuJoCo", "Example 1 end to end, plain")
        for what in ("Example 1 end to end", "Example 3 end to end", "ranking N = 10"):
            for engine in ("ODE", "MuJoCo"):
                ratios[f"{what}, {engine}: implicit vs explicit"] = ratio(
                    f"{what}, {engine}", f"{what}, {engine} explicit")
    if with_render:
        ratios["simulated s per rendering s at 30 fps (ODE loop)"] = (
            rates["rendering 640x360"].rate / 30.0)
    return {
        "machine": machine(),
        "measurements": {m.name: {"unit": m.unit, "rate": m.rate, "best_s": m.best,
                                  "seconds": m.seconds} for m in rates.values()},
        "ratios": ratios,
        "scaling": scaling,
    }


def interleaved(items: list[tuple[Measurement, Callable[[], float]]], repeats: int,
                after_round: Callable[[int, list[Measurement]], None] | None = None) -> None:
    """Time every item ``repeats`` times, round-robin (each round runs every timer once),
    into its :attr:`Measurement.seconds`; ``after_round(round, measurements)`` after each."""
    for r in range(repeats):
        for item, timer in items:
            item.seconds.append(timer())
        if after_round is not None:
            after_round(r, [item for item, _ in items])


#: s, simulated by the plain planar implementation per repeat (its time is scaled to the run).
PLAIN_PLANAR_SECONDS = 0.2


def _planar_engine(sc: Scenario, backend: str) -> Callable[[], float]:
    return lambda: float(runner.simulate(sc, backend).summary["simulation_time_s"])


def _planar_raw_mj_step(sc: Scenario) -> Callable[[], float]:
    model = planar_scene_spec(sc).compile()
    data = mujoco.MjData(model)
    steps = round(sc.duration / sc.integration.dt)

    def run() -> float:
        mujoco.mj_resetData(model, data)
        start = time.perf_counter()
        mujoco.mj_step(model, data, steps)
        return time.perf_counter() - start
    return run


def _planar_plain(sc: Scenario, seconds: float) -> Callable[[], float]:
    w, g = sc.worm, sc.ground
    profile = sc.gait.torque_scale * muscle_torque_profile(sc.gait.torque_coefficients,
                                                           arc_coordinates(w.n))
    kwargs = dict(n=w.n, mass=w.mass, stiffness=w.stiffness, damping=w.damping,
                  rest_length=w.rest_length, bending_stiffness=w.bending_stiffness,
                  mu=(g.mu_forward, g.mu_backward, g.mu_lateral), frequency=sc.gait.frequency,
                  torque_profile=profile, wave_length=sc.gait.wave_length,
                  ramp_up=sc.gait.ramp_up_periods / sc.gait.frequency, duration=seconds,
                  dt=sc.integration.dt, gravity=sc.ramp.gravity)

    def run() -> float:
        start = time.perf_counter()
        plain_planar_snake(**kwargs)
        return (time.perf_counter() - start) * sc.duration / seconds
    return run


def measure_planar(repeats: int = 3, report: Callable[[str], None] | None = None
                   ) -> dict[str, object]:
    """Seconds of each planar contender for the snake's simulated time (best of ``repeats``,
    interleaved), and their ratios."""
    sc = scenario.load("elastica_snake")
    timers: dict[str, Callable[[], float]] = {
        "raw mj_step (same model)": _planar_raw_mj_step(sc),
        "mjworm MuJoCo": _planar_engine(sc, "mujoco"),
        "mjworm ODE": _planar_engine(sc, "ode"),
        "plain numpy loop": _planar_plain(sc, PLAIN_PLANAR_SECONDS),
    }
    for run in timers.values():  # compile and warm every contender first
        run()
    version = elastica.pyelastica_version()
    if version is not None:
        elastica.warm_up_pyelastica()  # its numba kernels, on a short run
        timers[f"PyElastica {version}"] = lambda: elastica.run_pyelastica(
            elastica.CASES[0])["wall_time_s"]
    items = [(Measurement(name, "runs", 1), timer) for name, timer in timers.items()]

    def after_round(r: int, measurements: list[Measurement]) -> None:
        if report is not None:
            report(f"  round {r + 1}/{repeats}: " + ", ".join(
                f"{m.name} {m.seconds[-1]:.3f} s" for m in measurements))

    interleaved(items, repeats, after_round)
    best = {item.name: item.best for item, _ in items}
    ratios = {"MuJoCo over raw mj_step": best["mjworm MuJoCo"] / best["raw mj_step (same model)"],
              "plain over ODE": best["plain numpy loop"] / best["mjworm ODE"]}
    if version is not None:
        name = f"PyElastica {version}"
        ratios["PyElastica over ODE"] = best[name] / best["mjworm ODE"]
        ratios["PyElastica over MuJoCo"] = best[name] / best["mjworm MuJoCo"]
    return {"case": "elastica_snake", "simulated_time_s": sc.duration, "n": sc.worm.n,
            "dt_s": sc.integration.dt, "repeats": repeats, "seconds": best,
            "all_seconds": {item.name: item.seconds for item, _ in items},
            "pyelastica_version": version, "ratios": ratios}


def format_planar(results: dict) -> str:
    """The planar tables for a person."""
    lines = [f"planar snake ({results['case']}, N = {results['n']}, dt = {results['dt_s']:g} s, "
             f"{results['simulated_time_s']:g} s simulated; best of {results['repeats']}):"]
    for name, seconds in results["seconds"].items():
        lines.append(f"  {name:<28} {seconds:8.3f} s  "
                     f"({results['simulated_time_s'] / seconds:8.1f} x real time)")
    lines.append("ratios (measured side by side in this run):")
    for name, ratio in results["ratios"].items():
        lines.append(f"  {name:<28} {ratio:8.1f}")
    if results["pyelastica_version"] is None:
        lines.append(f"  (PyElastica is not installed: {elastica.INSTALL})")
    return "\n".join(lines)


def measure_scaling(quick: bool, repeats: int) -> dict:
    """Closed-loop and raw rates against N, and batch rates against the number of worms.

    A long worm needs a smaller step (its gain grows with N, :func:`params.max_stable_dt`):
    each N runs at ``min(2e-4 s, half its stable step)``; the rates are per step.
    """
    duration = 1.0 if quick else 2.0
    by_n = {}
    for n in (4, 10, 30, 100):
        sc = _scenario(duration, (*EXPLICIT, f"worm.n={n}", "integration.dt=1e-6"))
        stable = params.max_stable_dt(sc.worm, sc.controller, params.expected_gain(sc))
        dt = duration / math.ceil(duration / min(2e-4, 0.5 * stable))  # a whole number of steps
        sc = _scenario(duration, (*EXPLICIT, f"worm.n={n}", f"integration.dt={dt!r}",
                                  f"integration.record_dt={dt * 50!r}"))
        steps = round(duration / dt)
        timers = {"raw mj_step": raw_step_rate(sc, steps),
                  "MuJoCo exact": closed_loop(sc, "mujoco"), "ODE": closed_loop(sc, "ode")}
        for timer in timers.values():
            timer()
        by_n[n] = {name: steps / min(timer() for _ in range(repeats))
                   for name, timer in timers.items()} | {"dt": dt}
    by_batch = {}
    cores = batch.available_threads()
    dt = 2e-4
    batch_duration = 0.2 if quick else 0.5
    batch_steps = round(batch_duration / dt)
    sc = _scenario(batch_duration)
    for worms in (1, 10, 100, 1000):
        timers = {"MuJoCo exact": batch_loop(sc, "mujoco", worms),
                  f"MuJoCo exact, {cores} threads": batch_loop(sc, "mujoco", worms, cores),
                  "ODE": batch_loop(sc, "ode", worms),
                  f"ODE, {cores} threads": batch_loop(sc, "ode", worms, cores)}
        for timer in timers.values():
            timer()
        by_batch[worms] = {name: worms * batch_steps / min(timer() for _ in range(repeats))
                           for name, timer in timers.items()}
    return {"steps_per_s_by_n": by_n, "worm_steps_per_s_by_batch": by_batch}


def machine() -> dict:
    """What the numbers were measured on."""
    return {"platform": platform.platform(), "processor": platform.processor(),
            "cpus": os.cpu_count(), "python": platform.python_version(),
            "numpy": np.__version__, "numba": numba.__version__,
            "mujoco": mujoco.__version__,
            "load_average": os.getloadavg() if hasattr(os, "getloadavg") else None}


def format_results(results: dict) -> str:
    """The results as text tables."""
    lines = ["machine: " + ", ".join(f"{k}={v}" for k, v in results["machine"].items()), "",
             f"{'measurement':<46} {'rate':>14}  unit"]
    for name, m in results["measurements"].items():
        if m["unit"] == "runs":
            lines.append(f"{name:<46} {m['best_s']:>14.2f}  s per run")
        else:
            lines.append(f"{name:<46} {m['rate']:>14,.0f}  {m['unit']}/s")
    lines += ["", f"{'ratio':<52} {'value':>8}"]
    for name, value in results["ratios"].items():
        lines.append(f"{name:<52} {value:>8.2f}")
    by_n = results["scaling"]["steps_per_s_by_n"]
    lines += ["", "steps/s by N:     " + "".join(f"{'N=' + str(n):>12}" for n in by_n)]
    for name in next(iter(by_n.values())):
        fmt = "{:>12.1e}" if name == "dt" else "{:>12,.0f}"
        lines.append(f"  {name:<16}" + "".join(fmt.format(row[name]) for row in by_n.values()))
    by_batch = results["scaling"]["worm_steps_per_s_by_batch"]
    lines += ["", "worm-steps/s by batch:    "
              + "".join(f"{'B=' + str(b):>12}" for b in by_batch)]
    for name in next(iter(by_batch.values())):
        lines.append(f"  {name:<24}" + "".join(
            f"{row[name]:>12,.0f}" for row in by_batch.values()))
    return "\n".join(lines)
