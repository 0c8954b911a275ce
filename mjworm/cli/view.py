"""``mjworm view``: watch a scenario live in a browser (or a window), or replay a run folder."""

from __future__ import annotations

import argparse
import os
import socket
import sys
from pathlib import Path
from typing import NoReturn

from mjworm.cli.options import (
    EXIT_FAILED,
    EXIT_INTERRUPTED,
    add_scenario,
    number,
    sigterm_as_interrupt,
)
from mjworm.errors import ParameterError, UsageError
from mjworm.viz.hosts import check_host_text

NAME = "view"
HELP = "watch a scenario live in the browser (MuJoCo Studio), or replay a run folder"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``SCENARIO|RUN_DIR [--set KEY=VALUE] [--speed X] [--host H] [--port P] [--native]``."""
    add_scenario(parser)
    parser.add_argument("--speed", type=number(above=0), default=1.0,
                        help="simulated seconds per wall-clock second (default 1: real time)")
    parser.add_argument("--host", default="127.0.0.1",
                        help="address to listen on (default 127.0.0.1: this machine only; "
                             "0.0.0.0 for every network, with a warning: no authentication)")
    parser.add_argument("--port", type=number(int, at_least=1, at_most=65535), default=None,
                        help="port to listen on (default: the first free one of 8080-8099; a "
                             "given port that is in use is an error)")
    parser.add_argument("--native", action="store_true",
                        help="open MuJoCo's native viewer window instead (needs a display)")


def check_host(host: str) -> None:
    """``--host`` must name an address of this machine: resolvable, and one a socket can be
    bound to; a UsageError naming the host if not (rather than "every port is in use"). An
    empty or blank host (an unset ``$HOST`` in a script) is refused: to the socket it means
    every interface, which must be asked for as 0.0.0.0 or ``::``."""
    try:
        check_host_text(host)
    except ParameterError as exc:
        raise UsageError(f"--host {host!r}: {exc.reason}") from None
    try:
        infos = socket.getaddrinfo(host, 0, type=socket.SOCK_STREAM,
                                   flags=socket.AI_PASSIVE)
    except (socket.gaierror, UnicodeError, ValueError) as exc:
        raise UsageError(f"--host {host}: not an address or a known host name "
                         f"({getattr(exc, 'strerror', None) or exc})") from None
    problem: OSError | None = None
    for family, kind, proto, _, address in infos:
        try:
            with socket.socket(family, kind, proto) as probe:
                probe.bind(address)
            return
        except OSError as exc:
            problem = exc
    raise UsageError(f"--host {host}: not an address of this machine to listen on "
                     f"({getattr(problem, 'strerror', None) or problem})")


def main(args: argparse.Namespace) -> int:
    """Serve the live run (or the replay) until Ctrl-C; exit code 130 then."""
    from mjworm.sim import scenario
    from mjworm.viz import render

    check_host(args.host)
    try:  # MuJoCo Studio comes with MuJoCo 4.1; mjworm itself runs on 3.3 too
        from mjworm.viz import viewer  # noqa: PLC0415 -- optional dependency
    except ImportError as exc:
        raise UsageError(f"mjworm view needs MuJoCo 4.1's Studio (pip install "
                         f"'mujoco>=4.1'): {exc}") from None
    folder = Path(args.scenario)
    if folder.is_dir() and (folder / "summary.json").is_file():
        if args.overrides:
            raise UsageError(f"--set: a run folder ({folder}) is replayed as it was recorded")
        try:
            result = render.load_run(folder)
            session = viewer.replay_session(result, speed=args.speed)
        except (FileNotFoundError, ValueError) as exc:
            raise UsageError(str(exc)) from None
        label = f"{result.scenario.name} [{result.backend}, replay]"
    else:
        sc = scenario.load(args.scenario, args.overrides)
        session = viewer.live_session(sc, speed=args.speed)
        label = f"{sc.name} [mujoco, live]"
    try:
        with sigterm_as_interrupt():  # SIGTERM stops the viewer as Ctrl-C does, exit 130
            if args.native:
                viewer.show_native(session, label=label)
            else:
                viewer.serve_web(session, host=args.host, port=args.port, label=label)
    finally:
        if viewer.lingering_threads():
            _exit_now(isinstance(sys.exc_info()[1], KeyboardInterrupt), viewer.TEARDOWN_WAIT)
    return 0


def _exit_now(interrupted: bool, waited: float) -> NoReturn:
    """End the process without tearing the interpreter down: MuJoCo Studio's threads are
    still running (:func:`mjworm.viz.viewer.lingering_threads`), and finalizing under them
    could crash. Says so; exit code 130 if interrupted, else 1."""
    print(f"mjworm view: the viewer's threads did not end within "
          f"{waited:g} s; exiting without waiting longer", file=sys.stderr)
    if interrupted:
        print("mjworm: interrupted", file=sys.stderr)
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(EXIT_INTERRUPTED if interrupted else EXIT_FAILED)
