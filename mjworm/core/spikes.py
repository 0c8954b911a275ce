"""The ideal spikes of eq. 2-3, solved exactly per mass over one step (Moreau time stepping).

With the free velocity ``v_free = v + dt F / m`` of a mass under all its other forces ``F``,
``v+ = max(v_free, 0)`` and ``F_Z = m (v+ - v_free) / dt >= 0``, so that ``v+ F_Z = 0``; at
``v = 0`` this is exactly eq. 3. Both engines call this one kernel.
"""

from __future__ import annotations

import numpy as np

from mjworm.core.kernel import kernel


@kernel(inline="always")
def spike_step_into(velocity: np.ndarray, force: np.ndarray, mass: float, dt: float,
                    new_velocity: np.ndarray, spike_force: np.ndarray) -> None:
    """Exact per-mass complementarity over one step, in place, for (B, N) arrays.

    Writes the velocity after the step (``new_velocity``, which may be ``velocity``) and the
    spike force F_Z >= 0 with ``v F_Z = 0`` (eq. 2-3). Allocates nothing.
    """
    for b in range(velocity.shape[0]):
        for i in range(velocity.shape[1]):
            free = velocity[b, i] + (dt / mass) * force[b, i]
            new, spike_force[b, i] = spike_velocity(free, mass, dt)
            new_velocity[b, i] = new


@kernel(inline="always")
def spike_velocity(free: float, mass: float, dt: float) -> tuple[float, float]:
    """(v+, F_Z): one mass's velocity after the step and its spike force, from its free
    velocity ``free``: ``v+ = max(free, 0)``, ``F_Z = m (v+ - free) / dt >= 0``."""
    new = max(free, 0.0)
    return new, (mass / dt) * (new - free)
