"""Progress bars on stderr for long runs, rankings, sweeps and videos."""

from __future__ import annotations

import sys
import time
from typing import Any, TextIO

from tqdm import tqdm

#: s of wall time between two progress lines where stderr is not a terminal (a log, a pipe).
LOG_INTERVAL = 10.0
#: The frame counter's text: frames done of all, time taken and left, rate.
FRAMES_FORMAT = "{n}/{total} frames [{elapsed} taken, {remaining} left, {frame_rate}]"


def progress_bar(total: float, description: str, unit: str = "s"):
    """A tqdm progress bar on stderr (silent when stderr is not a terminal)."""
    return tqdm(total=total, desc=description, unit=unit, leave=False, disable=None,
                file=sys.stderr, bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} {unit} "
                "[{elapsed}<{remaining}]")


def frames_bar(total: int, description: str, stream: TextIO | None = None) -> Any:
    """Frames done of ``total``, with the rate and the time left, on ``stream`` (stderr):
    a tqdm bar on a terminal, else (a log, a pipe) a :class:`LogProgress` line every
    :data:`LOG_INTERVAL` s and one at the end."""
    stream = sys.stderr if stream is None else stream
    if _is_terminal(stream):
        return FramesBar(total=total, desc=description, unit="frame", leave=False, file=stream,
                         bar_format="{l_bar}{bar}| " + FRAMES_FORMAT)
    return LogProgress(total, description, stream)


def frame_rate(done: int, elapsed: float, rate: float | None = None) -> str:
    """The rate as text, ``"12.3 frames/s"`` (tqdm's ``rate``, else done / elapsed)."""
    if rate is None:
        rate = done / elapsed if elapsed > 0 and done else None
    return "? frames/s" if rate is None else f"{rate:.1f} frames/s"


class FramesBar(tqdm):
    """tqdm's bar with the rate as :func:`frame_rate` (``{frame_rate}`` in the format)."""

    @property
    def format_dict(self) -> dict:
        values = super().format_dict
        values["frame_rate"] = frame_rate(values["n"], values["elapsed"], values.get("rate"))
        return values


def _is_terminal(stream: TextIO) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):  # no isatty, or a closed stream
        return False


class LogProgress:
    """Progress as plain lines (tqdm's numbers without the bar) for a stream that is not a
    terminal: one every :data:`LOG_INTERVAL` s of wall time, and one at :meth:`close`.
    Counts like a tqdm bar (:meth:`update`, :attr:`n`, a context manager)."""

    def __init__(self, total: int, description: str, stream: TextIO,
                 interval: float | None = None) -> None:
        self.total, self.description, self.stream = total, description, stream
        self.interval = LOG_INTERVAL if interval is None else interval
        self.n = 0
        self.start = self.last = time.perf_counter()
        self.closed = False

    def text(self, now: float) -> str:
        """The line for the count at wall time ``now``."""
        elapsed = now - self.start
        return tqdm.format_meter(self.n, self.total, elapsed, prefix=self.description,
                                 unit="frame", bar_format="{desc}: " + FRAMES_FORMAT,
                                 frame_rate=frame_rate(self.n, elapsed))

    def update(self, count: int = 1) -> None:
        """``count`` more done; a line when :attr:`interval` s passed since the last one."""
        self.n += count
        now = time.perf_counter()
        if now - self.last >= self.interval:
            self.last = now
            print(self.text(now), file=self.stream, flush=True)

    def close(self) -> None:
        """The last line (once)."""
        if not self.closed:
            self.closed = True
            print(self.text(time.perf_counter()), file=self.stream, flush=True)

    def __enter__(self) -> LogProgress:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
