"""The dm-control gait environment against the runner in steady state: set-up left out.

``mjworm bench --environments`` times each from its reset or build, as a user meets them; this
times only the stepping: ``env.step`` over a 6 s episode after its reset against the runner's
``run_loop`` alone on the same scenario and backend (MuJoCo), best of 7, side by side::

    .venv/bin/python bench/env_steady_state.py
"""

from __future__ import annotations

import time
from dataclasses import replace

from mjworm.core.loop import ClosedLoop
from mjworm.sim import run as runner
from mjworm.suite import build_environment
from mjworm.suite.speed import random_actions


def main() -> int:
    env = build_environment("worm", "gait")
    steps = round(6.0 / env.control_timestep())
    spec = env.action_spec()
    actions = random_actions(spec.minimum, spec.maximum, spec.shape, steps)  # as the bench
    sc = replace(env.task.scenario, duration=6.0)

    def env_steps() -> float:
        env.reset()
        start = time.perf_counter()
        for action in actions:
            env.step(action)
        return time.perf_counter() - start

    def runner_steps() -> float:
        loop = ClosedLoop(sc)
        physics = runner.make_physics(sc, "mujoco", loop.initial_positions())
        start = time.perf_counter()
        runner.run_loop(sc, physics, loop)
        return time.perf_counter() - start

    env_steps(), runner_steps()  # compile
    env_times, runner_times = [], []
    for _ in range(7):
        env_times.append(env_steps())
        runner_times.append(runner_steps())
    print(f"gait env steps {min(env_times) * 1e3:.1f} ms, runner run_loop "
          f"{min(runner_times) * 1e3:.1f} ms: steady-state ratio "
          f"{min(runner_times) / min(env_times):.2f} (target 0.8)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
