"""``mjworm plot``: re-draw the figures of a finished run."""

from __future__ import annotations

import argparse
from pathlib import Path

from mjworm.cli.options import add_out, check_writable_file
from mjworm.errors import UsageError

NAME = "plot"
HELP = "re-draw the figures of a finished run"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``RUN_DIR [--out DIR] [--force]``."""
    parser.add_argument("run_dir", type=Path, help="folder with summary.json and trajectory.npz")
    add_out(parser, "figure folder (default: RUN_DIR)",
            force="replace figures that exist already (without it they are kept, and the "
                  "command refused)")


def main(args: argparse.Namespace) -> int:
    """Re-draw the figures of a finished run and print their paths.

    The run is read (and checked) first; then every figure path is checked as ``run`` checks
    its outputs: the folder writable (created if needed), no figure name taken by a folder,
    and no figure there already unless ``--force``.
    """
    from mjworm.sim.results import read_run
    from mjworm.viz import plots

    try:
        summary, trajectory, scenario = read_run(args.run_dir)
    except FileNotFoundError as exc:
        raise UsageError(str(exc)) from None
    out = args.run_dir if args.out is None else args.out
    for name in plots.figure_names(scenario):  # every output is checked before the first figure
        check_writable_file(out / name, "--out" if args.out is not None else "RUN_DIR",
                            force=args.force)
    for path in plots.plot_arrays(trajectory, summary, scenario, out):
        print(path)
    return 0
