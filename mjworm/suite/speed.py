"""The environments' speed beside the runner's, measured side by side (``mjworm bench``).

Each timer runs one episode of the same simulated length from its reset (setup included, as in
the runner's ``simulate``), with random actions drawn in advance; the timers are interleaved
round-robin and the best of the repeats is kept, so that ratios compare numbers of one run on
a shared machine. Measured:

- the dm-control environment's physics steps/s on ``example1`` (a force task, 50 physics steps
  of 2e-4 s per control step) and on ``gait`` (20 of 1e-3 s), against the runner
  (``mjworm.sim.run.simulate``) on the same scenario, backend (MuJoCo) and dt: the target is a
  ratio of at least 0.8;
- dm_control's own ``swimmer6`` (:mod:`dm_control.suite`) for scale;
- the Gymnasium environments: :class:`~mjworm.suite.gym.WormEnv` and the vector environment
  of 64 worms on the ODE engine (and on MuJoCo), in worm control steps/s: the target is at
  least 20 times the single environment.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import replace
from typing import Any

import numpy as np
from dm_control import suite as dm_suite

from mjworm.sim import run as runner
from mjworm.suite import build_environment
from mjworm.suite.gym import WormEnv, WormVectorEnv


def random_actions(minimum, maximum, shape, steps: int, seed: int = 0) -> np.ndarray:
    """``steps`` actions of ``shape`` drawn uniformly in [minimum, maximum] (seeded)."""
    return np.random.RandomState(seed).uniform(minimum, maximum, size=(steps, *shape))


def _timer(env, actions: np.ndarray, **reset_kwargs: Any) -> Callable[[], float]:
    """A timer of an environment: reset (with ``reset_kwargs``), then step ``actions``."""

    def run() -> float:
        start = time.perf_counter()
        env.reset(**reset_kwargs)
        for action in actions:
            env.step(action)
        return time.perf_counter() - start

    return run


def dm_env_timer(env, steps: int) -> Callable[[], float]:
    """A timer of a dm-control environment: reset, then ``steps`` random actions."""
    spec = env.action_spec()
    return _timer(env, random_actions(spec.minimum, spec.maximum, spec.shape, steps))


def runner_timer(scenario, backend: str = "mujoco") -> Callable[[], float]:
    """A timer of the runner's whole run of ``scenario`` (no recording)."""

    def run() -> float:
        start = time.perf_counter()
        runner.simulate(scenario, backend, record=False)
        return time.perf_counter() - start

    return run


def gym_timer(env: WormEnv | WormVectorEnv, steps: int) -> Callable[[], float]:
    """A timer of a Gymnasium environment or vector environment: reset, then ``steps``
    random (batched) actions."""
    space = env.action_space
    actions = random_actions(space.low, space.high, space.shape, steps).astype(space.dtype)
    return _timer(env, actions, seed=0)


def measure_environments(quick: bool = False, repeats: int = 3, worms: int = 64,
                         report: Callable[[str], None] = print) -> dict:
    """Every environment timer, interleaved; the rates and their ratios."""
    seconds = 2.0 if quick else 6.0  # simulated per episode
    force_env = build_environment("worm", "example1")
    gait_env = build_environment("worm", "gait")
    force_steps = round(seconds / force_env.control_timestep())
    gait_steps = round(seconds / gait_env.control_timestep())
    force_scenario = force_env.task.scenario
    gait_scenario = gait_env.task.scenario
    dt = force_scenario.integration.dt
    swimmer = dm_suite.load("swimmer", "swimmer6")
    swimmer_steps = round(seconds / swimmer.control_timestep())
    swimmer_substeps = round(swimmer.control_timestep() / swimmer.physics.timestep())
    single = WormEnv("gait")
    vector_steps = max(round(gait_steps / 4), 10)
    # name: (unit, work per repeat, timer)
    items: dict[str, tuple[str, float, Callable[[], float]]] = {
        "dm-control env example1 (MuJoCo)": (
            "physics steps", force_steps * force_env.task.control_substeps,
            dm_env_timer(force_env, force_steps)),
        "runner example1 (MuJoCo)": (
            "physics steps", round(seconds / dt),
            runner_timer(replace(force_scenario, duration=seconds))),
        "dm-control env gait (MuJoCo)": (
            "physics steps", gait_steps * gait_env.task.control_substeps,
            dm_env_timer(gait_env, gait_steps)),
        "runner example3, transition (MuJoCo)": (
            "physics steps", round(seconds / gait_scenario.integration.dt),
            runner_timer(replace(gait_scenario, duration=seconds))),
        "dm_control swimmer6": ("physics steps", swimmer_steps * swimmer_substeps,
                                dm_env_timer(swimmer, swimmer_steps)),
        "Gymnasium WormEnv gait (MuJoCo)": ("worm control steps", gait_steps,
                                            gym_timer(single, gait_steps)),
        f"vector env gait, {worms} worms (ODE)": (
            "worm control steps", worms * vector_steps,
            gym_timer(WormVectorEnv(worms, "gait", backend="ode"), vector_steps)),
        f"vector env gait, {worms} worms (MuJoCo)": (
            "worm control steps", worms * vector_steps,
            gym_timer(WormVectorEnv(worms, "gait", backend="mujoco"), vector_steps)),
        "vector env gait, 1 worm (ODE)": (
            "worm control steps", gait_steps,
            gym_timer(WormVectorEnv(1, "gait", backend="ode"), gait_steps)),
    }
    report(f"warming up (compiling) {len(items)} environment benchmarks ...")
    times: dict[str, list[float]] = {name: [] for name in items}
    for _, _, timer in items.values():
        timer()
    for r in range(repeats):
        report(f"environments: round {r + 1}/{repeats}")
        for name, (_, _, timer) in items.items():
            times[name].append(timer())
    rates = {name: work / min(times[name]) for name, (_, work, _) in items.items()}

    def ratio(a: str, b: str) -> float:
        return rates[a] / rates[b]

    control_rates = {
        "dm-control env example1 (MuJoCo)": rates["dm-control env example1 (MuJoCo)"]
        / force_env.task.control_substeps,
        "dm-control env gait (MuJoCo)": rates["dm-control env gait (MuJoCo)"]
        / gait_env.task.control_substeps,
        "dm_control swimmer6": rates["dm_control swimmer6"] / swimmer_substeps,
    }
    return {
        "measurements": {name: {"unit": items[name][0], "rate": rates[name],
                                "best_s": min(times[name]), "seconds": times[name]}
                         for name in items},
        "control_steps_per_s": control_rates,
        "ratios": {
            "env example1 / runner (physics steps/s, target >= 0.8)": ratio(
                "dm-control env example1 (MuJoCo)", "runner example1 (MuJoCo)"),
            "env gait / runner example3 (physics steps/s, target >= 0.8)": ratio(
                "dm-control env gait (MuJoCo)", "runner example3, transition (MuJoCo)"),
            f"vector {worms} worms ODE / single WormEnv (target >= 20)": ratio(
                f"vector env gait, {worms} worms (ODE)", "Gymnasium WormEnv gait (MuJoCo)"),
            f"vector {worms} worms MuJoCo / single WormEnv": ratio(
                f"vector env gait, {worms} worms (MuJoCo)", "Gymnasium WormEnv gait (MuJoCo)"),
            "swimmer6 / env example1 (physics steps/s)": ratio(
                "dm_control swimmer6", "dm-control env example1 (MuJoCo)"),
        },
        "settings": {"simulated_s_per_episode": seconds, "worms": worms, "repeats": repeats},
    }


def format_environments(results: dict) -> str:
    """The environment benchmark as text tables."""
    lines = ["", f"{'environment':<46} {'rate':>14}  unit"]
    for name, m in results["measurements"].items():
        lines.append(f"{name:<46} {m['rate']:>14,.0f}  {m['unit']}/s")
    lines += ["", f"{'control steps/s':<46}"]
    for name, value in results["control_steps_per_s"].items():
        lines.append(f"{name:<46} {value:>14,.0f}")
    lines += ["", f"{'ratio':<62} {'value':>8}"]
    for name, value in results["ratios"].items():
        lines.append(f"{name:<62} {value:>8.2f}")
    return "\n".join(lines)
