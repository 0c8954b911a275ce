"""The suite's environment driven by the paper's policy, against the runner, on one scenario.

    .venv/bin/python bench/suite_paper_policy.py example3 [--backend mujoco] [--duration S]

Runs ``suite.load("worm", SCENARIO)`` at the scenario's dt with :class:`PaperPolicy`, then
``runner.simulate(scenario, backend)``, and prints head distance, mean distance, the maximum
spike and actuator forces, the gait changes and the relative differences. Exits 1 when a
difference exceeds ``--tolerance`` (0.5 % by default) or the gait sequences differ.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from mjworm import suite
from mjworm.sim import run as runner
from mjworm.suite import worm


def run_environment(name: str, overrides: list[str]) -> tuple[dict, float]:
    """Summary-like numbers of env + PaperPolicy, and the wall time in s."""
    env = suite.load("worm", name, task_kwargs={"overrides": overrides,
                                                "physical_actions": True, "exact_start": True},
                     environment_kwargs={"n_sub_steps": 1})
    policy = suite.PaperPolicy(env.task.scenario)
    start = time.perf_counter()
    step = env.reset()
    x0 = step.observation["positions"].copy()
    max_spike = max_force = reward = 0.0
    steps = 0
    while not step.last():
        step = env.step(policy(step))
        reward += step.reward
        steps += 1
        max_spike = max(max_spike, float(step.observation["spike_forces"].max()))
        max_force = max(max_force, float(np.abs(step.observation["actuator_forces"]).max()))
    x = step.observation["positions"]
    summary = {"head_distance": float(x[0] - x0[0]),
               "mean_distance": float(np.mean(x) - np.mean(x0)),
               "max_spike_force": max_spike, "max_abs_actuator_force": max_force,
               "gait_changes": policy.loop.gait_changes[0],
               "slope_changes": policy.loop.slope_changes[0], "mean_reward": reward / steps}
    return summary, time.perf_counter() - start


def main(argv: list[str] | None = None) -> int:
    """Compare and print; 0 when within tolerance."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("scenario", nargs="?", default="example3")
    parser.add_argument("--backend", default="mujoco", choices=runner.BACKENDS)
    parser.add_argument("--duration", type=float, help="s, shorten the run")
    parser.add_argument("--tolerance", type=float, default=5e-3)
    args = parser.parse_args(argv)
    overrides = [f"duration={args.duration}"] if args.duration else []
    ours, wall_env = run_environment(args.scenario, overrides)
    sc = worm.task_scenario(args.scenario, overrides=overrides)
    start = time.perf_counter()
    theirs = runner.simulate(sc, args.backend, record=False).summary
    wall_runner = time.perf_counter() - start
    print(f"{args.scenario}, {sc.duration:g} s, dt = {sc.integration.dt:g} s")
    print(f"wall time: environment {wall_env:.1f} s, runner ({args.backend}) {wall_runner:.1f} s")
    worst = 0.0
    for key in ("head_distance", "mean_distance", "max_spike_force", "max_abs_actuator_force"):
        rel = abs(ours[key] - theirs[key]) / abs(theirs[key])
        worst = max(worst, rel)
        print(f"{key:24s} env {ours[key]:12.6f}  runner {theirs[key]:12.6f}  rel {rel:.2e}")
    ours_a = [c["a"] for c in ours["gait_changes"]]
    theirs_a = [c["a"] for c in theirs["gait_changes"]]
    print(f"gait changes: env {len(ours_a)}, runner {len(theirs_a)}, same sequence: "
          f"{ours_a == theirs_a}")
    if ours_a == theirs_a and ours_a:
        dt = max(abs(a["t"] - b["t"]) for a, b in
                 zip(ours["gait_changes"], theirs["gait_changes"], strict=True))
        print(f"largest difference of a gait-change time: {dt:.3g} s")
    print(f"mean reward per step: {ours['mean_reward']:.4f}")
    print(f"slope changes: env {[round(c['t'], 4) for c in ours['slope_changes']]}, "
          f"runner {[round(c['t'], 4) for c in theirs['slope_changes']]}")
    return 0 if worst <= args.tolerance and ours_a == theirs_a else 1


if __name__ == "__main__":
    sys.exit(main())
