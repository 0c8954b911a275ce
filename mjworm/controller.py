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

import numpy as np

from mjworm.params import ControllerParams


class LambdaTracker:
    """Adaptive lambda-tracking gain and PD law for ``batch`` worms at once."""

    def __init__(self, params: ControllerParams, batch: int = 1, t0: float = 0.0) -> None:
        self.params = params
        self.gain = np.full(batch, params.k0)  # N/m, k(t) of each worm
        self.entered = np.full(batch, float(t0))  # s, t_E: when ||e|| last entered the tube
        self.inside = np.ones(batch, dtype=bool)  # ||e|| < lambda at the last update

    def force(self, error: np.ndarray, error_rate: np.ndarray) -> np.ndarray:
        """N, actuator forces ``k (e + kappa e')`` for errors of shape (B, links)."""
        return self.gain[:, None] * (error + self.params.kappa * error_rate)

    def gain_rate(self, t: float, error_norm: np.ndarray) -> np.ndarray:
        """N/m/s, k' of eq. 5 at time ``t``; updates the t_E bookkeeping."""
        p = self.params
        inside = error_norm < p.lam
        self.entered = np.where(inside & ~self.inside, t, self.entered)
        self.inside = inside
        excess = np.maximum(error_norm - p.lam, 0.0)
        outside_rate = np.where(excess >= 1.0, p.gamma * excess**2, p.gamma * np.sqrt(excess))
        decay = np.where(t - self.entered >= p.t_d, -p.sigma * self.gain, 0.0)
        return np.where(inside, decay, outside_rate)

    def update(self, t: float, error_norm: np.ndarray, dt: float) -> np.ndarray:
        """Advance k by one explicit Euler step of length ``dt`` from time ``t``; returns k'."""
        rate = self.gain_rate(t, error_norm)
        self.gain = self.gain + dt * rate
        return rate
