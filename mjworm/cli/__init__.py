"""The ``mjworm`` command line: one subcommand per module of this package.

Each module in :data:`COMMANDS` has ``NAME``, ``HELP``, ``add_arguments(parser)`` and
``main(args) -> int``; the options several share are declared once in
:mod:`mjworm.cli.options`. A module imports the library it uses inside ``add_arguments`` and
``main``, so that ``mjworm --help`` loads none of it (numba, MuJoCo, matplotlib, ...), and
``mjworm COMMAND`` only what COMMAND needs (``tests/test_cli.py`` checks both). Bad input
exits with code 2 and a one-line message that names the key and the value; no traceback.

Exit codes: 0 done; 1 (:data:`EXIT_FAILED`) the run failed (it diverged, or its results could
not be written; what was computed is saved); 2 (:data:`EXIT_BAD_INPUT`) bad input (scenario,
``--set``, options, an existing result without ``--force``); 130 (:data:`EXIT_INTERRUPTED`)
interrupted (Ctrl-C or SIGTERM; what was computed is saved).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from typing import NoReturn

from mjworm import __version__
from mjworm.cli import (
    bench,
    compile_kernels,
    gaits,
    models,
    plot,
    rank,
    render,
    run,
    sweep,
    train,
    validate,
    view,
)
from mjworm.cli.options import (
    EXIT_BAD_INPUT,
    EXIT_FAILED,
    EXIT_INTERRUPTED,
    check_output,
    print_error,
)
from mjworm.cli.run import RESULT_FILES, STREAM_NAME, format_summary
from mjworm.errors import ParameterError, UsageError, one_line

#: Every subcommand, in the order of ``mjworm --help``.
COMMANDS = (run, validate, rank, gaits, sweep, plot, render, view, models, bench, train,
            compile_kernels)

__all__ = ["COMMANDS", "EXIT_BAD_INPUT", "EXIT_FAILED", "EXIT_INTERRUPTED", "RESULT_FILES",
           "STREAM_NAME", "build_parser", "check_output", "format_summary", "main"]


class _Parser(argparse.ArgumentParser):
    """argparse's parser whose errors are one line, as every other bad input's (a bad
    option value, a missing argument): ``mjworm COMMAND: error: ...``, exit code 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {one_line(message)} "
                                  f"(see {self.prog} --help)\n")


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The argument parser with every subcommand; the options of ``command`` only, if given
    (the others are listed by name and help, without loading what they import)."""
    parser = _Parser(
        prog="mjworm", description="Worm-like crawling robots on MuJoCo (Kraeml & Behn).")
    parser.add_argument("--version", action="version", version=f"mjworm {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module in COMMANDS:
        subparser = sub.add_parser(module.NAME, help=module.HELP, description=module.HELP)
        if command is None or command == module.NAME:
            module.add_arguments(subparser)
        subparser.set_defaults(handler=module.main)
    return parser


def _command_in(argv: Sequence[str]) -> str:
    """The subcommand ``argv`` names (its first word that is not an option), or ''."""
    return next((word for word in argv if not word.startswith("-")), "")


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``mjworm`` console script."""
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(_command_in(argv))
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse has printed its message (or the help)
        return exc.code if isinstance(exc.code, int) else EXIT_BAD_INPUT
    try:
        return int(args.handler(args) or 0)
    except (ParameterError, UsageError) as exc:
        print_error(f"{exc}")
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("mjworm: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
