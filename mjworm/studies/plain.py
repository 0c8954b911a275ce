"""A plain implementation of the worm, written the way a user would: one numpy loop per step.

It follows DESIGN.md section 1 directly and shares no code with the rest of mjworm, so it is
two things: the baseline that ``mjworm bench`` measures the library against, and an
independent implementation that the tests compare the library with. It covers a fixed gait at
a fixed frequency on a constant slope (Example 1), without gait transition.
"""

from __future__ import annotations

import math

import numpy as np


def plain_run(*, n: int = 10, a: int = 1, start: int = 1, direction: str = "r",
              duration: float = 40.0, dt: float = 2e-4, slope_deg: float = 30.0,
              mass: float = 1.0, stiffness: float = 10.0, damping: float = 5.0,
              rest_length: float = 1.0, epsilon: float = 0.4, lam: float = 0.05,
              kappa: float = 1.0, t_d: float = 2.0, gamma: float = 500.0, sigma: float = 0.2,
              k0: float = 10.0, gravity: float = 9.806,
              frequency: float | None = None) -> dict[str, float]:
    """Simulate one worm and return head distance, max spike force, max |u| and final gain."""
    alpha = math.radians(slope_deg)
    if frequency is None:
        frequency = math.sqrt(gravity * math.sin(alpha)
                              / (2 * math.pi * epsilon * rest_length * n * (n - a)))
    interval = 1.0 / (n * frequency)
    x = -rest_length * np.arange(n, dtype=float)
    v = np.zeros(n)
    k = k0
    t_enter = 0.0
    was_inside = True
    done = np.zeros(n)  # strokes completed by each point
    max_spike = 0.0
    max_u = 0.0

    def resting_set(q: int) -> np.ndarray:
        shift = -(q % n) if direction == "r" else q % n
        resting = np.zeros(n, dtype=bool)
        for i in range(a):
            resting[(start + i + shift) % n] = True
        return resting

    p = 0
    resting_now = resting_set(0)
    steps = int(math.ceil(duration / dt - 1e-9))
    for step in range(steps):
        t = step * dt
        while t >= (p + 1) * interval - 1e-12:
            done += ~resting_now
            p += 1
            resting_now = resting_set(p)
        tau = t - p * interval
        phase = min(max(tau / interval, 0.0), 1.0)
        stroke = epsilon * rest_length
        d_pos = stroke * done + (~resting_now) * stroke * (
            phase - math.sin(2 * math.pi * phase) / (2 * math.pi))
        d_vel = (~resting_now) * stroke * n * frequency * (1 - math.cos(2 * math.pi * phase))
        l_ref = rest_length + d_pos[:-1] - d_pos[1:]
        l_ref_dot = d_vel[:-1] - d_vel[1:]

        length = x[:-1] - x[1:]
        length_dot = v[:-1] - v[1:]
        e = length - l_ref
        e_dot = length_dot - l_ref_dot
        u = k * (e + kappa * e_dot)
        norm = float(np.linalg.norm(e))
        if norm >= lam + 1:
            k_dot = gamma * (norm - lam) ** 2
            was_inside = False
        elif norm >= lam:
            k_dot = gamma * (norm - lam) ** 0.5
            was_inside = False
        else:
            if not was_inside:
                t_enter = t
                was_inside = True
            k_dot = 0.0 if t - t_enter < t_d else -sigma * k
        k += dt * k_dot

        link = stiffness * (length - rest_length) + damping * length_dot + u
        force = np.full(n, -mass * gravity * math.sin(alpha))
        force[1:] += link
        force[:-1] -= link
        v_free = v + dt * force / mass
        v = np.maximum(v_free, 0.0)
        spike = mass * (v - v_free) / dt
        x = x + dt * v
        max_spike = max(max_spike, float(spike.max()))
        max_u = max(max_u, float(np.abs(u).max()))
    return {"head_distance": float(x[0]), "max_spike_force": max_spike,
            "max_abs_actuator_force": max_u, "gain_final": float(k)}
