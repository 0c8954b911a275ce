"""The ``mjworm`` command line.

``run`` lives here; every other subcommand is a module with ``add_arguments(parser)`` and
``main(args) -> int``, listed in :data:`COMMANDS`. Bad input exits with code 2 and a one-line
message that names the key and the value; no traceback.

Exit codes: 0 done; 1 the run failed (it diverged, or its results could not be written; what
was computed is saved); 2 bad input (scenario, ``--set``, options, an existing result without
``--force``); 130 interrupted (Ctrl-C or SIGTERM; what was computed is saved).
"""

from __future__ import annotations

import argparse
import importlib
import re
import shutil
import signal
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path

from mjworm.errors import ParameterError, UsageError
from mjworm.sim.progress import progress_bar

#: Subcommands implemented in other modules: name -> (module, help).
COMMANDS: dict[str, tuple[str, str]] = {
    "validate": ("mjworm.studies.validate", "run both backends and compare them"),
    "rank": ("mjworm.studies.ranking", "rank every gait by the weighting function (eq. 8-9)"),
    "sweep": ("mjworm.studies.sweep", "run a scenario over a grid of overrides"),
    "bench": ("mjworm.studies.bench", "measure speed against raw mj_step and a plain loop"),
    "plot": ("mjworm.viz.plots", "re-draw the figures of a finished run"),
}

EXIT_FAILED = 1
EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130


def add_scenario_arguments(parser: argparse.ArgumentParser) -> None:
    """The positional SCENARIO and repeated ``--set KEY=VALUE``, shared by subcommands."""
    parser.add_argument("scenario", help="scenario file, or the name of one in tasks/")
    parser.add_argument("--set", dest="overrides", action="append", default=[],
                        metavar="KEY=VALUE",
                        help="override a scenario key, value in TOML syntax (repeatable)")


def add_backend_argument(parser: argparse.ArgumentParser, default: str | None = None) -> None:
    """``--backend ode|mujoco``."""
    from mjworm.sim.run import BACKENDS, DEFAULT_BACKEND

    parser.add_argument("--backend", choices=BACKENDS, default=default or DEFAULT_BACKEND,
                        help=f"physics backend (default: {default or DEFAULT_BACKEND})")


def _add_run(sub: argparse._SubParsersAction) -> None:
    run = sub.add_parser("run", help="simulate a scenario and write summary.json, trajectory.npz")
    add_scenario_arguments(run)
    add_backend_argument(run)
    run.add_argument("--out", type=Path, default=None,
                     help="output folder (default: runs/<scenario name>)")
    run.add_argument("--force", action="store_true", help="replace an existing result")
    run.add_argument("--plots", action="store_true", help="write PNG figures like the paper's")
    run.add_argument("--video", type=Path, default=None, metavar="FILE.mp4",
                     help="render the run to a video")
    run.add_argument("--fps", type=int, default=30, help="video frames per second")
    run.add_argument("--width", type=int, default=640, help="video width in pixels")
    run.add_argument("--height", type=int, default=360, help="video height in pixels")
    run.add_argument("--camera", default=None,
                     help="camera: side (default, follows the worm), track, chase, overview")
    run.add_argument("--speed", type=float, default=None,
                     help="video playback speed, simulated s per video s (default: automatic)")
    run.add_argument("--quiet", action="store_true", help="print nothing but errors")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand."""
    parser = argparse.ArgumentParser(
        prog="mjworm", description="Worm-like crawling robots on MuJoCo (Kraeml & Behn).")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    _add_run(sub)
    for name, (module, help_text) in COMMANDS.items():
        command = sub.add_parser(name, help=help_text)
        try:
            importlib.import_module(module).add_arguments(command)
        except ImportError:
            command.set_defaults(unavailable=module)
    return parser


#: The files of a result in an output folder; the stream folder exists only while a run is
#: going, or after it was killed (read it with :func:`mjworm.sim.run.read_stream`).
RESULT_FILES = ("summary.json", "trajectory.npz")
STREAM_NAME = "trajectory.stream"


def check_output(out: Path, names: Sequence[str], force: bool) -> None:
    """Refuse to overwrite a previous result in ``out`` unless ``force``."""
    if out.exists() and not out.is_dir():
        raise UsageError(f"--out {out}: is a file, not a folder")
    existing = [name for name in names if (out / name).exists()]
    if existing and not force:
        verb = "exists" if len(existing) == 1 else "exist"
        raise UsageError(f"--out {out}: {', '.join(existing)} {verb} already; "
                         "use --force to replace it, or another --out")


def _prepare_output(out: Path, force: bool) -> Path:
    """Check and create the output folder; returns the (fresh) stream folder in it."""
    check_output(out, (*RESULT_FILES, STREAM_NAME), force)
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = tempfile.NamedTemporaryFile(dir=out, prefix=".mjworm-probe-")
        probe.close()
    except OSError as exc:
        raise UsageError(f"--out {out}: cannot write there ({exc.strerror or exc})") from None
    stream = out / STREAM_NAME
    if stream.exists():  # only with --force: the stream of an earlier, killed run
        shutil.rmtree(stream)
    return stream


class _Terminated(KeyboardInterrupt):
    """SIGTERM, handled like Ctrl-C: the run stops and saves what it computed."""


def _on_sigterm(signum: int, frame: object) -> None:
    raise _Terminated


def run_main(args: argparse.Namespace) -> int:
    """``mjworm run``: simulate, write the outputs, print a short summary."""
    from mjworm.sim import run as runner
    from mjworm.sim import scenario

    sc = scenario.load(args.scenario, args.overrides)
    if args.out is None and not _SAFE_NAME.fullmatch(sc.name):
        raise UsageError(f"name = {sc.name!r}: not usable as a folder name under runs/; "
                         "give --out DIR")
    out = args.out if args.out is not None else Path("runs") / sc.name
    for flag in ("fps", "width", "height"):
        if getattr(args, flag) <= 0:
            raise UsageError(f"--{flag} = {getattr(args, flag)}: must be > 0")
    if args.video is not None:
        check_output(args.video.parent, (args.video.name,), args.force)
        from mjworm.viz import video as render

        render.check_options(sc, render.VideoOptions(fps=args.fps, width=args.width,
                                                     height=args.height, camera=args.camera,
                                                     speed=args.speed))
    if args.backend == "mujoco":
        try:
            import mjworm.engines.mujoco.physics  # noqa: F401
        except ImportError as exc:
            raise UsageError(f"--backend mujoco: the MuJoCo backend is not available ({exc}); "
                             "use --backend ode") from None
    stream = _prepare_output(out, args.force)
    previous = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        with progress_bar(sc.duration, f"{sc.name} [{args.backend}]") as bar:
            def advance(t: float) -> None:
                bar.update(t - bar.n)

            result = runner.simulate(sc, args.backend, stream_dir=stream,
                                     progress=None if args.quiet else advance)
        try:
            paths = runner.write_outputs(result, out)
        except OSError as exc:
            print(f"mjworm: error: writing the results to {out} failed ({exc}); the samples "
                  f"computed are in {stream}", file=sys.stderr)
            return EXIT_FAILED
    finally:
        signal.signal(signal.SIGTERM, previous)
    shutil.rmtree(stream, ignore_errors=True)
    if not args.quiet:
        print(format_summary(result.summary, paths))
    if result.error:
        print(f"mjworm: error: {result.error}; what was computed is saved in {out}",
              file=sys.stderr)
        return EXIT_FAILED
    if result.interrupted:
        print(f"mjworm: interrupted at t = {result.summary['t_end']:.3f} s; "
              f"what was computed is saved in {out}", file=sys.stderr)
        return EXIT_INTERRUPTED
    if args.plots:
        from mjworm.viz import plots

        for path in plots.plot_run(result, out):
            if not args.quiet:
                print(f"  plot        {path}")
    if args.video is not None:
        from mjworm.viz import video as render

        stats = render.render_run(result, args.video, fps=args.fps, width=args.width,
                                  height=args.height, camera=args.camera,
                                  speed=args.speed, progress=not args.quiet)
        if not args.quiet:
            print(f"  video       {args.video} ({stats})")
    return 0


_SAFE_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.+=,-]*")


def format_summary(summary: dict, paths: dict[str, Path] | None = None) -> str:
    """A few lines for a person."""
    shifts = len(summary["gait_changes"]) - 1
    lines = [
        f"{summary['name']} [{summary['backend']}]: {summary['t_end']:.1f} s simulated "
        f"in {summary['wall_time_s']:.1f} s",
        f"  head distance          {summary['head_distance']:9.3f} m",
        f"  mean distance          {summary['mean_distance']:9.3f} m",
        f"  max spike force        {summary['max_spike_force']:9.3f} N",
        f"  max |actuator force|   {summary['max_abs_actuator_force']:9.3f} N",
        f"  gain final / max       {summary['gain_final']:9.1f} / {summary['gain_max']:.1f} N/m",
        f"  gait shifts            {shifts:9d}",
    ]
    for name, path in (paths or {}).items():
        lines.append(f"  {name:<11} {path}")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``mjworm`` console script."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse has printed its message (or the help)
        return exc.code if isinstance(exc.code, int) else EXIT_BAD_INPUT
    try:
        if args.command == "run":
            return run_main(args)
        if getattr(args, "unavailable", None):
            raise UsageError(f"{args.command}: not available in this version "
                             f"({args.unavailable} is missing)")
        module = importlib.import_module(COMMANDS[args.command][0])
        return int(module.main(args) or 0)
    except (ParameterError, UsageError) as exc:
        print(f"mjworm: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("mjworm: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
