"""``mjworm compile``: compile and cache the numba kernels of every bundled scenario."""

from __future__ import annotations

import argparse
import time

from mjworm.sim import BACKENDS

NAME = "compile"
HELP = ("compile and cache the kernels of every bundled scenario on both engines, so that "
        "the first run starts at once (make setup runs it)")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``[--backend B] [--quiet]``."""
    parser.add_argument("--backend", choices=BACKENDS, action="append", default=None,
                        help="only this engine (repeatable; default: both)")
    parser.add_argument("--quiet", action="store_true", help="print nothing but errors")


def main(args: argparse.Namespace) -> int:
    """Run each bundled scenario briefly on each engine; print each step as it starts
    (``kernel k of m``) and what compiling it took."""
    from mjworm.sim import warmup

    start = time.perf_counter()
    report = starting = None
    if not args.quiet:  # "kernel k of m  NAME [ENGINE]" before each step, its times after it
        def starting(k: int, count: int, what: str) -> None:
            print(f"  kernel {k:>{len(str(count))}} of {count}  {what}  ", end="", flush=True)

        def report(text: str) -> None:
            print(text, flush=True)
    seconds = warmup.compile_kernels(args.backend or BACKENDS, report=report,
                                     starting=starting)
    if not args.quiet:
        print(f"mjworm compile: kernels compiled in {seconds:.1f} s "
              f"({time.perf_counter() - start:.1f} s in all); cached for every later run")
    return 0
