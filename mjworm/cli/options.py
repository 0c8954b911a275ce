"""The options several subcommands share, each declared once, and the output checks."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

from mjworm.errors import UsageError
from mjworm.sim.run import BACKENDS, DEFAULT_BACKEND

#: Exit codes: the run failed (it diverged, or its results could not be written).
EXIT_FAILED = 1
#: Bad input: scenario, ``--set``, options, an existing result without ``--force``.
EXIT_BAD_INPUT = 2
#: Ctrl-C or SIGTERM; what was computed is saved.
EXIT_INTERRUPTED = 130


def add_overrides(parser: argparse.ArgumentParser) -> None:
    """Repeatable ``--set KEY=VALUE`` (into ``args.overrides``)."""
    parser.add_argument("--set", dest="overrides", action="append", default=[],
                        metavar="KEY=VALUE",
                        help="override a scenario key, value in TOML syntax, e.g. "
                             "--set spikes.mode=ratchet (repeatable)")


def add_scenario(parser: argparse.ArgumentParser) -> None:
    """The positional SCENARIO and repeatable ``--set KEY=VALUE``."""
    parser.add_argument("scenario", help="scenario file, or the name of one in tasks/")
    add_overrides(parser)


def add_backend(parser: argparse.ArgumentParser, default: str = DEFAULT_BACKEND) -> None:
    """``--backend mujoco|ode``."""
    parser.add_argument("--backend", choices=BACKENDS, default=default,
                        help=f"physics backend (default: {default})")


def add_out(parser: argparse.ArgumentParser, help_text: str, *,
            force: str | None = None, metavar: str | None = None) -> None:
    """``--out PATH`` and, when ``force`` (its help) is given, ``--force``."""
    parser.add_argument("--out", type=Path, default=None, metavar=metavar, help=help_text)
    if force is not None:
        parser.add_argument("--force", action="store_true", help=force)


def check_output(out: Path, names: Sequence[str], force: bool) -> None:
    """Refuse to overwrite a previous result in ``out`` unless ``force``."""
    if out.exists() and not out.is_dir():
        raise UsageError(f"--out {out}: is a file, not a folder")
    existing = [name for name in names if (out / name).exists()]
    if existing and not force:
        verb = "exists" if len(existing) == 1 else "exist"
        raise UsageError(f"--out {out}: {', '.join(existing)} {verb} already; "
                         "use --force to replace it, or another --out")


def add_threads(parser: argparse.ArgumentParser, help_text: str) -> None:
    """``--threads K``."""
    parser.add_argument("--threads", type=int, default=None, metavar="K", help=help_text)


def add_quiet(parser: argparse.ArgumentParser) -> None:
    """``--quiet``."""
    parser.add_argument("--quiet", action="store_true", help="print nothing but errors")


def add_video(parser: argparse.ArgumentParser) -> None:
    """The video options of ``run --video`` and ``render``: size, rate, camera, speed."""
    parser.add_argument("--fps", type=int, default=30, help="video frames per second")
    parser.add_argument("--width", type=int, default=640, help="video width in pixels")
    parser.add_argument("--height", type=int, default=360, help="video height in pixels")
    parser.add_argument("--camera", default=None,
                        help="camera: side (default, follows the worm), track, chase, overview")
    parser.add_argument("--speed", type=float, default=None,
                        help="video playback speed, simulated s per video s (default: automatic)")
