"""The analytic backend: eq. 4 integrated with numpy and numba, for a batch of worms at once.

``m x_i'' = S_i - S_{i+1} + F_Z,i - m g sin(alpha)`` with the link force
``S_j = c (l_j - l0) + d l_j' + u_j`` and ``S_0 = S_N = 0``. The step is semi-implicit
(symplectic) Euler, the same scheme as MuJoCo's Euler integrator: the forces are evaluated at
the start of the step, the velocity is updated, then the position with the new velocity. The
ideal spikes (eq. 2) are solved exactly per mass (Moreau time stepping): with the free
velocity ``v_free = v + dt F / m``, ``v+ = max(v_free, 0)`` and ``F_Z = m (v+ - v_free) / dt``,
which at ``v = 0`` is exactly eq. 3.

:meth:`OdePhysics.advance` runs many steps of the whole closed loop in one compiled call,
built from the same kernels as the step-by-step path (the control law, the gait references,
the gain adaptation and the load bookkeeping), and returns to Python at every event: an
interval boundary, a slope change, a record sample.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from mjworm.controller import gain_rate_into, tracking_force_into
from mjworm.gait import wave_reference_into
from mjworm.params import WormParams


@njit(cache=True)
def spike_step(velocity: np.ndarray, force: np.ndarray, mass: float,
               dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact per-mass complementarity over one step: (new velocity, spike force F_Z >= 0)."""
    free = velocity + (dt / mass) * force
    new = np.maximum(free, 0.0)
    return new, (mass / dt) * (new - free)


@njit(cache=True)
def applied_forces_into(x: np.ndarray, v: np.ndarray, actuator_force: np.ndarray,
                        sin_slope: np.ndarray, mass: float, stiffness: float, damping: float,
                        rest_length: float, gravity: float, force: np.ndarray) -> None:
    """N, all forces on each mass but the spike force (B, N), in place (eq. 4)."""
    n = x.shape[1]
    for b in range(x.shape[0]):
        weight = -mass * gravity * sin_slope[b]
        for i in range(n):
            force[b, i] = weight
        for j in range(n - 1):
            tension = (stiffness * (x[b, j] - x[b, j + 1] - rest_length)
                       + damping * (v[b, j] - v[b, j + 1]) + actuator_force[b, j])
            force[b, j + 1] += tension
            force[b, j] -= tension


@njit(cache=True)
def ode_step_into(x: np.ndarray, v: np.ndarray, actuator_force: np.ndarray,
                  sin_slope: np.ndarray, mass: float, stiffness: float, damping: float,
                  rest_length: float, gravity: float, dt: float, force: np.ndarray,
                  spike_force: np.ndarray) -> None:
    """One symplectic Euler step with exact spikes; updates x, v and spike_force in place."""
    applied_forces_into(x, v, actuator_force, sin_slope, mass, stiffness, damping,
                        rest_length, gravity, force)
    new, spike = spike_step(v, force, mass, dt)
    v[:] = new
    spike_force[:] = spike
    x += dt * v


@njit(cache=True)
def accumulate_loads_into(spike_force: np.ndarray, actuator_force: np.ndarray, dt: float,
                          spike_peak: np.ndarray, actuator_peak: np.ndarray,
                          actuator_integral: np.ndarray, interval_time: np.ndarray) -> None:
    """Add one step to each worm's interval loads (eq. 11), in place."""
    for b in range(spike_force.shape[0]):
        for i in range(spike_force.shape[1]):
            spike_peak[b] = max(spike_peak[b], spike_force[b, i])
        for j in range(actuator_force.shape[1]):
            actuator_peak[b, j] = max(actuator_peak[b, j], abs(actuator_force[b, j]))
            actuator_integral[b, j] += actuator_force[b, j] * dt
        interval_time[b] += dt


@njit(cache=True)
def update_maxima_into(spike_force: np.ndarray, actuator_force: np.ndarray, gain: np.ndarray,
                       max_spike: np.ndarray, max_actuator: np.ndarray,
                       gain_max: np.ndarray) -> None:
    """The run's maxima over every step: spike force, |u| and k per worm, in place."""
    for b in range(spike_force.shape[0]):
        for i in range(spike_force.shape[1]):
            max_spike[b] = max(max_spike[b], spike_force[b, i])
        for j in range(actuator_force.shape[1]):
            max_actuator[b] = max(max_actuator[b], abs(actuator_force[b, j]))
        gain_max[b] = max(gain_max[b], gain[b])


#: Why :func:`closed_loop_run` returned.
STOP_END, STOP_INTERVAL, STOP_SLOPE, STOP_RECORD = 0, 1, 2, 3


@njit(cache=True)
def closed_loop_run(step: int, stop: int, dt: float, record_every: int,
                    x: np.ndarray, v: np.ndarray, spike_force: np.ndarray, force: np.ndarray,
                    mass: float, stiffness: float, damping: float, rest_length: float,
                    gravity: float, sin_slope: np.ndarray,
                    interval_start: np.ndarray, frequency: np.ndarray,
                    displacement: np.ndarray, moving: np.ndarray, stroke: float,
                    l_ref: np.ndarray, l_ref_rate: np.ndarray, length: np.ndarray,
                    error_norm: np.ndarray, actuator_force: np.ndarray,
                    gain: np.ndarray, entered: np.ndarray, inside: np.ndarray,
                    lam: float, kappa: float, gamma: float, sigma: float, t_d: float,
                    rate: np.ndarray, saturation: float, track_loads: bool,
                    spike_peak: np.ndarray, actuator_peak: np.ndarray,
                    actuator_integral: np.ndarray, interval_time: np.ndarray,
                    mean_start: np.ndarray, next_change_at: np.ndarray,
                    max_spike: np.ndarray, max_actuator: np.ndarray,
                    gain_max: np.ndarray) -> tuple[int, int]:
    """Steps ``step .. stop-1`` of the closed loop; returns (next step, why it stopped).

    It stops before a step whose time ends an interval of some worm (STOP_INTERVAL), after a
    step that carries some worm past its next slope change (STOP_SLOPE), after a step that
    is a record sample (STOP_RECORD), or at ``stop`` (STOP_END).
    """
    n = x.shape[1]
    batch = x.shape[0]
    while step < stop:
        t = step * dt
        for b in range(batch):
            if t >= interval_start[b] + 1.0 / (n * frequency[b]) - 1e-12:
                return step, STOP_INTERVAL
        wave_reference_into(t, interval_start, frequency, displacement, moving, stroke,
                            rest_length, l_ref, l_ref_rate)
        tracking_force_into(x, v, l_ref, l_ref_rate, gain, kappa, saturation, length,
                            error_norm, actuator_force)
        gain_rate_into(t, error_norm, gain, entered, inside, lam, gamma, sigma, t_d, rate)
        for b in range(batch):
            gain[b] += dt * rate[b]
        ode_step_into(x, v, actuator_force, sin_slope, mass, stiffness, damping, rest_length,
                      gravity, dt, force, spike_force)
        if track_loads:
            accumulate_loads_into(spike_force, actuator_force, dt, spike_peak, actuator_peak,
                                  actuator_integral, interval_time)
        update_maxima_into(spike_force, actuator_force, gain, max_spike, max_actuator,
                           gain_max)
        step += 1
        for b in range(batch):
            if x[b].mean() - mean_start[b] >= next_change_at[b]:
                return step, STOP_SLOPE
        if record_every > 0 and step % record_every == 0:
            return step, STOP_RECORD
    return step, STOP_END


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
        self._force = np.zeros_like(self.x)

    def step(self, actuator_force: np.ndarray, slope_rad: np.ndarray) -> np.ndarray:
        """Advance one step under forces u (B, N-1) on slopes (B,); returns F_Z (B, N)."""
        w = self.worm
        ode_step_into(self.x, self.v, np.asarray(actuator_force, dtype=float),
                      np.sin(np.asarray(slope_rad, dtype=float)), w.mass, w.stiffness,
                      w.damping, w.rest_length, self.gravity, self.dt, self._force,
                      self.spike_force)
        return self.spike_force

    def advance(self, loop, step: int, stop: int, record_every: int, stats) -> tuple[int, int]:
        """Run the closed loop ``loop`` in one compiled call from ``step`` towards ``stop``.

        Only for the rest-move wave; returns (next step, stop reason) as
        :func:`closed_loop_run`. ``stats`` is the runner's :class:`~mjworm.runner.RunStats`.
        """
        w = self.worm
        schedule = loop.reference
        tracker = loop.tracker
        p = tracker.params
        changes = loop.change_thresholds()
        return closed_loop_run(
            step, stop, self.dt, record_every, self.x, self.v, self.spike_force, self._force,
            w.mass, w.stiffness, w.damping, w.rest_length, self.gravity,
            np.sin(loop.slope_rad), schedule.interval_start, schedule.frequency,
            schedule.displacement, schedule.moving, schedule.stroke,
            loop.link_length_ref, loop.link_length_ref_rate, loop.link_length,
            loop.error_norm, loop.actuator_force, tracker.gain, tracker.entered,
            tracker.inside, p.lam, p.kappa, p.gamma, p.sigma, p.t_d, loop.gain_rate_buffer,
            loop.saturation, loop.transitions is not None, *loop.load_buffers(),
            loop.mean_start, changes, stats.max_spike_force, stats.max_abs_actuator_force,
            stats.gain_max)
