"""Running a scenario on a backend: the one stepping loop, recording, summary and output files.

Every backend exposes the same small physics interface (``x``, ``v`` of shape (B, N) and
``step(actuator_force, slope_rad) -> spike_force``); :func:`run_loop` drives it with a
:class:`~mjworm.core.loop.ClosedLoop`. The ODE backend is always there; the MuJoCo backend is
imported on demand.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import tempfile
import threading
import time
import weakref
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_EXCEPTION, ThreadPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from mjworm.core.gait import Gait
from mjworm.core.loop import ClosedLoop, Maxima, Physics
from mjworm.core.params import Scenario, max_stable_dt, max_stable_gain
from mjworm.engines.ode import OdePhysics
from mjworm.errors import ParameterError, SimulationDiverged
from mjworm.sim.files import atomic_write
from mjworm.sim.scenario import to_dict

BACKENDS = ("mujoco", "ode")
DEFAULT_BACKEND = "mujoco"


def make_physics(scenario: Scenario, backend: str, x0: np.ndarray) -> Physics:
    """The physics of ``backend`` ("ode" or "mujoco") for the worms starting at x0 (B, N)."""
    if backend == "ode":
        return OdePhysics(scenario.worm, dt=scenario.integration.dt,
                          gravity=scenario.ramp.gravity, x0=x0)
    if backend == "mujoco":
        try:
            from mjworm.engines.mujoco.physics import MujocoPhysics
        except ImportError as exc:
            raise NotImplementedError(
                f"the MuJoCo backend is not available ({exc}); use --backend ode") from exc
        return MujocoPhysics(scenario, x0=x0)
    raise ValueError(f"backend = {backend!r}: must be one of {', '.join(BACKENDS)}")


#: The arrays of trajectory.npz, with their shapes per sample (N points, L = N-1 links).
TRAJECTORY_FIELDS = ("t", "x", "v", "link_length", "link_length_ref", "error_norm", "gain",
                     "actuator_force", "spike_force", "gait_a", "frequency", "slope_deg")


#: Samples a Recorder holds in memory before it appends them to its stream files.
CHUNK_SAMPLES = 100
#: The file describing a stream folder (fields, dtypes, shapes, scenario).
STREAM_MANIFEST = "stream.json"
STREAM_FORMAT = "mjworm-stream/1"


class Recorder:
    """Samples the run every ``record_every`` steps and streams the samples to disk in chunks.

    Each field of :data:`TRAJECTORY_FIELDS` goes to its own raw file ``<field>.bin`` in
    ``stream_dir`` (rows appended in C order, described by ``stream.json``). Only
    ``chunk_samples`` rows are held in memory, so memory stays bounded however long the run,
    and a killed process loses at most the last chunk: :func:`read_stream` reads what is on
    disk. Without ``stream_dir`` the files go to a temporary folder that :meth:`close`
    removes (arrays already returned by :meth:`arrays` stay valid: they are mapped).
    """

    def __init__(self, record_every: int, *, stream_dir: str | os.PathLike | None = None,
                 chunk_samples: int = CHUNK_SAMPLES, metadata: dict[str, Any] | None = None
                 ) -> None:
        self.record_every = max(1, int(record_every))
        self.chunk_samples = max(1, int(chunk_samples))
        self.metadata = dict(metadata or {})
        temporary = stream_dir is None
        if temporary:
            self.stream_dir = Path(tempfile.mkdtemp(prefix="mjworm-stream-"))
        else:
            self.stream_dir = Path(stream_dir)
            self.stream_dir.mkdir(parents=True, exist_ok=True)
        self._buffers: dict[str, np.ndarray] = {}
        self._files: dict[str, Any] = {}
        self._on_disk = dict.fromkeys(TRAJECTORY_FIELDS, 0)
        self._rows = (0, 0)  # (rows on disk before the buffers, rows in the buffers)
        self._finalizer = weakref.finalize(self, _close_stream, self._files,
                                           self.stream_dir if temporary else None)

    @property
    def samples(self) -> int:
        """Number of samples recorded so far."""
        return sum(self._rows)

    def sample(self, t: float, physics: Physics, loop: ClosedLoop,
               spike_force: np.ndarray) -> None:
        """Record the state at time ``t`` (all worms of the batch)."""
        values = {
            "t": t, "x": physics.x, "v": physics.v, "link_length": loop.link_length,
            "link_length_ref": loop.link_length_ref, "error_norm": loop.error_norm,
            "gain": loop.gain, "actuator_force": loop.actuator_force,
            "spike_force": spike_force, "gait_a": loop.gait_a, "frequency": loop.frequency,
            "slope_deg": loop.slope_deg,
        }
        if not self._buffers:
            self._open({k: np.asarray(v) for k, v in values.items()})
        base, count = self._rows
        for key, value in values.items():
            self._buffers[key][count] = value
        self._rows = (base, count + 1)
        if count + 1 >= self.chunk_samples:
            self.flush()

    def _open(self, first: dict[str, np.ndarray]) -> None:
        fields = {k: {"dtype": v.dtype.str, "shape": list(v.shape)} for k, v in first.items()}
        manifest = {"format": STREAM_FORMAT, "fields": fields,
                    "record_every": self.record_every, **self.metadata}
        text = json.dumps(manifest, indent=1, allow_nan=True)
        atomic_write(self.stream_dir / STREAM_MANIFEST, lambda f: f.write(text), mode="w")
        for key, value in first.items():
            self._buffers[key] = np.zeros((self.chunk_samples, *value.shape), value.dtype)
            self._files[key] = open(self.stream_dir / f"{key}.bin", "wb")

    def flush(self) -> None:
        """Append the buffered samples to the stream files (safe to repeat after Ctrl-C)."""
        base, count = self._rows
        end = base + count
        for key, handle in self._files.items():
            done = self._on_disk[key]
            if done < end:
                rows = self._buffers[key][done - base:count]
                handle.seek(done * rows[0].nbytes)
                handle.write(rows.tobytes())
                handle.flush()
                self._on_disk[key] = end
        self._rows = (end, 0)

    def arrays(self, worm: int | None = 0) -> dict[str, np.ndarray]:
        """The recorded arrays, time first; of one worm, or (T, B, ...) for ``worm=None``.

        They are mapped from the stream files (copy-on-write), not held in memory.
        """
        self.flush()
        if not self._buffers:
            return {key: np.zeros((0,)) for key in TRAJECTORY_FIELDS}
        shapes = {k: (b.dtype, b.shape[1:]) for k, b in self._buffers.items()}
        return _map_stream(self.stream_dir, shapes, self._rows[0], worm)

    def close(self) -> None:
        """Flush, close the stream files, and remove the folder if it is a temporary one."""
        if self._buffers:
            self.flush()
        self._finalizer()


def _close_stream(files: dict[str, Any], temporary: Path | None) -> None:
    for handle in files.values():
        handle.close()
    files.clear()
    if temporary is not None:
        shutil.rmtree(temporary, ignore_errors=True)


def _map_stream(folder: Path, shapes: dict[str, tuple[np.dtype, tuple[int, ...]]], rows: int,
                worm: int | None) -> dict[str, np.ndarray]:
    out = {}
    for key, (dtype, shape) in shapes.items():
        if rows == 0:
            array = np.zeros((0, *shape), dtype)
        else:
            array = np.asarray(np.memmap(folder / f"{key}.bin", dtype=dtype, mode="c",
                                         shape=(rows, *shape)))
        out[key] = array if key == "t" or worm is None else array[:, worm]
    return out


def read_stream(stream_dir: str | os.PathLike, worm: int | None = 0) -> dict[str, np.ndarray]:
    """The samples a :class:`Recorder` streamed to ``stream_dir``, e.g. of a killed run.

    Every field is cut to the number of complete samples that all fields have on disk.
    Raises FileNotFoundError if the folder holds no stream.
    """
    folder = Path(stream_dir)
    manifest = json.loads((folder / STREAM_MANIFEST).read_text(encoding="utf-8"))
    if manifest.get("format") != STREAM_FORMAT:
        raise ValueError(f"{folder}: not an {STREAM_FORMAT} stream")
    shapes = {k: (np.dtype(f["dtype"]), tuple(f["shape"]))
              for k, f in manifest["fields"].items()}
    rows = min((folder / f"{k}.bin").stat().st_size // max(1, dtype.itemsize * math.prod(shape))
               for k, (dtype, shape) in shapes.items())
    return _map_stream(folder, shapes, rows, worm)


@dataclass
class RunStats:
    """The largest loads over every integration step, per worm, and how far the run got."""

    maxima: Maxima
    steps: int = 0
    t: float = 0.0

    @property
    def max_spike_force(self) -> np.ndarray:
        """N, the largest spike force on any point, per worm (B,)."""
        return self.maxima.spike_force.max(axis=1)

    @property
    def max_abs_actuator_force(self) -> np.ndarray:
        """N, the largest |u| on any link, per worm (B,)."""
        return self.maxima.actuator_force.max(axis=1)

    @property
    def gain_max(self) -> np.ndarray:
        """N/m, the largest gain k, per worm (B,)."""
        return self.maxima.gain


@dataclass
class RunResult:
    """A finished (or interrupted, or diverged) run of one worm."""

    scenario: Scenario
    backend: str
    summary: dict[str, Any]
    trajectory: dict[str, np.ndarray]
    error: str | None = None
    interrupted: bool = False
    loop: ClosedLoop | None = field(default=None, repr=False)


StepHook = Callable[[float, Physics, ClosedLoop, np.ndarray, np.ndarray], None]


def run_loop(scenario: Scenario, physics: Physics, loop: ClosedLoop, *,
             recorder: Recorder | None = None, on_step: StepHook | None = None,
             progress: Callable[[float], None] | None = None) -> RunStats:
    """Step ``physics`` under ``loop`` for the scenario's duration; returns the run's maxima.

    The steps run compiled (:meth:`ClosedLoop.advance`) between the events the runner needs:
    a record sample, a progress report, and every step of an ``on_step`` hook, which is called
    after each step in Python except in its idle span: a hook with a method
    ``idle_span() -> (t_first, t_last)`` declares that it does nothing for steps ending
    strictly between those times. The result does not depend on where the stretches end.

    Every ``record_dt`` (after recording the sample) it checks that the state, the forces and
    the gain are finite, and that the gain is below the stability limit of the explicit step
    (:func:`mjworm.core.params.max_stable_gain`); else it raises :class:`SimulationDiverged`.
    """
    dt = scenario.integration.dt
    steps = int(math.ceil(scenario.duration / dt - 1e-9))
    stats = RunStats(maxima=loop.new_maxima())
    check_every = (recorder.record_every if recorder is not None
                   else max(1, round(scenario.integration.record_dt / dt)))
    guard = DivergenceGuard(scenario)
    progress_every = max(1, steps // 200)
    if recorder is not None:
        loop.measure(0.0, physics.x, physics.v)
        recorder.sample(0.0, physics, loop, np.zeros_like(physics.x))
    idle_first, idle_end = hook_idle_steps(on_step, dt, steps)
    step = 0
    with np.errstate(all="ignore"):  # a divergence is detected and reported by the guard
        while step < steps:
            hooked = on_step is not None and not idle_first <= step < idle_end
            if hooked:
                stop = step + 1
            else:  # inside the idle span, which is every step when there is no hook
                stop = idle_end
                if progress is not None:
                    stop = min(stop, (step // progress_every + 1) * progress_every)
            step, _ = loop.advance(physics, step, stop, stats.maxima, record_every=check_every)
            t = step * dt
            stats.steps = step
            stats.t = t
            if hooked:
                on_step(t, physics, loop, physics.spike_force, loop.actuator_force)
            if step % check_every == 0:
                if recorder is not None:
                    loop.measure(t, physics.x, physics.v)
                    recorder.sample(t, physics, loop, physics.spike_force)
                guard.check(t, physics, loop, physics.spike_force)
            if progress is not None and step % progress_every == 0:
                progress(t)
        guard.check(stats.t, physics, loop, physics.spike_force)
    return stats


def hook_idle_steps(on_step: StepHook | None, dt: float, steps: int) -> tuple[int, int]:
    """The steps ``[first, end)`` an ``on_step`` hook lets run compiled (see :func:`run_loop`).

    Step ``s`` ends at ``(s + 1) dt``; it is idle when that lies strictly inside the hook's
    ``idle_span()``. No hook is idle throughout, ``(0, steps)``; a hook without that method is
    never idle, ``(steps, steps)``.
    """
    if on_step is None:
        return 0, steps
    idle_span = getattr(on_step, "idle_span", None)
    if idle_span is None:
        return steps, steps
    t_first, t_last = idle_span()
    first = _steps_ending_before(t_first, dt, steps, inclusive=True)
    end = _steps_ending_before(t_last, dt, steps, inclusive=False)
    return (first, end) if end > first else (steps, steps)


def _steps_ending_before(t: float, dt: float, steps: int, *, inclusive: bool) -> int:
    """How many of the steps ``0 .. steps-1`` end before ``t`` (at ``t`` too if inclusive)."""
    def ends_before(k: int) -> bool:  # does step k - 1 end before t?
        return k * dt <= t if inclusive else k * dt < t

    count = min(steps, max(0, math.floor(t / dt)))
    while count > 0 and not ends_before(count):
        count -= 1
    while count < steps and ends_before(count + 1):
        count += 1
    return count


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


class DivergenceGuard:
    """The checks of :func:`run_loop` every ``record_dt``: finite quantities, and a gain the
    explicit step can take. :meth:`check` raises :class:`SimulationDiverged`."""

    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        self.dt = scenario.integration.dt
        self.gain_limit = max_stable_gain(scenario.worm, scenario.controller, self.dt)
        self.t_ok = 0.0

    def check(self, t: float, physics: Physics, loop: ClosedLoop, spike: np.ndarray) -> None:
        quantities = (("position x", "mass", physics.x), ("velocity v", "mass", physics.v),
                      ("actuator force u", "link", loop.actuator_force),
                      ("gain k", "", loop.gain), ("spike force F_Z", "mass", spike))
        bad = [(name, part, np.asarray(value)) for name, part, value in quantities
               if not np.all(np.isfinite(value))]
        if bad:
            name, part, value = bad[0]
            index = np.unravel_index(int(np.argmin(np.isfinite(value))), value.shape)
            where = _where(index, part, loop.batch)
            also = f"; also not finite: {', '.join(b[0] for b in bad[1:])}" if bad[1:] else ""
            raise SimulationDiverged(t, f"{name} is {value[index]}{where}",
                                     f"all finite at t = {self.t_ok:.6g} s{also}")
        worm = int(np.argmax(loop.gain))
        gain = float(loop.gain[worm])
        if gain > self.gain_limit:
            sc = self.scenario
            suggestion = max_stable_dt(sc.worm, sc.controller, 2.0 * gain)
            where = f" of worm {worm}" if loop.batch > 1 else ""
            raise SimulationDiverged(
                t, f"gain k = {gain:.1f} N/m{where} is above {self.gain_limit:.1f} N/m, the "
                f"stability limit of the explicit step dt = {self.dt:g} s",
                f"see mjworm.core.params.max_stable_dt; use integration.dt <= {suggestion:.2g} s")
        self.t_ok = t


def _where(index: tuple[int, ...], part: str, batch: int) -> str:
    """`` (worm b, mass i)`` for an index into a (B, ...) array; links are numbered from 1."""
    words = [f"worm {index[0]}"] if batch > 1 else []
    if part and len(index) > 1:
        words.append(f"{part} {index[1] + (1 if part == 'link' else 0)}")
    return f" ({', '.join(words)})" if words else ""


def simulate(scenario: Scenario, backend: str = "ode", *,
             gaits: Sequence[Gait] | None = None,
             progress: Callable[[float], None] | None = None,
             record: bool = True, stream_dir: str | os.PathLike | None = None) -> RunResult:
    """Run one worm (the scenario's gait) and return its summary and trajectory.

    A divergence or Ctrl-C ends the run early; what was computed is still returned, with
    ``error`` or ``interrupted`` set. The trajectory is streamed to ``stream_dir`` as it is
    computed (to a temporary folder if None, removed at the end); the returned arrays are
    mapped from those files, so memory stays bounded however long the run.
    """
    loop = ClosedLoop(scenario, gaits)
    physics = make_physics(scenario, backend, loop.initial_positions())
    dt = scenario.integration.dt
    recorder = None
    if record:
        recorder = Recorder(round(scenario.integration.record_dt / dt), stream_dir=stream_dir,
                            metadata={"backend": backend, "scenario": to_dict(scenario)})
    start = time.perf_counter()
    error = None
    interrupted = False
    stats = None
    try:
        stats = run_loop(scenario, physics, loop, recorder=recorder, progress=progress)
    except SimulationDiverged as exc:
        error = str(exc)
    except KeyboardInterrupt:
        interrupted = True
    wall = time.perf_counter() - start
    trajectory = {}
    if recorder is not None:
        trajectory = recorder.arrays(0)
        recorder.close()
    summary = summarize(scenario, backend, loop, physics, trajectory, stats, wall)
    if error:
        summary["error"] = error
    if interrupted:
        summary["interrupted"] = True
    return RunResult(scenario=scenario, backend=backend, summary=summary,
                     trajectory=trajectory, error=error, interrupted=interrupted, loop=loop)


def summarize(scenario: Scenario, backend: str, loop: ClosedLoop, physics: Physics,
              trajectory: dict[str, np.ndarray], stats: RunStats | None,
              wall_time: float, worm: int = 0) -> dict[str, Any]:
    """The summary.json fields of worm ``worm``."""
    x0 = loop.initial_positions()[worm]
    x = physics.x[worm]
    if stats is None and trajectory.get("spike_force") is not None and len(trajectory["t"]):
        max_spike = float(np.max(trajectory["spike_force"]))
        max_u = float(np.max(np.abs(trajectory["actuator_force"])))
        gain_max = float(np.max(trajectory["gain"]))
        t_end = float(trajectory["t"][-1])
    elif stats is not None:
        max_spike = float(stats.max_spike_force[worm])
        max_u = float(stats.max_abs_actuator_force[worm])
        gain_max = float(stats.gain_max[worm])
        t_end = stats.t
    else:
        max_spike = max_u = gain_max = float("nan")
        t_end = 0.0
    return {
        "name": scenario.name,
        "backend": backend,
        "t_end": t_end,
        "head_distance": float(x[0] - x0[0]),
        "mean_distance": float(np.mean(x) - np.mean(x0)),
        "max_spike_force": max_spike,
        "max_abs_actuator_force": max_u,
        "gain_final": float(loop.gain[worm]),
        "gain_max": gain_max,
        "gait_changes": loop.gait_changes[worm],
        "slope_changes": loop.slope_changes[worm],
        "wall_time_s": wall_time,
        "scenario": to_dict(scenario),
    }


def write_outputs(result: RunResult, out_dir: str | os.PathLike) -> dict[str, Path]:
    """Write ``summary.json`` and ``trajectory.npz`` atomically into ``out_dir``."""
    out = Path(out_dir)
    summary_path = out / "summary.json"
    trajectory_path = out / "trajectory.npz"
    atomic_write(trajectory_path, lambda f: np.savez_compressed(f, **result.trajectory))
    text = json.dumps(result.summary, indent=2, allow_nan=True)
    atomic_write(summary_path, lambda f: f.write(text + "\n"), mode="w")
    return {"summary": summary_path, "trajectory": trajectory_path}
