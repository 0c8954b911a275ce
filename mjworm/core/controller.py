"""The adaptive lambda-tracking controller of eq. 5, for a batch of worms.

``u = k (e + kappa e')`` with ``e = l - l_ref``, and the gain adapts as

    k' = gamma (||e|| - lambda)^2     if ||e|| >= lambda + 1
         gamma (||e|| - lambda)^0.5   if lambda <= ||e|| < lambda + 1
         0                            if ||e|| < lambda and t - t_E <  t_d
         -sigma k                     if ||e|| < lambda and t - t_E >= t_d

where ``t_E`` is the last time ``||e||`` entered the tube. ``u_j > 0`` is a tension that
shortens link j. The object knows nothing of the backend; it imports no MuJoCo.
"""

from __future__ import annotations

import math

import numpy as np

from mjworm.core.kernel import kernel
from mjworm.core.params import ControllerParams


@kernel(inline="always")
def control_law(gain: float, error: float, error_rate: float, kappa: float) -> float:
    """N, the PD law of eq. 5 for one link: ``k (e + kappa e')``."""
    return gain * (error + kappa * error_rate)


@kernel
def force_from_error_into(error: np.ndarray, error_rate: np.ndarray, gain: np.ndarray,
                          kappa: float, force: np.ndarray) -> None:
    """:func:`control_law` over errors and error rates (B, links), in place."""
    for b in range(error.shape[0]):
        for j in range(error.shape[1]):
            force[b, j] = control_law(gain[b], error[b, j], error_rate[b, j], kappa)


@kernel(inline="always")
def tracking_force_into(x: np.ndarray, v: np.ndarray, l_ref: np.ndarray,
                        l_ref_rate: np.ndarray, gain: np.ndarray, kappa: float,
                        saturation: float, length: np.ndarray, error_norm: np.ndarray,
                        force: np.ndarray) -> None:
    """The control law ``u = k (e + kappa e')``, saturated at +-saturation, in place.

    From positions and velocities (B, N) and references (B, N-1) it writes the link lengths,
    the error norms ||e|| (B,) and the forces u (B, N-1).
    """
    for b in range(x.shape[0]):
        squares = 0.0
        for j in range(x.shape[1] - 1):
            link = x[b, j] - x[b, j + 1]
            error = link - l_ref[b, j]
            error_rate = v[b, j] - v[b, j + 1] - l_ref_rate[b, j]
            u = control_law(gain[b], error, error_rate, kappa)
            if u > saturation:
                u = saturation
            elif u < -saturation:
                u = -saturation
            length[b, j] = link
            force[b, j] = u
            squares += error * error
        error_norm[b] = math.sqrt(squares)


@kernel(inline="always")
def gain_rate_into(t: float, error_norm: np.ndarray, gain: np.ndarray, entered: np.ndarray,
                   inside: np.ndarray, lam: float, gamma: float, sigma: float, t_d: float,
                   rate: np.ndarray) -> None:
    """k' of eq. 5 for every worm, in place; updates t_E (``entered``) and ``inside``."""
    for b in range(gain.shape[0]):
        norm = error_norm[b]
        if norm < lam:
            if not inside[b]:
                entered[b] = t
            inside[b] = True
            rate[b] = -sigma * gain[b] if t - entered[b] >= t_d else 0.0
        else:
            inside[b] = False
            excess = norm - lam
            rate[b] = gamma * excess * excess if excess >= 1.0 else gamma * math.sqrt(excess)


class LambdaTracker:
    """Adaptive lambda-tracking gain and PD law for ``batch`` worms at once."""

    def __init__(self, params: ControllerParams, batch: int = 1, t0: float = 0.0) -> None:
        self.params = params
        self.gain = np.full(batch, params.k0)  # N/m, k(t) of each worm
        self.entered = np.full(batch, float(t0))  # s, t_E: when ||e|| last entered the tube
        self.inside = np.ones(batch, dtype=bool)  # ||e|| < lambda at the last update

    def force(self, error: np.ndarray, error_rate: np.ndarray) -> np.ndarray:
        """N, actuator forces ``k (e + kappa e')`` for errors of shape (B, links)."""
        error = np.atleast_2d(np.asarray(error, dtype=float))
        force = np.empty_like(error)
        force_from_error_into(error, np.atleast_2d(np.asarray(error_rate, dtype=float)),
                              self.gain, self.params.kappa, force)
        return force

    def gain_rate(self, t: float, error_norm: np.ndarray,
                  out: np.ndarray | None = None) -> np.ndarray:
        """N/m/s, k' of eq. 5 at time ``t``; updates the t_E bookkeeping."""
        p = self.params
        rate = np.empty_like(self.gain) if out is None else out
        gain_rate_into(float(t), np.asarray(error_norm, dtype=float), self.gain, self.entered,
                       self.inside, p.lam, p.gamma, p.sigma, p.t_d, rate)
        return rate

    def update(self, t: float, error_norm: np.ndarray, dt: float,
               out: np.ndarray | None = None) -> np.ndarray:
        """Advance k by one explicit Euler step of length ``dt`` from time ``t``; returns k'."""
        rate = self.gain_rate(t, error_norm, out)
        self.gain += dt * rate
        return rate
