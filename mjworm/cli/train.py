"""``mjworm train TASK``: learn a policy with PPO, then compare it with the paper's controller."""

from __future__ import annotations

import argparse
from pathlib import Path

from mjworm.cli.options import (
    COUNT,
    SECONDS,
    add_out,
    check_output,
    check_writable_folder,
    number,
)
from mjworm.errors import UsageError

NAME = "train"
HELP = "train a PPO policy on a suite task (needs mjworm[rl]) and compare it with the paper's"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``TASK [--minutes M] [--timesteps T] [--envs B] [--backend B] [--seeds S] [--egocentric]
    [--out DIR]``."""
    parser.add_argument("task", nargs="?", default="gait",
                        help="suite task (default gait; the comparison needs the gait task)")
    parser.add_argument("--minutes", type=number(above=0), default=45.0,
                        help="wall-clock budget of the learning (default 45)")
    parser.add_argument("--timesteps", type=COUNT, default=None,
                        help="stop after this many worm control steps instead")
    parser.add_argument("--envs", type=COUNT, default=16, help="worms in the vector env")
    parser.add_argument("--backend", choices=("ode", "mujoco"), default="ode",
                        help="engine of the training (evaluation runs on MuJoCo)")
    parser.add_argument("--seed", type=number(int, at_least=0, at_most=2**32 - 1), default=0,
                        help="seed of the learning")
    parser.add_argument("--seeds", type=COUNT, default=5,
                        help="evaluation episodes (seeds 1000..), each policy the same starts")
    parser.add_argument("--time-limit", type=SECONDS, default=None, metavar="S",
                        help="episode length in s (default the scenario's duration)")
    parser.add_argument("--egocentric", action="store_true",
                        help="train on the egocentric observations of the -v1 ids (no time, "
                             "positions relative to the centre of mass, backward slip)")
    parser.add_argument("--evaluate-only", action="store_true",
                        help="skip the learning; evaluate the model in --out")
    add_out(parser, "folder for the model, curve and table (default runs/train_TASK)",
            force="overwrite a previous training there", metavar="DIR")


def main(args: argparse.Namespace) -> int:
    """Train (unless --evaluate-only), evaluate and print the table."""
    from mjworm.suite import train

    out = args.out or Path("runs") / f"train_{args.task}"
    train.check_task(args.task)
    task_kwargs = {} if args.time_limit is None else {"time_limit": args.time_limit}
    if args.egocentric:
        task_kwargs["egocentric"] = True
    if args.evaluate_only:
        if not (out / train.MODEL_FILE).exists():
            raise UsageError(f"--out {out}: holds no {train.MODEL_FILE} to evaluate")
    else:
        check_output(out, [train.MODEL_FILE, train.CURVE_FILE], args.force)
        check_writable_folder(out)  # before the learning, not after it
        settings = train.TrainingSettings(task=args.task, minutes=args.minutes,
                                          timesteps=args.timesteps, num_envs=args.envs,
                                          backend=args.backend, seed=args.seed)
        train.train(settings, out, task_kwargs=task_kwargs,
                    report=lambda text: print(text, flush=True))
        print(f"model, normalisation and learning curve in {out}")
    if args.task != "gait":
        return 0
    result = train.evaluate(out, range(1000, 1000 + args.seeds), task_kwargs=task_kwargs,
                            report=lambda text: print(text, flush=True))
    print(train.format_table(result))
    return 0
