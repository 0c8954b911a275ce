"""Progress bars on stderr for long runs, rankings and sweeps."""

from __future__ import annotations

import sys

from tqdm import tqdm


def progress_bar(total: float, description: str, unit: str = "s"):
    """A tqdm progress bar on stderr (silent when stderr is not a terminal)."""
    return tqdm(total=total, desc=description, unit=unit, leave=False, disable=None,
                file=sys.stderr, bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} {unit} "
                "[{elapsed}<{remaining}]")
