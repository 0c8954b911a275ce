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


def plain_planar_snake(*, n: int, mass: float, stiffness: float, damping: float,
                       rest_length: float, bending_stiffness: float, mu: tuple[float, float, float],
                       frequency: float, torque_profile: np.ndarray, wave_length: float = 1.0,
                       ramp_up: float, duration: float, dt: float,
                       gravity: float = 9.80665) -> np.ndarray:
    """The planar chain driven by muscle torques on the directional friction, one numpy step
    at a time (the loop a user would write from docs/planar.md); its positions (N, 2) at the
    end. Flat ground, no controller, the static coefficients equal to the kinetic ones."""
    mu_forward, mu_backward, mu_lateral = mu
    x = np.stack([-rest_length * np.arange(n, dtype=float), np.zeros(n)], axis=1)
    v = np.zeros_like(x)
    s = np.arange(1, n - 1) / (n - 1)
    normal = mass * gravity
    k = dt / mass
    for step in range(int(round(duration / dt))):
        t = step * dt
        link = x[:-1] - x[1:]
        length = np.linalg.norm(link, axis=1)
        e = link / length[:, None]
        rate = v[:-1] - v[1:]
        tension = stiffness * (length - rest_length) + damping * np.sum(rate * e, axis=1)
        force = np.zeros_like(x)
        force[:-1] -= tension[:, None] * e
        force[1:] += tension[:, None] * e
        theta = np.arctan2(e[1:, 0] * e[:-1, 1] - e[1:, 1] * e[:-1, 0],
                           e[1:, 0] * e[:-1, 0] + e[1:, 1] * e[:-1, 1])
        torque = -min(1.0, t / ramp_up) * torque_profile * np.sin(
            2 * math.pi * frequency * t - 2 * math.pi * s / wave_length)
        moment = bending_stiffness * theta + torque
        perp = np.stack([-e[:, 1], e[:, 0]], axis=1) / length[:, None]
        for sign, rows in ((1.0, slice(0, n - 2)), (-1.0, slice(1, n - 1))):
            push = sign * moment[:, None] * perp[rows]
            force[rows.start:rows.stop] -= push
            force[rows.start + 1:rows.stop + 1] += push
        tangent = np.concatenate([e[:1], e[:-1] + e[1:], e[-1:]])
        tangent /= np.linalg.norm(tangent, axis=1)[:, None]
        free = v + k * force
        free_t = np.sum(free * tangent, axis=1)
        free_n = free[:, 1] * tangent[:, 0] - free[:, 0] * tangent[:, 1]
        mu_t = np.where(free_t >= 0, mu_forward, mu_backward)
        a, c = k * normal * mu_t, k * normal * mu_lateral
        hold = (free_t / a) ** 2 + (free_n / c) ** 2 <= 1.0  # the static ellipse
        low, high = np.zeros(n), np.hypot(free_t, free_n)
        for _ in range(60):  # bisection on the slip speed
            rho = 0.5 * (low + high)
            above = (free_t / (rho + a)) ** 2 + (free_n / (rho + c)) ** 2 > 1.0
            low, high = np.where(above, rho, low), np.where(above, high, rho)
        rho = np.where(hold, 0.0, 0.5 * (low + high))
        u, w = rho * free_t / (rho + a), rho * free_n / (rho + c)
        u, w = np.where(hold, 0.0, u), np.where(hold, 0.0, w)
        v = u[:, None] * tangent + w[:, None] * np.stack([-tangent[:, 1], tangent[:, 0]], axis=1)
        x = x + dt * v
    return x
