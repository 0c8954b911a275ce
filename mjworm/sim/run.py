"""Running a scenario on an engine: the run's loop over compiled stretches, its guard, and
:func:`simulate`, which returns the summary and trajectory of one worm.

Every engine offers the :class:`mjworm.core.loop.Physics` interface; :func:`run_loop` drives it
with a :class:`~mjworm.core.loop.ClosedLoop`. The ODE engine is always there; the MuJoCo
engine is imported on demand (it needs the MuJoCo library).
"""

from __future__ import annotations

import math
import os
import signal
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from mjworm.core.gait import Gait
from mjworm.core.kernel import CompileClock, compile_clock
from mjworm.core.loop import ClosedLoop, Physics, Samples, StopReason, body_named
from mjworm.core.params import Scenario, checked_scenario
from mjworm.engines.mujoco.physics import MujocoPhysics
from mjworm.engines.mujoco.planar import PlanarMujocoPhysics
from mjworm.engines.ode import OdePhysics
from mjworm.engines.ode_planar import PlanarOdePhysics
from mjworm.errors import SimulationDiverged
from mjworm.sim import BACKENDS
from mjworm.sim.recording import Recorder
from mjworm.sim.results import Instant, RunResult, RunStats, summarize
from mjworm.sim.scenario import step_count, to_dict


def _line_ode(scenario: Scenario, x0: np.ndarray) -> OdePhysics:
    return OdePhysics(scenario.worm, dt=scenario.integration.dt, gravity=scenario.ramp.gravity,
                      x0=x0, ground=scenario.ground, scheme=scenario.integration.scheme,
                      saturation=scenario.transition.actuator_saturation)


#: The engine of each body (``worm.body``) and backend, built from (scenario, x0).
ENGINES: dict[tuple[str, str], Callable[[Scenario, np.ndarray], Physics]] = {
    ("line", "ode"): _line_ode,
    ("line", "mujoco"): lambda scenario, x0: MujocoPhysics(scenario, x0=x0),
    ("planar", "ode"): lambda scenario, x0: PlanarOdePhysics(scenario, x0=x0),
    ("planar", "mujoco"): lambda scenario, x0: PlanarMujocoPhysics(scenario, x0=x0),
}


def make_physics(scenario: Scenario, backend: str, x0: np.ndarray) -> Physics:
    """The physics of ``backend`` ("ode" or "mujoco") for the scenario's body, the worms
    starting at x0 (the body's positions: (B, N) on the line, (B, N, 2) on the plane)."""
    if backend not in BACKENDS:
        raise ValueError(f"backend = {backend!r}: must be one of {', '.join(BACKENDS)}")
    return ENGINES[scenario.worm.body, backend](scenario, x0)


StepHook = Callable[[float, Physics, ClosedLoop, np.ndarray, np.ndarray], None]


class _DeferredSignals:
    """Ctrl-C and SIGTERM held back while the loop steps, delivered where the state is whole.

    In the main thread, the Python handlers of SIGINT and SIGTERM are replaced by one that
    notes the signal; :func:`run_loop` stops at the end of the running stretch, records the
    state there, and :meth:`deliver` calls the original handler (which raises
    KeyboardInterrupt). Elsewhere (a worker thread) nothing changes.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        self.pending: list[int] = []
        self.previous: dict[int, Callable[..., Any]] = {}

    def __enter__(self) -> _DeferredSignals:
        if threading.current_thread() is threading.main_thread():
            for signum in self.SIGNALS:
                handler = signal.getsignal(signum)
                if callable(handler):
                    self.previous[signum] = handler
                    signal.signal(signum, self._note)
        return self

    def _note(self, signum: int, frame: object) -> None:
        self.pending.append(signum)

    def deliver(self) -> None:
        """Call the original handler of each signal that arrived."""
        while self.pending:
            signum = self.pending.pop(0)
            self.previous[signum](signum, None)

    def __exit__(self, *exc_info: object) -> None:
        for signum, handler in self.previous.items():
            signal.signal(signum, handler)


def run_loop(scenario: Scenario, physics: Physics, loop: ClosedLoop, *,
             recorder: Recorder | None = None, on_step: StepHook | None = None,
             progress: Callable[[float], None] | None = None,
             stats: RunStats | None = None) -> RunStats:
    """Step ``physics`` under ``loop`` for the scenario's duration; returns the run's maxima.

    The steps run compiled (:meth:`ClosedLoop.advance`) between the events the runner needs:
    a record sample, a progress report, and every step of an ``on_step`` hook, which is called
    after each step in Python except in its idle span: a hook with a method
    ``idle_span() -> (t_first, t_last)`` declares that it does nothing for steps ending
    strictly between those times. The result does not depend on where the stretches end.

    Every ``record_dt`` (after recording the sample) it checks that the state, the forces and
    the gain are finite, and that the gain is below the stability limit of the scheme's step
    (:func:`mjworm.core.params.max_stable_gain`); else it raises :class:`SimulationDiverged`.
    Outside a hook's steps the compiled stretches take those samples and checks themselves
    (:class:`mjworm.core.loop.Samples`, into the recorder's chunk buffers) and return only
    for a full chunk, a failed check, or at the latest every :data:`STRETCH_WORM_STEPS`
    worm-steps; the samples are bitwise those taken in Python.
    The final state is always recorded, also when record_dt does not divide the duration.
    Ctrl-C or SIGTERM stops the run at the end of a stretch: the state there is recorded and
    checked, then KeyboardInterrupt is raised. ``stats`` (filled in place, so that a caller
    has it after an exception) always describes the state the physics is in.
    """
    dt = scenario.integration.dt
    steps = step_count(scenario)
    stats = stats if stats is not None else RunStats(maxima=loop.new_maxima())
    check_every = (recorder.record_every if recorder is not None
                   else scenario.integration.record_every)
    guard = DivergenceGuard(scenario)
    progress_every = max(1, steps // 200)
    # a stretch ends at least this often, for Ctrl-C and SIGTERM
    stretch = max(check_every, STRETCH_WORM_STEPS // max(1, loop.batch))
    stats.last_finite = Instant.capture(stats.t, stats.steps, physics.x, loop.gain,
                                        stats.maxima)
    samples = _samples(loop, recorder, guard.gain_limit)
    marks = sorted(m for m in loop.body.marks(scenario, loop) if 0 <= m <= steps)
    if marks and marks[0] == 0:
        stats.marked[0] = np.array(physics.x)

    def record(step: int, spike_force: np.ndarray | None = None) -> None:
        """A sample taken in Python, the way the compiled loop takes them."""
        if recorder is not None:
            loop.sample(samples, step, physics, stats.maxima, spike_force)
            if recorder.full:
                recorder.flush()

    record(0, np.zeros_like(physics.ground_force))
    idle_first, idle_end = hook_idle_steps(on_step, dt, steps)
    step = 0
    checked = -1  # the steps of the last check the loop made
    # a divergence is detected and reported by the guard
    with _DeferredSignals() as signals, np.errstate(all="ignore"):
        while step < steps and not signals.pending:
            hooked = on_step is not None and not idle_first <= step < idle_end
            if hooked:  # one step, then the hook, then the sample and check here
                step, _ = loop.advance(physics, step, step + 1, stats.maxima,
                                       record_every=check_every)
            else:  # inside the idle span, which is every step when there is no hook
                stop = min(idle_end, step + stretch)
                if progress is not None:
                    stop = min(stop, (step // progress_every + 1) * progress_every)
                for mark in marks:  # the body keeps the positions there
                    if mark > step:
                        stop = min(stop, mark)
                        break
                try:
                    step, reason = loop.advance(physics, step, stop, stats.maxima,
                                                record_every=check_every, samples=samples)
                finally:  # also before an engine's fault: the last instant the loop checked
                    checked = _take_checked(samples, checked, guard, stats)
            t = step * dt
            stats.steps = step
            stats.t = t
            if step in marks and step not in stats.marked:
                stats.marked[step] = np.array(physics.x)
            if not hooked:
                if reason == StopReason.RECORD:  # the samples are full, or a check failed
                    if recorder is not None:
                        recorder.flush()
                    guard.check(t, physics, loop, stats)
            else:
                on_step(t, physics, loop, physics.ground_force, loop.actuator_force)
                if step % check_every == 0:
                    record(step)
                    guard.check(t, physics, loop, stats)
            if progress is not None and step % progress_every == 0:
                progress(t)
        if step % check_every != 0:  # the final state, between two record times
            record(step)
        guard.check(stats.t, physics, loop, stats)
        signals.deliver()
    return stats


def _take_checked(samples: Samples, checked: int, guard: DivergenceGuard,
                  stats: RunStats) -> int:
    """The steps of the last instant the compiled loop checked; a new one becomes the run's
    last finite instant."""
    if samples.checked_steps[0] == checked:
        return checked
    guard.t_ok = float(samples.checked_t[0])
    stats.last_finite = Instant.capture(guard.t_ok, int(samples.checked_steps[0]),
                                        samples.checked_x, samples.checked_gain,
                                        samples.checked_maxima)
    return int(samples.checked_steps[0])


#: Worm-steps after which a stretch of :func:`run_loop` returns to Python at the latest.
STRETCH_WORM_STEPS = 50_000


def _samples(loop: ClosedLoop, recorder: Recorder | None, gain_limit: float) -> Samples:
    """The compiled loop's record samples (into the recorder's buffers) and checks."""
    columns, count = {}, np.zeros(1, dtype=np.int64)
    if recorder is not None:
        recorder.open(loop.sample_shapes())
        columns, count = recorder.columns, recorder.count
    return loop.new_samples(columns, count, gain_limit=gain_limit, record=recorder is not None)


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


class DivergenceGuard:
    """The checks of :func:`run_loop` every ``record_dt``: finite quantities, and a gain the
    scheme's step can take. :meth:`check` raises :class:`SimulationDiverged`."""

    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        self.dt = scenario.integration.dt
        self.scheme = scenario.integration.scheme
        self.body = body_named(scenario.worm.body)
        self.gain_limit = self.body.gain_limit(scenario)
        self.t_ok = 0.0

    def check(self, t: float, physics: Physics, loop: ClosedLoop,
              stats: RunStats | None = None) -> None:
        """Raise SimulationDiverged, or note the instant as finite (in ``stats.last_finite``)."""
        quantities = self.body.checked_quantities(physics, loop)
        bad = [(name, part, np.asarray(value)) for name, part, value in quantities
               if not np.all(np.isfinite(value))]
        if bad:
            name, part, value = bad[0]
            index = np.unravel_index(int(np.argmin(np.isfinite(value))), value.shape)
            where = _where(index, part, loop.batch)
            also = f"; also not finite: {', '.join(b[0] for b in bad[1:])}" if bad[1:] else ""
            raise SimulationDiverged(t, f"{name} is {value[index]}{where}",
                                     f"all finite at t = {self.t_ok:.6g} s{also}")
        runaway = self.body.runaway(self.scenario, physics)
        if runaway:
            raise SimulationDiverged(t, runaway, f"within bounds at t = {self.t_ok:.6g} s")
        worm = int(np.argmax(loop.gain))
        gain = float(loop.gain[worm])
        if gain > self.gain_limit:
            where = f" of worm {worm}" if loop.batch > 1 else ""
            raise SimulationDiverged(
                t, f"gain k = {gain:.1f} N/m{where} is above {self.gain_limit:.1f} N/m, the "
                f"stability limit of the {self.scheme} step dt = {self.dt:g} s",
                self.body.gain_advice(self.scenario, gain))
        self.t_ok = t
        if stats is not None:
            stats.last_finite = Instant.capture(t, stats.steps, physics.x, loop.gain,
                                                stats.maxima)


def _where(index: tuple[int, ...], part: str, batch: int) -> str:
    """`` (worm b, mass i)`` for an index into a (B, ...) array; links are numbered from 1."""
    words = [f"worm {index[0]}"] if batch > 1 else []
    if part and len(index) > 1:
        words.append(f"{part} {index[1] + (1 if part == 'link' else 0)}")
    return f" ({', '.join(words)})" if words else ""


def simulate(scenario: Scenario, backend: str = "ode", *,
             gaits: Sequence[Gait] | None = None,
             progress: Callable[[float], None] | None = None,
             record: bool = True, stream_dir: str | os.PathLike | None = None,
             on_compile: Callable[[], None] | None = None) -> RunResult:
    """Run one worm (the scenario's gait) and return its summary and trajectory.

    A divergence or Ctrl-C ends the run early; what was computed is still returned, with
    ``error`` or ``interrupted`` set. The trajectory is streamed to ``stream_dir`` as it is
    computed (to a temporary folder if None, removed at the end); the returned arrays are
    mapped from those files, so memory stays bounded however long the run.

    The summary's ``compile_time_s`` is the time numba spent compiling kernels (0 once they
    are cached, after the first run on a machine or ``mjworm compile``), ``simulation_time_s``
    the wall time of the steps without it; ``on_compile`` is called as compiling starts.
    """
    checked_scenario(scenario)
    if backend not in BACKENDS:
        raise ValueError(f"backend = {backend!r}: must be one of {', '.join(BACKENDS)}")
    if progress is not None and not callable(progress):
        raise TypeError(f"progress = {progress!r}: must be None or a callable of t (s)")
    if not isinstance(record, bool):
        raise TypeError(f"record = {record!r}: must be True or False")
    if stream_dir is not None and not isinstance(stream_dir, str | os.PathLike):
        raise TypeError(f"stream_dir = {stream_dir!r}: must be None or a path")
    if gaits is not None and (isinstance(gaits, str | bytes) or not all(
            isinstance(g, Gait) for g in gaits)):
        raise TypeError(f"gaits = {gaits!r}: must be None or a sequence of mjworm.core.gait.Gait")
    if on_compile is not None and not callable(on_compile):
        raise TypeError(f"on_compile = {on_compile!r}: must be None or a callable")
    step_count(scenario)  # a duration that is no whole number of steps, before any work
    with compile_clock(on_compile) as clock:
        return _simulate(scenario, backend, gaits, progress, record, stream_dir, clock)


def _simulate(scenario: Scenario, backend: str, gaits: Sequence[Gait] | None,
              progress: Callable[[float], None] | None, record: bool,
              stream_dir: str | os.PathLike | None, clock: CompileClock) -> RunResult:
    """:func:`simulate`, its compile time measured by ``clock``."""
    loop = ClosedLoop(scenario, gaits)
    physics = make_physics(scenario, backend, loop.initial_positions())
    recorder = None
    if record:
        recorder = Recorder(scenario.integration.record_every, stream_dir=stream_dir,
                            metadata={"backend": backend, "scenario": to_dict(scenario)})
    start = time.perf_counter()
    compiled_before = clock.seconds
    error = None
    interrupted = diverged = False
    stats = RunStats(maxima=loop.new_maxima())
    try:
        run_loop(scenario, physics, loop, recorder=recorder, progress=progress, stats=stats)
    except SimulationDiverged as exc:
        error = str(exc)
        diverged = True
    except KeyboardInterrupt:
        interrupted = True
    except OSError as exc:  # the trajectory stream cannot be written (e.g. a full disk)
        if recorder is None:
            raise
        error = (f"writing the trajectory to {recorder.stream_dir} failed at t = {stats.t:.6g} s "
                 f"({exc.strerror or exc}); the run stopped there")
    wall = time.perf_counter() - start
    trajectory = {}
    if recorder is not None:
        trajectory = recorder.arrays(0)
        recorder.close()
    summary = summarize(scenario, backend, loop, physics, trajectory, stats, wall,
                        diverged=diverged)
    summary = _with_times(summary, compile_time=clock.seconds,
                          simulation_time=wall - (clock.seconds - compiled_before))
    if error:
        summary["error"] = error
    if interrupted:
        summary["interrupted"] = True
    return RunResult(scenario=scenario, backend=backend, summary=summary,
                     trajectory=trajectory, error=error, interrupted=interrupted, loop=loop)


def _with_times(summary: dict[str, Any], *, compile_time: float,
                simulation_time: float) -> dict[str, Any]:
    """``summary`` with ``compile_time_s`` and ``simulation_time_s`` after ``wall_time_s``."""
    timed: dict[str, Any] = {}
    for key, value in summary.items():
        timed[key] = value
        if key == "wall_time_s":
            timed["compile_time_s"] = compile_time
            timed["simulation_time_s"] = max(simulation_time, 0.0)
    return timed


