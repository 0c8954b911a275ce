"""``mjworm validate``: run a scenario on both backends and compare them."""

from __future__ import annotations

import argparse

from mjworm.cli.options import EXIT_FAILED, add_scenario

NAME = "validate"
HELP = "run both backends and compare them"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """SCENARIO and ``--set KEY=VALUE``."""
    add_scenario(parser)


def main(args: argparse.Namespace) -> int:
    """Run the comparison, print the table; 0 if it passes, 1 if not."""
    from mjworm.sim import scenario
    from mjworm.studies import validate

    sc = scenario.load(args.scenario, args.overrides)
    report = validate.compare(sc)
    print(validate.format_report(report))
    return 0 if report.ok else EXIT_FAILED
