"""``mjworm rank``: rank every gait by the weighting function of eq. 8-9."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from mjworm.cli.options import (
    add_backend,
    add_out,
    add_overrides,
    add_quiet,
    add_threads,
    check_output,
    compute_and_write,
    lock_folder,
    number,
)
from mjworm.errors import ParameterError, UsageError

if TYPE_CHECKING:
    from mjworm.core.params import Scenario
    from mjworm.studies.ranking import RankingParams

NAME = "rank"
HELP = "rank every gait by the weighting function (eq. 8-9)"
#: The files a ranking writes into its folder.
RANKING_FILES = ("ranking.csv", "ranking.json")


def parse_list(text: str, kind: type, option: str) -> list:
    """``"1,4,4"`` as a list of ``kind`` (int, or float: each finite, as every numeric option
    is, :func:`mjworm.cli.options.number`); a ParameterError naming ``option`` if not."""
    item = number(kind)
    try:
        values = [item(part) for part in text.split(",") if part.strip()]
    except argparse.ArgumentTypeError as exc:
        raise ParameterError(option, text, f"must be a comma-separated list of {kind.__name__}"
                             f" ({exc})") from None
    if not values:
        raise ParameterError(option, text, f"must list at least one {kind.__name__}")
    return values


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``mjworm rank``."""
    from mjworm.studies import ranking

    base = ranking.BASE_SCENARIO
    parser.add_argument("--n", type=number(int, at_least=2), required=True,
                        help="number of mass points N")
    parser.add_argument("--scenario", default=base,
                        help=f"base scenario (default: {base}, Table 4, 30 deg, 40 s)")
    add_overrides(parser)
    add_backend(parser, default="ode")
    parser.add_argument("--a", default=None, metavar="A1,A2,...",
                        help="rank only these numbers of resting points (default: 1..N-1)")
    parser.add_argument("--weights", default="1,4,4", metavar="W1,W2,W3",
                        help="w1 (gain), w2 (spikes), w3 (actuators) of eq. 9 (default 1,4,4)")
    parser.add_argument("--transient-periods", type=number(above=0), default=1.0, metavar="P",
                        help="transient window: the first P periods (default 1)")
    parser.add_argument("--stationary-periods", type=number(above=0), default=1.0, metavar="P",
                        help="stationary window: the last P periods of the run (default 1)")
    parser.add_argument("--actuator-load", choices=ranking.ACTUATOR_LOADS, default="abs",
                        help="u_j,max of eq. 8 from |u_j| (default; mirror pairs tie), or the "
                             "signed largest tension or compression")
    add_threads(parser, "split the batch over K threads, one shard each (default: every core "
                        "for mujoco, 1 for ode)")
    add_out(parser, "output folder for ranking.csv and ranking.json (default: runs/rank_n<N>)",
            force="replace an existing ranking")
    add_quiet(parser)


def main(args: argparse.Namespace) -> int:
    """Simulate, rank, print the best gaits, write CSV and JSON."""
    from mjworm.studies import ranking

    weights = parse_list(args.weights, float, "--weights")
    if len(weights) != 3:
        raise ParameterError("--weights", args.weights, "must be three numbers w1,w2,w3")
    params = ranking.RankingParams(weight_gain=weights[0], weight_spike=weights[1],
                                   weight_actuator=weights[2],
                                   transient_periods=args.transient_periods,
                                   stationary_periods=args.stationary_periods,
                                   actuator_load=args.actuator_load)
    sc = ranking.ranking_scenario(args.n, args.overrides, args.scenario)
    a_values = parse_list(args.a, int, "--a") if args.a is not None else None
    gait_list = ranking.gaits_to_rank(args.n, a_values)
    out = args.out if args.out is not None else Path("runs") / f"rank_n{args.n}"
    check_output(out, RANKING_FILES, args.force)
    with lock_folder(out):  # also checks before the runs that out can be written
        check_output(out, RANKING_FILES, args.force)
        return _rank(args, sc, params, a_values, gait_list, out)


def _rank(args: argparse.Namespace, sc: Scenario, params: RankingParams,
          a_values: list[int] | None, gait_list: list, out: Path) -> int:
    from mjworm.sim.progress import progress_bar
    from mjworm.studies import ranking

    label = f"rank N={args.n}: {len(gait_list)} gaits [{args.backend}]"

    def compute() -> ranking.Ranking:
        try:
            with progress_bar(sc.duration, label) as bar:
                def advance(t: float) -> None:
                    bar.update(t - bar.n)

                return ranking.rank(sc, a_values, args.backend, params,
                                    progress=None if args.quiet else advance,
                                    threads=args.threads)
        except NotImplementedError as exc:
            raise UsageError(f"--backend {args.backend}: {exc}") from None

    return compute_and_write("ranking", compute, ranking.write_ranking, ranking.format_ranking,
                             out, args.quiet)
