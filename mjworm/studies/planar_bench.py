"""``mjworm bench --planar``: the planar snake's speed, measured side by side in one run.

The case is tasks/elastica_snake.toml (PyElastica's continuum snake as a chain of 21 points)
for its whole 22.02 s; every quantity is measured ``repeats`` times, interleaved with the
others, and the best is kept (the machine is shared). What is measured, as seconds for the
same simulated time:

- ``raw mj_step``: MuJoCo stepping the same planar model in C (``mj_step(m, d, nstep)``, no
  ground, no control): the limit of any MuJoCo engine;
- mjworm's planar closed loop on MuJoCo and on the ODE (muscle torques, directional friction,
  recording at 100 Hz: a user's ``mjworm run elastica_snake``);
- the plain implementation (:func:`mjworm.studies.plain.plain_planar_snake`, one numpy step at
  a time), for a shorter stretch, scaled;
- PyElastica 1.0 on its own case (50 elements, 1e-4 s, :mod:`mjworm.studies.elastica`), when it
  is installed (``pip install "mjworm[elastica]"``).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import mujoco

from mjworm.core.planar_gait import arc_coordinates, muscle_torque_profile
from mjworm.engines.mujoco.planar import planar_scene_spec
from mjworm.sim import scenario as scenarios
from mjworm.sim.run import simulate
from mjworm.studies import elastica
from mjworm.studies.plain import plain_planar_snake

#: s, simulated by the plain implementation per repeat (its rate is scaled to the run).
PLAIN_SECONDS = 0.2


def _timed(function: Callable[[], Any]) -> Callable[[], float]:
    def run() -> float:
        start = time.perf_counter()
        function()
        return time.perf_counter() - start
    return run


def _engine(backend: str) -> Callable[[], float]:
    sc = scenarios.load("elastica_snake")

    def run() -> float:
        result = simulate(sc, backend)
        return float(result.summary["simulation_time_s"])
    return run


def _raw_mj_step() -> Callable[[], float]:
    sc = scenarios.load("elastica_snake")
    model = planar_scene_spec(sc).compile()
    data = mujoco.MjData(model)
    steps = round(sc.duration / sc.integration.dt)

    def run() -> float:
        mujoco.mj_resetData(model, data)
        start = time.perf_counter()
        mujoco.mj_step(model, data, steps)
        return time.perf_counter() - start
    return run


def _plain(seconds: float) -> Callable[[], float]:
    sc = scenarios.load("elastica_snake")
    w, g = sc.worm, sc.ground
    profile = sc.gait.torque_scale * muscle_torque_profile(sc.gait.torque_coefficients,
                                                           arc_coordinates(w.n))
    kwargs = dict(n=w.n, mass=w.mass, stiffness=w.stiffness, damping=w.damping,
                  rest_length=w.rest_length, bending_stiffness=w.bending_stiffness,
                  mu=(g.mu_forward, g.mu_backward, g.mu_lateral), frequency=sc.gait.frequency,
                  torque_profile=profile, wave_length=sc.gait.wave_length,
                  ramp_up=sc.gait.ramp_up_periods / sc.gait.frequency, duration=seconds,
                  dt=sc.integration.dt, gravity=sc.ramp.gravity)
    scale = sc.duration / seconds
    return lambda: _timed(lambda: plain_planar_snake(**kwargs))() * scale


def measure(repeats: int = 3, report: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Seconds of each contender for the case's simulated time (best of ``repeats``), their
    ratios, and the speeds each reached."""
    sc = scenarios.load("elastica_snake")
    contenders: dict[str, Callable[[], float]] = {
        "raw mj_step (same model)": _raw_mj_step(),
        "mjworm MuJoCo": _engine("mujoco"),
        "mjworm ODE": _engine("ode"),
        "plain numpy loop": _plain(PLAIN_SECONDS),
    }
    for run in contenders.values():  # compile and warm every contender first
        run()
    version = elastica.pyelastica_version()
    if version is not None:
        elastica.warm_up_pyelastica()  # its numba kernels, on a short run
        contenders[f"PyElastica {version}"] = lambda: elastica.run_pyelastica(
            elastica.CASES[0])["wall_time_s"]
    seconds: dict[str, list[float]] = {name: [] for name in contenders}
    for round_ in range(repeats):
        for name, run in contenders.items():
            seconds[name].append(run())
        if report is not None:
            report(f"  round {round_ + 1}/{repeats}: " + ", ".join(
                f"{name} {s[-1]:.3f} s" for name, s in seconds.items()))
    best = {name: min(values) for name, values in seconds.items()}
    results: dict[str, Any] = {
        "case": "elastica_snake", "simulated_time_s": sc.duration, "n": sc.worm.n,
        "dt_s": sc.integration.dt, "repeats": repeats, "seconds": best, "all_seconds": seconds,
        "pyelastica_version": version,
    }
    ratios = {"MuJoCo over raw mj_step": best["mjworm MuJoCo"] / best["raw mj_step (same model)"],
              "plain over ODE": best["plain numpy loop"] / best["mjworm ODE"]}
    if version is not None:
        name = f"PyElastica {version}"
        ratios["PyElastica over ODE"] = best[name] / best["mjworm ODE"]
        ratios["PyElastica over MuJoCo"] = best[name] / best["mjworm MuJoCo"]
    results["ratios"] = ratios
    return results


def format_results(results: dict[str, Any]) -> str:
    """The tables for a person."""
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

