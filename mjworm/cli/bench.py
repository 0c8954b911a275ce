"""``mjworm bench``: speed against raw mj_step and a plain loop, as ratios."""

from __future__ import annotations

import argparse
import json

from mjworm.cli.options import COUNT, add_out, check_writable_file

NAME = "bench"
HELP = "measure speed against raw mj_step and a plain loop"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``[--quick] [--repeats R] [--no-render] [--environments | --planar]
    [--out FILE.json [--force]]``."""
    parser.add_argument("--quick", action="store_true", help="shorter runs (about a minute)")
    parser.add_argument("--repeats", type=COUNT, default=3, help="rounds of measurements")
    parser.add_argument("--no-render", action="store_true", help="skip the rendering benchmark")
    parser.add_argument("--environments", action="store_true",
                        help="only the learning environments against the runner (minutes)")
    parser.add_argument("--planar", action="store_true",
                        help="only the planar snake against raw mj_step, a plain loop and "
                             "PyElastica (when installed: pip install \"mjworm[elastica]\")")
    add_out(parser, "also write the results as JSON (an existing file needs --force)",
            force="replace an existing --out file", metavar="FILE.json")


def main(args: argparse.Namespace) -> int:
    """Run the benchmarks and print the tables."""
    from mjworm.sim.files import atomic_write
    from mjworm.studies import bench
    from mjworm.suite import speed

    if args.out is not None:  # before the benchmarks run, not after
        check_writable_file(args.out, "--out", force=args.force, suffixes=(".json",))

    def report(text: str) -> None:
        print(text, flush=True)

    if args.planar:
        results = {"machine": bench.machine(),
                   "planar": bench.measure_planar(repeats=args.repeats, report=report)}
        print(bench.format_planar(results["planar"]))
        if args.out is not None:
            text = json.dumps(results, indent=2, default=str) + "\n"
            atomic_write(args.out, lambda f: f.write(text), mode="w")
        return 0

    results = {"machine": bench.machine()} if args.environments else bench.measure(
        quick=args.quick, repeats=args.repeats, with_render=not args.no_render, report=report)
    results["environments"] = speed.measure_environments(quick=args.quick,
                                                         repeats=args.repeats, report=report)
    if not args.environments:
        print(bench.format_results(results))
    print(speed.format_environments(results["environments"]))
    if args.out is not None:
        text = json.dumps(results, indent=2, default=str) + "\n"
        atomic_write(args.out, lambda f: f.write(text), mode="w")
    return 0
