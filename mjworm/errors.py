"""Every error mjworm raises on purpose, in one module at the bottom of the layers.

A bad input raises :class:`ParameterError` (a scenario key, a function argument) or one of its
kinds; the command line prints it in one line and exits with code 2. A run that blows up
raises :class:`SimulationDiverged`, which says when and what.
"""

from __future__ import annotations

import re


def short_repr(value: object, limit: int = 80) -> str:
    """``repr(value)`` on one line (a multi-line repr, e.g. of an array, joined at its line
    breaks), cut to about ``limit`` characters."""
    text = re.sub(r"\s*\n\s*", " ", repr(value))
    return text if len(text) <= limit else text[: limit - 3] + "..."


#: The characters at which ``str.splitlines`` breaks a line, each with its escape.
_LINE_BREAKS = str.maketrans({c: repr(c)[1:-1] for c in "\n\r\x0b\x0c\x1c\x1d\x1e\x85\u2028\u2029"})


def one_line(text: str) -> str:
    """``text`` with every line break escaped, so that a message stays one line."""
    return str(text).translate(_LINE_BREAKS)


class ParameterError(ValueError):
    """A parameter has a bad value; the message names the field and the value."""

    def __init__(self, key: str, value: object, reason: str) -> None:
        self.key = key
        self.value = value
        self.reason = reason
        shown = key if key.isprintable() else repr(key)
        super().__init__(f"{shown} = {short_repr(value)}: {' '.join(str(reason).split())}")


class ScenarioError(ParameterError):
    """A scenario file, key or override is bad; the message names it."""


class UsageError(Exception):
    """A command-line or output problem to report in one line with exit code 2."""


class SimulationDiverged(RuntimeError):
    """A quantity became NaN or infinite, or the physics engine warned; says when and what."""

    def __init__(self, t: float, quantity: str, detail: str = "") -> None:
        self.t = t
        self.quantity = quantity
        message = f"simulation diverged at t = {t:.6g} s: {quantity}"
        super().__init__(message + (f" ({detail})" if detail else ""))
