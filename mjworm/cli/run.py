"""``mjworm run``: simulate a scenario, write summary.json and trajectory.npz."""

from __future__ import annotations

import argparse
import contextlib
import importlib
import math
import re
import shutil
import signal
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from mjworm.cli.options import (
    EXIT_FAILED,
    EXIT_INTERRUPTED,
    add_backend,
    add_out,
    add_quiet,
    add_scenario,
    add_video,
    check_output,
    check_writable_file,
    lock_folder,
    path_argument,
    print_error,
)
from mjworm.errors import UsageError

if TYPE_CHECKING:
    from mjworm.core.params import Scenario
    from mjworm.sim import run as runner

NAME = "run"
HELP = "simulate a scenario and write summary.json, trajectory.npz"

#: The files of a result in an output folder; the stream folder exists only while a run is
#: going, or after it was killed (read it with :func:`mjworm.sim.run.read_stream`).
RESULT_FILES = ("summary.json", "trajectory.npz")
STREAM_NAME = "trajectory.stream"  # mjworm.sim.results.STREAM_NAME, kept here for a light import

_SAFE_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.+=,-]*")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``mjworm run``."""
    add_scenario(parser)
    add_backend(parser)
    add_out(parser, "output folder (default: runs/<scenario name>)",
            force="replace an existing result")
    parser.add_argument("--plots", action="store_true", help="write PNG figures like the paper's")
    parser.add_argument("--video", type=path_argument, default=None, metavar="FILE.mp4",
                        help="render the run to a video (.mp4, .mkv, .mov, .avi or .gif)")
    add_video(parser)
    add_quiet(parser)


#: Where a forced run that did not complete leaves its partial result, beside the old one.
PARTIAL_NAME = "partial"


def _prepare_output(out: Path, force: bool) -> Path:
    """Check the (locked) output folder; returns the fresh stream folder in it."""
    check_output(out, (*RESULT_FILES, STREAM_NAME), force)
    stream = out / STREAM_NAME
    if stream.exists() and (out / RESULT_FILES[0]).exists() \
            and not (out / RESULT_FILES[1]).exists():
        # the samples of the result there (an interrupted run that kept its stream): a new
        # run would stream into that folder, so it cannot replace that result in place
        raise UsageError(f"--out {out}: its result keeps its samples in {stream}, which a new "
                         "run cannot replace in place, not even with --force; use another "
                         "--out, or remove the folder")
    if stream.exists():  # only with --force: the stream of an earlier, killed run
        shutil.rmtree(stream)
    return stream


class _Terminated(KeyboardInterrupt):
    """SIGTERM, handled like Ctrl-C: the run stops and saves what it computed."""


class _Signals:
    """Ctrl-C and SIGTERM during ``mjworm run``: each raises KeyboardInterrupt while
    :attr:`armed` (the simulation, the assembly of trajectory.npz), and is only counted
    otherwise (the few milliseconds that write summary.json), so that however often the run
    is interrupted, it leaves a readable result or says exactly where it is."""

    def __init__(self) -> None:
        self.armed = True
        self.count = 0
        self.previous: dict[int, object] = {}

    def __enter__(self) -> _Signals:
        for signum in (signal.SIGINT, signal.SIGTERM):
            self.previous[signum] = signal.signal(signum, self._handle)
        return self

    def _handle(self, signum: int, frame: object) -> None:
        self.count += 1
        if self.armed:
            raise _Terminated if signum == signal.SIGTERM else KeyboardInterrupt

    def __exit__(self, *exc_info: object) -> None:
        for signum, handler in self.previous.items():
            signal.signal(signum, handler)


#: An interrupted run assembles trajectory.npz only from a stream of at most this many bytes
#: (a few seconds of compression); a longer one keeps its samples in trajectory.stream/, which
#: ``mjworm plot``, ``render`` and ``view`` read as they read trajectory.npz.
PROMPT_ASSEMBLY_BYTES = 32 * 2**20


def fresh_partial(out: Path) -> Path:
    """The folder for a partial result beside the result in ``out``: ``partial``, or
    ``partial-2``, ``partial-3``, ... when the earlier ones hold an earlier partial result
    (which is kept)."""
    k = 1
    while True:
        folder = out / (PARTIAL_NAME if k == 1 else f"{PARTIAL_NAME}-{k}")
        if not folder.exists() or folder.is_dir() and not any(folder.iterdir()):
            return folder  # (a file of that name is passed over, like a folder in use)
        k += 1


def _save(result: runner.RunResult, out: Path, stream: Path, previous_result: bool,
          signals: _Signals) -> tuple[dict[str, Path], Path, str]:
    """Write the result: ``(paths, folder, note)``.

    A complete run replaces the result in ``out``; an incomplete one goes to ``out`` when
    there is none, else to a :func:`fresh_partial` folder. trajectory.npz is assembled from
    the stream unless the run was interrupted with more than :data:`PROMPT_ASSEMBLY_BYTES`
    of samples, or a signal interrupts the assembly: then summary.json is written beside the
    stream folder, moved into the result's folder, and ``note`` says so.
    """
    import numpy as np

    from mjworm.sim import results

    complete = not (result.error or result.interrupted)
    target = out if complete or not previous_result else fresh_partial(out)
    size = sum(np.asarray(a).nbytes for a in result.trajectory.values())
    note = ""
    if result.interrupted and size > PROMPT_ASSEMBLY_BYTES:
        note = (f"trajectory.npz is not assembled from {size / 2**20:.0f} MiB of samples, "
                "so that the run ends at once")
    else:
        try:
            signals.armed = True
            return results.write_outputs(result, target), target, ""
        except KeyboardInterrupt:
            note = "interrupted again while trajectory.npz was assembled"
        finally:
            signals.armed = False
    if target == out and previous_result:  # the old result stays: this one is incomplete
        target = fresh_partial(out)
    summary = {**result.summary, "trajectory": STREAM_NAME}
    paths = results.write_summary(summary, target)
    if stream.resolve() != (target / STREAM_NAME).resolve():
        stream.replace(target / STREAM_NAME)
    paths["trajectory"] = target / STREAM_NAME
    return paths, target, (f"{note}; the samples are in {target / STREAM_NAME} (mjworm plot, "
                           "render and view read it; in Python "
                           "mjworm.sim.recording.read_stream)")


def main(args: argparse.Namespace) -> int:
    """Simulate, write the outputs, print a short summary."""
    from mjworm.sim import scenario

    sc = scenario.load(args.scenario, args.overrides)
    if args.out is None and not _SAFE_NAME.fullmatch(sc.name):
        raise UsageError(f"name = {sc.name!r}: not usable as a folder name under runs/; "
                         "give --out DIR")
    out = args.out if args.out is not None else Path("runs") / sc.name
    for flag in ("fps", "width", "height"):
        if getattr(args, flag) <= 0:
            raise UsageError(f"--{flag} = {getattr(args, flag)}: must be > 0")
    if args.video is not None:  # every output is checked before the first step
        from mjworm.viz import video  # only here: a run without --video loads no renderer

        options = video.VideoOptions(fps=args.fps, width=args.width, height=args.height,
                                      camera=args.camera, speed=args.speed)
        video.check_options(sc, options)
        check_writable_file(args.video, "--video", force=args.force,
                            suffixes=video.VIDEO_SUFFIXES)
        video.check_renderer(sc, options)
    with lock_folder(out):  # a second run into this folder is refused here
        return _run_locked(args, sc, out)


def _run_locked(args: argparse.Namespace, sc: Scenario, out: Path) -> int:
    """The run into the output folder this process holds."""
    from mjworm.sim import run as runner
    from mjworm.sim.progress import progress_bar

    # the figures and the video only where asked for (matplotlib and mediapy cost 0.7 s CPU)
    plots = importlib.import_module("mjworm.viz.plots") if args.plots else None
    render = importlib.import_module("mjworm.viz.render") if args.video is not None else None
    stream = _prepare_output(out, args.force)
    if args.plots:  # every output is checked before the first step
        for name in plots.figure_names(sc):
            check_writable_file(out / name, "--out", force=args.force)
    previous_result = any((out / name).exists() for name in RESULT_FILES)
    with _Signals() as signals:
        bar_or_quiet = (contextlib.nullcontext() if args.quiet  # no empty bar with --quiet
                        else progress_bar(sc.duration, f"{sc.name} [{args.backend}]"))
        with bar_or_quiet as bar:
            def advance(t: float) -> None:
                bar.update(t - bar.n)

            result = runner.simulate(sc, args.backend, stream_dir=stream,
                                     progress=None if args.quiet else advance,
                                     on_compile=None if args.quiet else compile_notice)
        signals.armed = False  # from here a signal is counted, and acted on when saved
        target = out
        try:
            paths, target, note = _save(result, out, stream, previous_result, signals)
        except OSError as exc:
            print_error(f"writing the results to {target} failed "
                        f"({exc.strerror or exc}); the samples computed are in {stream}")
            return EXIT_FAILED
        interrupted_late = signals.count > int(result.interrupted)
    if not note:
        shutil.rmtree(stream, ignore_errors=True)
    if not args.quiet:
        print(format_summary(result.summary, paths))
    kept = out / RESULT_FILES[0] if target != out else None
    saved = (f"what was computed is saved in {target}" if kept is None else
             f"the previous result in {out} is kept; what was computed is saved in {target}")
    if note:
        saved += f" ({note})"
    if result.error:
        print_error(f"{result.error}; {saved}")
        return EXIT_FAILED
    if result.interrupted or interrupted_late:
        when = (f"at t = {result.summary['t_end']:.3f} s" if result.interrupted
                else "while saving the finished run")
        print(f"mjworm: interrupted {when}; {saved}", file=sys.stderr)
        return EXIT_INTERRUPTED
    try:
        with _Signals():  # Ctrl-C or SIGTERM stops the figures or the video, exit 130
            if args.plots:
                for path in plots.plot_run(result, out):
                    if not args.quiet:
                        print(f"  plot        {path}")
            if args.video is not None:
                stats = render.render_run(result, args.video, fps=args.fps, width=args.width,
                                          height=args.height, camera=args.camera,
                                          speed=args.speed, progress=not args.quiet)
                if not args.quiet:
                    print(f"  video       {args.video} ({stats})")
    except KeyboardInterrupt:
        print(f"mjworm: interrupted while drawing; the result is saved in {out}",
              file=sys.stderr)
        return EXIT_INTERRUPTED
    return 0


#: s, about how long numba takes to compile the kernels of a run when none is cached yet (a
#: first run on a machine, ``mjworm compile`` not run): measured for Example 1 on either engine
#: on a shared 2-core machine.
FIRST_COMPILE_S = 40


def compile_notice() -> None:
    """The one line a run prints when its kernels are not cached yet and numba compiles them."""
    print(f"mjworm: compiling kernels once, about {FIRST_COMPILE_S} s (cached afterwards; "
          "`mjworm compile` does it ahead of time)", file=sys.stderr, flush=True)


def format_summary(summary: dict, paths: dict[str, Path] | None = None) -> str:
    """A few lines for a person: the lines that apply to the run's body, ground and
    controller (the spike force on spikes, the holding force on friction, no gain for an
    open-loop body, the gait shifts and the course where the run has them)."""
    from mjworm.core.loop import body_named
    from mjworm.sim.scenario import from_dict
    from mjworm.viz.words import ACROSS_SIGN, ground_force_name

    scenario = from_dict(summary["scenario"])
    body = body_named(scenario.worm.body)
    compiling = summary.get("compile_time_s", 0.0)
    took = summary.get("simulation_time_s", summary["wall_time_s"])
    lines = [f"{summary['name']} [{summary['backend']}]: {summary['t_end']:.1f} s simulated "
             f"in {took:.1f} s" + (f" (and {compiling:.1f} s compiling kernels, once)"
                                   if compiling >= 0.05 else "")]
    if body.bends:  # in the plane: speeds and distances along and across its heading
        window = summary.get("speed_window_s") or [math.nan, math.nan]
        lines += [
            f"  forward speed          {summary['forward_speed']:9.4f} m/s  (centre of mass, "
            f"{window[0]:g}-{window[1]:g} s)",
            f"  lateral speed          {summary['lateral_speed']:9.4f} m/s  ({ACROSS_SIGN})",
            f"  distance fwd / across  {summary['mean_distance']:9.3f} / "
            f"{summary['lateral_distance']:.3f} m",
        ]
    else:
        lines += [f"  head distance          {summary['head_distance']:9.3f} m",
                  f"  mean distance          {summary['mean_distance']:9.3f} m"]
    transition, wave = scenario.transition.enabled, scenario.gait.reference == "wave"
    if not body.bends or wave:  # the rest-move wave's loads
        force = f"max {ground_force_name(scenario)}"
        lines.append(f"  {force:<22} {summary['max_spike_force']:9.3f} N")
    if body.controlled(scenario):  # else nothing drives the actuators, nor the gain
        lines += [f"  max |actuator force|   {summary['max_abs_actuator_force']:9.3f} N",
                  f"  gain final / max       {summary['gain_final']:9.1f} / "
                  f"{summary['gain_max']:.1f} N/m"]
    if body.bends:
        lines.append(f"  max |bending torque|   {summary['max_abs_bending_torque']:9.3g} N m")
    if not body.bends or transition:
        lines.append(f"  gait shifts            {len(summary['gait_changes']) - 1:9d}")
    if scenario.ground.model != "spikes" and (not body.bends or wave):
        lines.append(f"  max backward slip      {summary['max_backward_slip']:9.3f} m")
    no_hold = summary.get("no_gait_holds")
    if no_hold:
        lines.append(f"  no gait holds          from t = {no_hold['t']:.1f} s on "
                     f"{no_hold['slope_deg']:g} deg: settled in a = {no_hold['a']}, the "
                     "least backward")
    if summary.get("course_deg") is not None:
        lines += [f"  heading start / end    {summary['heading_start_deg']:9.2f} / "
                  f"{summary['heading_end_deg']:.2f} deg (course {summary['course_deg']:g} "
                  f"deg; largest error after settling {summary['heading_error_max_deg']:.2f} "
                  "deg)",
                  f"  drift across course    {summary['course_drift']:9.3f} m  "
                  f"({summary['course_drift_speed']:.4f} m/s; {ACROSS_SIGN})"]
    lines.extend(f"  {name:<11} {path}" for name, path in (paths or {}).items())
    return "\n".join(lines)
