"""Compiling the kernels of every bundled scenario ahead of its first run (``mjworm compile``).

numba compiles a kernel on its first call and caches it on disk (``__pycache__`` beside the
modules, or ``$NUMBA_CACHE_DIR``); a run whose kernels are cached starts at once. Each bundled
scenario is run briefly on each engine, with its slope changes moved to the first centimetres,
so that every kernel a full run calls (interval ends, gait shifts, slope changes) is compiled.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Sequence

import numpy as np

from mjworm.core.kernel import compile_clock
from mjworm.core.params import Scenario
from mjworm.core.planar_body import bending_angles_into
from mjworm.sim import BACKENDS, scenario
from mjworm.sim.run import simulate

#: s, simulated per warm-up run: past the first interval ends of every bundled scenario.
WARMUP_DURATION = 2.0
#: The last step's name: the snake tasks' readings (:mod:`mjworm.suite.snake`).
READINGS_STEP = "snake readings"
#: m, where the warm-up runs change slope (each change 1 cm after the one before).
EARLY_CHANGE = 0.01


def warmup_scenario(name: str) -> Scenario:
    """The bundled scenario ``name``, shortened, with its slope changes in its first steps."""
    sc = scenario.load(name, [f"duration={WARMUP_DURATION}"])
    changes = tuple(dataclasses.replace(c, at_mean_distance=EARLY_CHANGE * (i + 1))
                    for i, c in enumerate(sc.ramp.changes))
    return dataclasses.replace(sc, ramp=dataclasses.replace(sc.ramp, changes=changes))


def compile_kernels(backends: Sequence[str] = BACKENDS, names: Sequence[str] | None = None,
                    report: Callable[[str], None] | None = None,
                    starting: Callable[[int, int, str], None] | None = None) -> float:
    """Run every bundled scenario (or ``names``) briefly on each of ``backends``, so that numba
    compiles and caches their kernels; the seconds spent compiling (0 when all were cached).

    Before each of the ``m`` steps (a scenario on an engine, then the snake tasks' readings)
    ``starting(k, m, what)`` is called with its number k (from 1); after it ``report(text)``
    with what compiling it took."""
    names = list(names if names is not None else scenario.list_tasks())
    steps = [(name, backend) for backend in backends for name in names]
    count = len(steps) + 1
    total = 0.0
    for k, (name, backend) in enumerate(steps, start=1):
        if starting is not None:
            starting(k, count, f"{name:<18} [{backend}]")
        start = time.perf_counter()
        with compile_clock() as clock:
            simulate(warmup_scenario(name), backend, record=False)
        total += clock.seconds
        if report is not None:
            report(_compiled(clock.seconds, start))
    if starting is not None:
        starting(count, count, f"{READINGS_STEP:<18} [numba]")
    start = time.perf_counter()
    with compile_clock() as clock:  # the snake tasks' readings (mjworm.suite.snake)
        x = np.stack([-np.arange(3.0), np.zeros(3)], axis=1)
        bending_angles_into(x, np.zeros_like(x), np.empty(1), np.empty(1), np.empty((2, 4)))
    if report is not None:
        report(_compiled(clock.seconds, start))
    return total + clock.seconds


def _compiled(seconds: float, start: float) -> str:
    """What a step took: ``seconds`` compiling, and the wall time since ``start``."""
    return f"compiled {seconds:5.1f} s, {time.perf_counter() - start:5.1f} s in all"
