"""``mjworm sweep``: a scenario over the cartesian product of ``--grid`` overrides."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from mjworm.cli.options import (
    COUNT,
    EXIT_FAILED,
    EXIT_INTERRUPTED,
    add_backend,
    add_out,
    add_quiet,
    add_scenario,
    lock_folder,
    print_error,
    sigterm_as_interrupt,
)
from mjworm.errors import UsageError

NAME = "sweep"
HELP = "run a scenario over a grid of overrides"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``mjworm sweep``."""
    from mjworm.studies import sweep

    add_scenario(parser)
    parser.add_argument("--grid", action="append", default=[], metavar="KEY=V1,V2,...",
                        help="a swept key and its values in TOML syntax (repeatable: the "
                             "cartesian product is run)")
    parser.add_argument("--executor", choices=sweep.EXECUTORS, default="local",
                        help="local: a process pool over all cores (default); dask: a "
                             "dask.distributed cluster")
    parser.add_argument("--scheduler", default=None, metavar="ADDRESS",
                        help="dask scheduler address, e.g. tcp://host:8786 (default: start a "
                             "LocalCluster)")
    parser.add_argument("--workers", type=COUNT, default=None,
                        help="local pool size (default: all cores)")
    parser.add_argument("--study", choices=sweep.STUDIES, default="run",
                        help="what runs at each point: the scenario (default), or the "
                             "fixed-gait study of `mjworm gaits` (every allowed gait at "
                             "f_max and the transition)")
    add_backend(parser)
    add_out(parser, "output folder (default: runs/sweep_<scenario name>); an interrupted "
                    "sweep resumes there")
    add_quiet(parser)


def main(args: argparse.Namespace) -> int:
    """Run or resume the sweep, write the table, print where it is."""
    from mjworm.sim import scenario

    if not args.grid:
        raise UsageError("sweep: give at least one --grid KEY=V1,V2,...")
    if args.scheduler is not None and args.executor != "dask":
        raise UsageError(f"--scheduler {args.scheduler}: needs --executor dask")
    out = args.out
    if out is None:
        out = Path("runs") / f"sweep_{scenario.load(args.scenario, args.overrides).name}"
    # checked before the first run: writable, and not in use; SIGTERM stops it as Ctrl-C
    with lock_folder(out), sigterm_as_interrupt():
        return _sweep(args, out)


def _sweep(args: argparse.Namespace, out: Path) -> int:
    """The sweep into the output folder this process holds."""
    from mjworm.studies import sweep

    try:
        result = sweep.run_sweep(args.scenario, args.grid, out, base_overrides=args.overrides,
                                 backend=args.backend, executor=args.executor,
                                 scheduler=args.scheduler, workers=args.workers,
                                 progress=not args.quiet, study=args.study)
    except ImportError as exc:
        raise UsageError(str(exc)) from None
    except KeyboardInterrupt:
        done = len(list((out / sweep.RUNS_DIR).glob("*.json")))
        print(f"mjworm: sweep interrupted; {done} finished run(s) are kept in {out}; "
              "run the same command again to resume", file=sys.stderr)
        return EXIT_INTERRUPTED
    failed = [row for row in result.rows if row.get("error")]
    if not args.quiet:
        print(f"sweep: {len(result.points)} runs ({result.ran} run now, {result.resumed} "
              f"from an earlier sweep){f', {len(failed)} diverged' if failed else ''}")
        for name, path in result.paths.items():
            print(f"  {name:<8} {path}")
    if failed:
        print_error(f"{len(failed)} of {len(result.rows)} sweep runs diverged "
                    f"(the first, run {failed[0]['run']}: {failed[0]['error']}); their rows in "
                    f"{result.paths['csv']} hold what was computed")
        return EXIT_FAILED
    return 0
