"""Batches of worms: one gait each, split into shards that run side by side in threads."""

from __future__ import annotations

import os
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_EXCEPTION, ThreadPoolExecutor, wait
from dataclasses import dataclass

from mjworm.core.gait import Gait
from mjworm.core.loop import ClosedLoop, Physics
from mjworm.core.params import Scenario
from mjworm.errors import ParameterError
from mjworm.sim.results import RunStats
from mjworm.sim.run import StepHook, make_physics, run_loop


def available_threads() -> int:
    """The CPU cores this process may use (its affinity mask where the OS has one)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


@dataclass
class BatchShard:
    """One part of a batch (see :func:`run_batch`): its gaits, loop, physics, hook, maxima."""

    gaits: list[Gait]
    loop: ClosedLoop
    physics: Physics
    hook: StepHook | None = None
    stats: RunStats | None = None  # set when the shard has run


class _Cancelled(Exception):
    """Raised inside a shard's thread when another shard failed or the user interrupted."""


def batch_shards(scenario: Scenario, backend: str, gaits: Sequence[Gait], *,
                 threads: int | None = None,
                 make_hook: Callable[[ClosedLoop], StepHook] | None = None
                 ) -> list[BatchShard]:
    """Split a batch of worms (one gait each) into ``threads`` shards, in gait order.

    Each shard is a batch of its own: one ClosedLoop and one physics (for MuJoCo one model
    with a chain per worm). ``threads`` defaults to every core this process may use;
    ``make_hook(loop)`` gives a shard its ``on_step`` hook.
    """
    gait_list = list(gaits)
    if not gait_list:
        raise ValueError("a batch needs at least one gait")
    threads = available_threads() if threads is None else threads
    if isinstance(threads, bool) or not isinstance(threads, int) or threads < 1:
        raise ParameterError("threads", threads, "must be an integer >= 1")
    count = min(threads, len(gait_list))
    bounds = [round(i * len(gait_list) / count) for i in range(count + 1)]
    shards = []
    for i in range(count):
        part = gait_list[bounds[i]:bounds[i + 1]]
        loop = ClosedLoop(scenario, part)
        physics = make_physics(scenario, backend, loop.initial_positions())
        hook = make_hook(loop) if make_hook is not None else None
        shards.append(BatchShard(gaits=part, loop=loop, physics=physics, hook=hook))
    return shards


def run_shards(scenario: Scenario, shards: Sequence[BatchShard], *,
               progress: Callable[[float], None] | None = None) -> list[BatchShard]:
    """Run each shard's :func:`run_loop` in a thread of its own, side by side.

    The compiled stretches release the GIL, so the shards use as many cores. The worms do
    not interact, so the result is that of one batch of all of them. ``progress`` gets the
    simulated time the slowest shard has reached. A shard's error (or Ctrl-C) stops the
    others at their next progress report and is raised.
    """
    reached = [0.0] * len(shards)
    lock = threading.Lock()
    cancelled = threading.Event()

    def run(index: int) -> BatchShard:
        def report(t: float) -> None:
            if cancelled.is_set():
                raise _Cancelled
            with lock:
                reached[index] = t
                if progress is not None:
                    progress(min(reached))

        shard = shards[index]
        shard.stats = run_loop(scenario, shard.physics, shard.loop, on_step=shard.hook,
                               progress=report)
        return shard

    if len(shards) == 1:
        return [run(0)]
    with ThreadPoolExecutor(len(shards), thread_name_prefix="mjworm-shard") as pool:
        futures = [pool.submit(run, index) for index in range(len(shards))]
        try:
            wait(futures, return_when=FIRST_EXCEPTION)
            for future in futures:
                if future.done() and future.exception() is not None:
                    cancelled.set()
                    future.result()  # raises the shard's error
            return [future.result() for future in futures]
        except BaseException:
            cancelled.set()  # the other shards stop at their next progress report
            raise


def run_batch(scenario: Scenario, backend: str, gaits: Sequence[Gait], *,
              threads: int | None = None,
              make_hook: Callable[[ClosedLoop], StepHook] | None = None,
              progress: Callable[[float], None] | None = None) -> list[BatchShard]:
    """Run many worms, one gait each, as ``threads`` shards side by side; returns the shards.

    :func:`batch_shards` then :func:`run_shards`.
    """
    shards = batch_shards(scenario, backend, gaits, threads=threads, make_hook=make_hook)
    return run_shards(scenario, shards, progress=progress)
