"""``mjworm bench``: speed against raw mj_step and a plain loop, as ratios."""

from __future__ import annotations

import argparse
import json

from mjworm.cli.options import add_out
from mjworm.errors import UsageError
from mjworm.studies import bench

NAME = "bench"
HELP = "measure speed against raw mj_step and a plain loop"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``[--quick] [--repeats R] [--no-render] [--out FILE.json]``."""
    parser.add_argument("--quick", action="store_true", help="shorter runs (about a minute)")
    parser.add_argument("--repeats", type=int, default=3, help="rounds of measurements")
    parser.add_argument("--no-render", action="store_true", help="skip the rendering benchmark")
    add_out(parser, "also write the results as JSON", metavar="FILE.json")


def main(args: argparse.Namespace) -> int:
    """Run the benchmarks and print the tables."""
    if args.repeats < 1:
        raise UsageError(f"--repeats = {args.repeats}: must be >= 1")
    results = bench.measure(quick=args.quick, repeats=args.repeats,
                            with_render=not args.no_render,
                            report=lambda text: print(text, flush=True))
    print(bench.format_results(results))
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(results, indent=2, default=str) + "\n")
    return 0
