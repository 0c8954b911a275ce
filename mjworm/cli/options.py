"""The options several subcommands share, each declared once, and the output checks."""

from __future__ import annotations

import argparse
import contextlib
import math
import signal
import sys
import tempfile
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

from mjworm.errors import SimulationDiverged, UsageError, one_line
from mjworm.sim import BACKENDS, DEFAULT_BACKEND


def print_error(message: object) -> None:
    """``mjworm: error: MESSAGE`` on stderr, always one line."""
    print(f"mjworm: error: {one_line(str(message))}", file=sys.stderr)


#: Exit codes: the run failed (it diverged, or its results could not be written).
EXIT_FAILED = 1
#: Bad input: scenario, ``--set``, options, an existing result without ``--force``.
EXIT_BAD_INPUT = 2
#: Ctrl-C or SIGTERM; what was computed is saved.
EXIT_INTERRUPTED = 130


class Terminated(KeyboardInterrupt):
    """SIGTERM, handled like Ctrl-C: the command stops as it does on Ctrl-C, exit code 130."""


def _raise_terminated(signum: int, frame: object) -> None:
    raise Terminated


@contextlib.contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """While open, SIGTERM raises :class:`Terminated` (a KeyboardInterrupt) as Ctrl-C does,
    instead of ending the process at once (a sweep's workers or a viewer's threads left
    running)."""
    previous = signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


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


def number(kind: type[int] | type[float] = float, *, at_least: float | None = None,
           above: float | None = None, at_most: float | None = None,
           unit: str = "") -> Callable[[str], int | float]:
    """An argparse type for every numeric option: the text as a ``kind`` (int or float),
    finite, and within the bounds given (``at_least`` <= value, ``above`` < value, value <=
    ``at_most``), else argparse's error naming the option, exit code 2 (as a scenario key's
    bad value is refused, before any work)."""
    what = "an integer" if kind is int else "a finite number"
    bounds = [f"{sign} {int(b) if float(b).is_integer() else b}"
              for sign, b in ((">=", at_least), (">", above), ("<=", at_most)) if b is not None]
    wanted = " ".join([what, " and ".join(bounds), unit]).split()

    def parse(text: str) -> int | float:
        try:
            value = kind(text)
        except (TypeError, ValueError):
            value = None
        if value is not None and kind is float and not math.isfinite(value):
            value = None
        if value is None or (at_least is not None and value < at_least) \
                or (above is not None and value <= above) \
                or (at_most is not None and value > at_most):
            raise argparse.ArgumentTypeError(f"{text!r}: must be {' '.join(wanted)}")
        return value

    parse.__name__ = kind.__name__  # argparse names the type with it
    return parse


#: An integer >= 1 (a count: frames per second, pixels, workers, threads, rounds).
COUNT = number(int, at_least=1)
#: A finite number of seconds > 0.
SECONDS = number(float, above=0, unit="s")


def path_argument(text: str) -> Path:
    """An argparse type: a path, not empty (``--out ''`` would mean the current folder) and
    without a NUL character (which no file system takes)."""
    if not text.strip():
        raise argparse.ArgumentTypeError(f"{text!r}: must not be empty")
    if "\x00" in text:
        raise argparse.ArgumentTypeError(f"{text!r}: a path cannot hold a NUL character")
    return Path(text)


def add_out(parser: argparse.ArgumentParser, help_text: str, *,
            force: str | None = None, metavar: str | None = None) -> None:
    """``--out PATH`` and, when ``force`` (its help) is given, ``--force``."""
    parser.add_argument("--out", type=path_argument, default=None, metavar=metavar,
                        help=help_text)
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


def check_writable_folder(folder: Path, flag: str = "--out") -> None:
    """Create ``folder`` if needed and check that files can be written there (before any
    work is done); a UsageError naming ``flag`` if not."""
    if folder.exists() and not folder.is_dir():
        raise UsageError(f"{flag} {folder}: is a file, not a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
        probe = tempfile.NamedTemporaryFile(dir=folder, prefix=".mjworm-probe-")
        probe.close()
    except OSError as exc:
        raise UsageError(f"{flag} {folder}: cannot write there ({exc.strerror or exc})"
                         ) from None


def check_writable_file(path: Path, flag: str, *, force: bool | None = None,
                        suffixes: Sequence[str] = ()) -> None:
    """Check before any work that ``path`` can be written: not a folder, its folder
    writable, one of ``suffixes`` (if given), and, unless ``force`` is None, not an
    existing file without ``force``."""
    if suffixes and path.suffix.lower() not in suffixes:
        raise UsageError(f"{flag} {path}: must end in {', '.join(suffixes)}")
    if path.is_dir():
        raise UsageError(f"{flag} {path}: is a folder, not a file")
    if force is False and path.exists():
        raise UsageError(f"{flag} {path}: exists already; use --force to replace it")
    check_writable_folder(path.parent, flag)


#: The lock file of an output folder in use (:func:`lock_folder`).
LOCK_NAME = ".mjworm.lock"


@contextlib.contextmanager
def lock_folder(folder: Path, flag: str = "--out") -> Iterator[None]:
    """Hold ``folder`` for this process: a second mjworm writing there is refused at once
    with a UsageError (a lock file, :data:`LOCK_NAME`, held through filelock and removed
    when the run ends)."""
    import filelock  # here, not at the top: it costs mjworm --help 0.1 s

    created = not folder.exists()
    check_writable_folder(folder, flag)
    path = folder / LOCK_NAME
    lock = filelock.FileLock(path, timeout=0)
    while True:
        try:
            lock.acquire()
        except filelock.Timeout:
            raise UsageError(f"{flag} {folder}: another mjworm run is writing there (it holds "
                             f"{path}); wait for it, or use another {flag}") from None
        if path.exists():
            break
        lock.release()  # a run that ended removed the file we opened: lock the new one
    try:
        yield
    finally:
        path.unlink(missing_ok=True)  # while still held, so no other run holds a removed file
        lock.release()
        if created and not any(folder.iterdir()):
            folder.rmdir()  # nothing was written: leave no empty folder


def add_threads(parser: argparse.ArgumentParser, help_text: str) -> None:
    """``--threads K``."""
    parser.add_argument("--threads", type=COUNT, default=None, metavar="K", help=help_text)


def add_quiet(parser: argparse.ArgumentParser) -> None:
    """``--quiet``."""
    parser.add_argument("--quiet", action="store_true", help="print nothing but errors")


def add_video(parser: argparse.ArgumentParser) -> None:
    """The video options of ``run --video`` and ``render``: size, rate, camera, speed."""
    parser.add_argument("--fps", type=COUNT, default=30, help="video frames per second")
    parser.add_argument("--width", type=COUNT, default=640, help="video width in pixels")
    parser.add_argument("--height", type=COUNT, default=360, help="video height in pixels")
    parser.add_argument("--camera", default=None,
                        help="camera: the line worm's side (its default, follows the worm), "
                             "track, chase, overview; a planar body's top (its default, from "
                             "above) or side")
    parser.add_argument("--speed", type=number(above=0), default=None,
                        help="video playback speed, simulated s per video s (default: automatic)")


def compute_and_write(what: str, compute: Callable[[], object],
                      write: Callable[[object, Path], dict[str, Path]],
                      show: Callable[[object], str], out: Path, quiet: bool) -> int:
    """A study's end as every study subcommand ends (``rank``, ``gaits``): compute it, write
    its files into ``out``, print it and the files; a divergence or a failed write is one line
    naming ``what`` and :data:`EXIT_FAILED`, with nothing (or what could be) written."""
    try:
        result = compute()
    except SimulationDiverged as exc:
        print_error(f"a {what} run diverged: {exc}; nothing was written "
                    "(a smaller integration.dt may help)")
        return EXIT_FAILED
    try:
        paths = write(result, out)
    except OSError as exc:
        print_error(f"writing the {what} to {out} failed ({exc.strerror or exc})")
        return EXIT_FAILED
    if not quiet:
        print(show(result))
        for name, path in paths.items():
            print(f"  {name:<5} {path}")
    return 0
