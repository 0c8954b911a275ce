"""``mjworm plot``: re-draw the figures of a finished run."""

from __future__ import annotations

import argparse
from pathlib import Path

from mjworm.cli.options import add_out
from mjworm.errors import UsageError

NAME = "plot"
HELP = "re-draw the figures of a finished run"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``RUN_DIR [--out DIR]``."""
    parser.add_argument("run_dir", type=Path, help="folder with summary.json and trajectory.npz")
    add_out(parser, "figure folder (default: RUN_DIR)")


def main(args: argparse.Namespace) -> int:
    """Re-draw the figures of a finished run and print their paths."""
    from mjworm.viz import plots

    try:
        paths = plots.plot_saved(args.run_dir, args.out)
    except FileNotFoundError as exc:
        raise UsageError(str(exc)) from None
    for path in paths:
        print(path)
    return 0
