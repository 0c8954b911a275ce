"""Every error mjworm raises on purpose, in one module at the bottom of the layers.

A bad input raises :class:`ParameterError` (a scenario key, a function argument) or one of its
kinds; the command line prints it in one line and exits with code 2. A run that blows up
raises :class:`SimulationDiverged`, which says when and what.
"""

from __future__ import annotations

import pickle
import re
from typing import Any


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


class _Shown:
    """Stands in for a value that cannot be pickled, in an error that was: its repr is the
    value's (cut as in the message), so that the message comes back the same."""

    def __init__(self, text: str) -> None:
        self.text = text

    def __repr__(self) -> str:
        return self.text

    def __eq__(self, other: object) -> bool:
        return isinstance(other, _Shown) and other.text == self.text

    def __hash__(self) -> int:
        return hash(self.text)


def _picklable(value: object) -> object:
    """``value`` if it pickles, else a :class:`_Shown` of its short repr."""
    try:
        pickle.dumps(value)
    except Exception:  # noqa: BLE001 -- any value can fail to pickle in its own way
        return _Shown(short_repr(value))
    return value


def _reduced(error: BaseException, args: tuple[object, ...]) -> tuple[Any, ...]:
    """What pickles ``error``: its class called with its own ``__init__`` arguments (the
    default passes the message, which that ``__init__`` does not take), and its attributes,
    each value that cannot be pickled replaced by its repr (:class:`_Shown`)."""
    state = {name: _picklable(value) for name, value in vars(error).items()}
    return type(error), tuple(_picklable(arg) for arg in args), state


class ParameterError(ValueError):
    """A parameter has a bad value; the message names the field and the value.

    Like every error of this module it pickles to an equal error (same class, message and
    attributes), so that it crosses a process pool intact (a value that cannot be pickled
    comes back as its repr)."""

    def __init__(self, key: str, value: object, reason: str) -> None:
        self.key = key
        self.value = value
        self.reason = reason
        shown = key if key.isprintable() else repr(key)
        super().__init__(f"{shown} = {short_repr(value)}: {' '.join(str(reason).split())}")

    def __reduce__(self) -> tuple[Any, ...]:
        return _reduced(self, (self.key, self.value, self.reason))


class ScenarioError(ParameterError):
    """A scenario file, key or override is bad; the message names it."""


class UsageError(Exception):
    """A command-line or output problem to report in one line with exit code 2."""

    def __reduce__(self) -> tuple[Any, ...]:
        return _reduced(self, self.args)


class SimulationDiverged(RuntimeError):
    """A quantity became NaN or infinite, or the physics engine warned; says when and what."""

    def __init__(self, t: float, quantity: str, detail: str = "") -> None:
        self.t = t
        self.quantity = quantity
        self.detail = detail
        message = f"simulation diverged at t = {t:.6g} s: {quantity}"
        super().__init__(message + (f" ({detail})" if detail else ""))

    def __reduce__(self) -> tuple[Any, ...]:
        return _reduced(self, (self.t, self.quantity, self.detail))
