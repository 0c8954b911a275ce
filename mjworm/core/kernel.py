"""How every compiled kernel is compiled: numba's ``njit``, cached, without reference counting.

The kernels only read and write arrays their caller holds (they allocate nothing), so numba's
runtime (NRT) has nothing to manage for them; with it, every array a kernel passes on or takes
from a bundle costs an atomic increment and decrement, which were about three quarters of a
single worm's step (N = 10). Without it the numbers are the same, bitwise. A kernel that
allocates does not compile with these options ("NRT required but not enabled"), nor does a
slice assignment between arrays (it may copy an overlapping source first): they copy with
:func:`copy_into`.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
from numba import njit
from numba.core import event

#: numba's options of every kernel (``jit_options`` of an ``overload`` too).
KERNEL_OPTIONS: dict[str, Any] = {"cache": True, "_nrt": False}


def kernel(function: Callable | None = None, /, **options: Any) -> Any:
    """``njit`` with :data:`KERNEL_OPTIONS`, as ``@kernel`` or ``@kernel(inline="always")``."""
    jit = njit(**KERNEL_OPTIONS, **options)
    return jit if function is None else jit(function)


class CompileClock(event.Listener):
    """The seconds numba spends compiling kernels (not loading them from its cache) while it
    listens, in :attr:`seconds`; ``on_first`` is called once, as the first compile starts."""

    def __init__(self, on_first: Callable[[], None] | None = None) -> None:
        self.seconds = 0.0
        self._depth = 0  # a kernel's callees compile inside its own compile
        self._began = 0.0
        self._on_first = on_first

    def on_start(self, event: event.Event) -> None:
        if self._depth == 0:
            if self._on_first is not None:
                notify, self._on_first = self._on_first, None
                notify()
            self._began = time.perf_counter()
        self._depth += 1

    def on_end(self, event: event.Event) -> None:
        self._depth -= 1
        if self._depth == 0:
            self.seconds += time.perf_counter() - self._began


@contextlib.contextmanager
def compile_clock(on_first: Callable[[], None] | None = None) -> Iterator[CompileClock]:
    """A :class:`CompileClock` listening to numba's compile events within the block."""
    clock = CompileClock(on_first)
    with event.install_listener("numba:compile", clock):
        yield clock


@kernel(inline="always")
def copy_into(source: np.ndarray, target: np.ndarray) -> None:
    """``target[...] = source`` for two arrays of one shape, element by element."""
    for index in np.ndindex(source.shape):
        target[index] = source[index]
