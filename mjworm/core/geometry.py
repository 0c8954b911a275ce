"""Geometry every body shares: the centre of mass, the heading frame of a chain, and the speeds
of its centre of mass over a window of a run."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

#: Full periods at the end of a run over which a planar summary's speeds are measured.
SPEED_PERIODS = 5


def centre_of_mass(x: np.ndarray) -> np.ndarray:
    """m, the centre of mass of equal point masses, (..., 2) from positions (..., N, 2)."""
    return np.mean(x, axis=-2)


def heading_frame(x0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The unit vectors of a chain's initial heading (tail to head) and across it (to its
    left), from its initial positions (N, 2)."""
    forward = x0[0] - x0[-1]
    forward = forward / np.linalg.norm(forward)
    return forward, np.array([-forward[1], forward[0]])


def speed_window(duration: float, frequency: float,
                 periods: int = SPEED_PERIODS) -> tuple[float, float]:
    """s, (start, end) of the last ``periods`` full periods of a run of ``duration``; from 0
    if the run is shorter."""
    period = 1.0 / frequency
    end = math.floor(duration / period + 1e-9) * period
    return max(0.0, end - periods * period), end


def speeds_between(start: float, end: float, com_start: np.ndarray, com_end: np.ndarray,
                   x0: np.ndarray) -> dict[str, Any]:
    """m/s, ``forward_speed`` and ``lateral_speed``: the centre of mass's displacement from
    ``com_start`` (at ``start``, s) to ``com_end`` (at ``end``) divided by ``end - start``,
    along the chain's initial heading and across it (to the left), from its initial positions
    x0 (N, 2); NaN for an empty window."""
    if not end > start:
        return {"forward_speed": math.nan, "lateral_speed": math.nan,
                "speed_window_s": [float(start), float(end)]}
    forward, left = heading_frame(x0)
    displacement = np.asarray(com_end) - np.asarray(com_start)
    return {"forward_speed": float(displacement @ forward / (end - start)),
            "lateral_speed": float(displacement @ left / (end - start)),
            "speed_window_s": [float(start), float(end)]}


def planar_speeds(t: np.ndarray, x: np.ndarray, frequency: float,
                  periods: int = SPEED_PERIODS) -> dict[str, Any]:
    """:func:`speeds_between` over the last ``periods`` full periods of samples (t (C,),
    x (C, N, 2)), the centre of mass interpolated at the window's ends."""
    start, end = speed_window(float(t[-1]), frequency, periods)
    com = centre_of_mass(x)
    at = [np.array([np.interp(s, t, com[:, k]) for k in range(2)]) for s in (start, end)]
    return speeds_between(start, end, at[0], at[1], x[0])
