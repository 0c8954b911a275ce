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

from collections.abc import Callable
from typing import Any

import numpy as np
from numba import njit

#: numba's options of every kernel (``jit_options`` of an ``overload`` too).
KERNEL_OPTIONS: dict[str, Any] = {"cache": True, "_nrt": False}


def kernel(function: Callable | None = None, /, **options: Any) -> Any:
    """``njit`` with :data:`KERNEL_OPTIONS`, as ``@kernel`` or ``@kernel(inline="always")``."""
    jit = njit(**KERNEL_OPTIONS, **options)
    return jit if function is None else jit(function)


@kernel(inline="always")
def copy_into(source: np.ndarray, target: np.ndarray) -> None:
    """``target[...] = source`` for two arrays of one shape, element by element."""
    for index in np.ndindex(source.shape):
        target[index] = source[index]
