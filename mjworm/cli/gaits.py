"""``mjworm gaits``: every allowed gait at its f_max on a scenario's ground, and the transition."""

from __future__ import annotations

import argparse
from pathlib import Path

from mjworm.cli.options import (
    SECONDS,
    add_backend,
    add_out,
    add_quiet,
    add_scenario,
    check_output,
    compute_and_write,
    lock_folder,
)
from mjworm.cli.rank import parse_list

NAME = "gaits"
HELP = "run every allowed gait at its f_max on the scenario's ground: the best fixed gait"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``mjworm gaits``."""
    from mjworm.studies import gaits

    add_scenario(parser)
    add_backend(parser, default="ode")
    parser.add_argument("--slope", default=None, metavar="DEG1,DEG2,...",
                        help="constant slopes to study (default: the scenario's start slope "
                             "and those of its ramp.changes)")
    parser.add_argument("--window", type=SECONDS, default=gaits.DEFAULT_WINDOW, metavar="S",
                        help=f"speed over the last S seconds (default {gaits.DEFAULT_WINDOW:g})")
    add_out(parser, "output folder for gaits.csv and gaits.json (default: "
                    "runs/<scenario name>_gaits)", force="replace an existing study")
    add_quiet(parser)


def main(args: argparse.Namespace) -> int:
    """Run the study, print the table, write CSV and JSON."""
    from mjworm.sim import scenario
    from mjworm.studies import gaits

    sc = scenario.load(args.scenario, args.overrides)
    slopes = parse_list(args.slope, float, "--slope") if args.slope is not None else None
    gaits.check_window(sc, args.window)
    gaits.check_slopes(sc, slopes)
    out = args.out if args.out is not None else Path("runs") / f"{sc.name}_gaits"
    check_output(out, gaits.STUDY_FILES, args.force)
    with lock_folder(out):
        check_output(out, gaits.STUDY_FILES, args.force)
        return compute_and_write(
            "study", lambda: gaits.study(sc, args.backend, slopes=slopes, window=args.window),
            gaits.write_study, gaits.format_study, out, args.quiet)
