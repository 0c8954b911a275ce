"""``mjworm models``: write the MuJoCo scene files ``worm_n{N}.xml``, or print one."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from mjworm.cli.options import number
from mjworm.errors import UsageError

NAME = "models"
HELP = "write the MuJoCo scene files models/worm_n{N}.xml (or print one)"
DEFAULT_DIR = Path("models")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``[--write DIR] [--n N]``."""
    from mjworm.engines.mujoco import model

    sizes = ", ".join(map(str, model.SCENE_SIZES))
    parser.add_argument("--write", type=Path, default=None, metavar="DIR",
                        help=f"write worm_n{{N}}.xml for N = {sizes} into DIR "
                             f"(default: {DEFAULT_DIR})")
    parser.add_argument("--n", type=number(int, at_least=2), default=None,
                        help="only the scene of N mass points: printed, or written with --write")


def main(args: argparse.Namespace) -> int:
    """Write the scenes (and print their paths), or print the scene of ``--n``."""
    from mjworm.engines.mujoco import model

    if args.n is not None and args.write is None:
        sys.stdout.write(model.scene_xml(args.n))
        return 0
    sizes = model.SCENE_SIZES if args.n is None else (args.n,)
    folder = args.write or DEFAULT_DIR
    try:
        paths = model.write_scenes(folder, sizes)
    except OSError as exc:
        raise UsageError(f"--write {folder}: cannot write there ({exc.strerror or exc})"
                         ) from None
    for path in paths:
        print(path)
    return 0
