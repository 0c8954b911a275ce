"""The analytic backend: eq. 4 integrated with numpy, for a batch of worms at once.

``m x_i'' = S_i - S_{i+1} + F_Z,i - m g sin(alpha)`` with the link force
``S_j = c (l_j - l0) + d l_j' + u_j`` and ``S_0 = S_N = 0``. The step is semi-implicit
(symplectic) Euler, the same scheme as MuJoCo's Euler integrator: the forces are evaluated at
the start of the step, the velocity is updated, then the position with the new velocity. The
ideal spikes (eq. 2) are solved exactly per mass (Moreau time stepping): with the free
velocity ``v_free = v + dt F / m``, ``v+ = max(v_free, 0)`` and ``F_Z = m (v+ - v_free) / dt``,
which at ``v = 0`` is exactly eq. 3.
"""

from __future__ import annotations

import numpy as np

from mjworm.params import WormParams


def spike_step(velocity: np.ndarray, force: np.ndarray, mass: float,
               dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact per-mass complementarity over one step: (new velocity, spike force F_Z >= 0)."""
    free = velocity + (dt / mass) * force
    new = np.maximum(free, 0.0)
    return new, (mass / dt) * (new - free)


def link_forces(worm: WormParams, x: np.ndarray, v: np.ndarray,
                actuator_force: np.ndarray) -> np.ndarray:
    """N, link forces S_j = c (l_j - l0) + d l_j' + u_j, (B, N-1); positive is tension."""
    length = x[:, :-1] - x[:, 1:]
    rate = v[:, :-1] - v[:, 1:]
    return worm.stiffness * (length - worm.rest_length) + worm.damping * rate + actuator_force


def applied_forces(worm: WormParams, x: np.ndarray, v: np.ndarray, actuator_force: np.ndarray,
                   slope_rad: np.ndarray, gravity: float) -> np.ndarray:
    """N, all forces on each mass but the spike force, (B, N)."""
    tension = link_forces(worm, x, v, actuator_force)
    force = np.empty_like(x)
    force[:, :] = (-worm.mass * gravity * np.sin(slope_rad))[:, None]
    force[:, 1:] += tension
    force[:, :-1] -= tension
    return force


class OdePhysics:
    """The worm chain on the ramp, integrated with numpy; positions and velocities (B, N)."""

    def __init__(self, worm: WormParams, *, dt: float, gravity: float, x0: np.ndarray) -> None:
        self.worm = worm
        self.dt = float(dt)
        self.gravity = float(gravity)
        self.x = np.array(x0, dtype=float)
        if self.x.ndim != 2 or self.x.shape[1] != worm.n:
            raise ValueError(f"x0 must have shape (batch, {worm.n}), got {self.x.shape}")
        self.v = np.zeros_like(self.x)
        self.spike_force = np.zeros_like(self.x)

    def step(self, actuator_force: np.ndarray, slope_rad: np.ndarray) -> np.ndarray:
        """Advance one step under forces u (B, N-1) on slopes (B,); returns F_Z (B, N)."""
        force = applied_forces(self.worm, self.x, self.v, actuator_force, slope_rad,
                               self.gravity)
        self.v, self.spike_force = spike_step(self.v, force, self.worm.mass, self.dt)
        self.x = self.x + self.dt * self.v
        return self.spike_force
