"""``mjworm render``: a saved run folder to a video, or frames of it to PNG files."""

from __future__ import annotations

import argparse
from pathlib import Path

from mjworm.cli.options import (
    SECONDS,
    add_quiet,
    add_video,
    check_writable_file,
    number,
    path_argument,
)
from mjworm.errors import UsageError

NAME = "render"
HELP = "render a finished run to a video (or stills)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``RUN_DIR [VIDEO] [--still T PNG] [--start S] [--end S] [--quiet]`` and the video
    options."""
    parser.add_argument("run_dir", type=Path, help="folder with summary.json, trajectory.npz")
    parser.add_argument("video", type=path_argument, nargs="?",
                        help="video file to write (.mp4, .mkv, .mov, .avi or .gif)")
    parser.add_argument("--still", nargs=2, metavar=("T", "PNG"), action="append", default=[],
                        help="also save the frame at time T (s) as PNG (repeatable)")
    add_video(parser)
    parser.add_argument("--start", type=number(at_least=0, unit="s"), default=0.0,
                        help="first simulated time shown, s (default 0)")
    parser.add_argument("--end", type=SECONDS, default=None,
                        help="last simulated time shown, s (default: the end of the run)")
    parser.add_argument("--force", action="store_true", help="replace existing files")
    add_quiet(parser)


def main(args: argparse.Namespace) -> int:
    """Render the run folder: the stills, then the video (its progress on stderr); print
    what was written (nothing with --quiet)."""
    from mjworm.viz import render, video

    if args.video is None and not args.still:
        raise UsageError("render: nothing to do; give a VIDEO file, or --still T PNG")
    try:
        result = render.load_run(args.run_dir)
        options = video.VideoOptions(fps=args.fps, width=args.width, height=args.height,
                                     camera=args.camera, speed=args.speed, start=args.start,
                                     end=args.end)
        t = result.trajectory["t"]
        video.check_options(result.scenario, options, duration=float(t[-1]))
        for time_text, png in args.still:  # every output is checked before the first frame
            _check_still(time_text, float(t[0]), float(t[-1]))
            check_writable_file(Path(png), "--still", force=args.force, suffixes=(".png",))
        if args.video is not None:
            check_writable_file(args.video, "VIDEO", force=args.force,
                                suffixes=video.VIDEO_SUFFIXES)
        video.check_renderer(result.scenario, options)
        label = f"{result.scenario.name} [{result.backend}]"
        for t, png in args.still:
            saved = render.save_frame(result.scenario, result.trajectory, float(t), png, options,
                                     label=label)
            if not args.quiet:
                print(saved)
        if args.video is not None:
            stats = render.write_video(result.scenario, result.trajectory, args.video, options,
                                      label=label, progress=not args.quiet)
            if not args.quiet:
                print(f"{args.video} ({stats})")
    except (FileNotFoundError, ValueError) as exc:  # a missing file, a bad option or time
        raise UsageError(str(exc)) from None
    return 0


def _check_still(text: str, first: float, last: float) -> None:
    """A --still time: a number within the recorded run."""
    try:
        t = float(text)
    except ValueError:
        raise UsageError(f"--still {text!r}: T must be a time in s") from None
    if not first <= t <= last:
        raise UsageError(f"--still {text}: outside the run, which is recorded from "
                         f"t = {first:g} s to {last:g} s")
