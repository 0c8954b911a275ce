"""The closed loop on the controller side, shared by every backend and task.

:class:`ClosedLoop` holds the reference (gait schedule), the lambda-tracker, the gait
transition, the interval loads it feeds back, the actuator saturation and the slope changes,
for a batch of worms. A backend only integrates the mechanics: each step it asks
:meth:`ClosedLoop.control` for the actuator forces at time t, steps its physics on the slope
:attr:`ClosedLoop.slope_rad`, and reports the spike forces back through
:meth:`ClosedLoop.observe`. This module imports no MuJoCo.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numba import njit

from mjworm.core import gait as gaits
from mjworm.core.controller import LambdaTracker, gain_rate_into, tracking_force_into
from mjworm.core.gait import (
    Gait,
    SinusoidReference,
    WaveSchedule,
    close_interval_into,
    wave_reference_into,
)
from mjworm.core.params import FREQUENCY_MAX, Scenario
from mjworm.core.transition import GaitTransition, IntervalLoads
from mjworm.errors import ParameterError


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
STOP_END, STOP_INTERVAL, STOP_SLOPE, STOP_RECORD, STOP_FAULT = 0, 1, 2, 3, 4


def physics_step(state: tuple, actuator_force: np.ndarray, sin_slope: np.ndarray,
                 spike_force: np.ndarray) -> bool:
    """Advance a backend's physics one step inside :func:`closed_loop_run`; False on a fault.

    A compiled generic function: each backend registers its implementation for the
    ``NamedTuple`` type of its state with ``numba.extending.overload`` (see
    :class:`mjworm.engines.ode.OdeState`). It advances x and v in place and writes the spike forces.
    """
    raise NotImplementedError("physics_step runs compiled, inside closed_loop_run")


@njit(cache=True, nogil=True)
def closed_loop_run(physics_state: tuple, step: int, stop: int, dt: float,
                    record_every: int, x: np.ndarray, v: np.ndarray, spike_force: np.ndarray,
                    sin_slope: np.ndarray, interval_start: np.ndarray, frequency: np.ndarray,
                    displacement: np.ndarray, moving: np.ndarray, interval: np.ndarray,
                    periods: np.ndarray, moving_tables: np.ndarray, stroke: float,
                    rest_length: float, l_ref: np.ndarray, l_ref_rate: np.ndarray,
                    length: np.ndarray, error_norm: np.ndarray, actuator_force: np.ndarray,
                    gain: np.ndarray, entered: np.ndarray, inside: np.ndarray, lam: float,
                    kappa: float, gamma: float, sigma: float, t_d: float, rate: np.ndarray,
                    saturation: float, track_loads: bool, spike_peak: np.ndarray,
                    actuator_peak: np.ndarray, actuator_integral: np.ndarray,
                    interval_time: np.ndarray, mean_start: np.ndarray,
                    next_change_at: np.ndarray, max_spike: np.ndarray,
                    max_actuator: np.ndarray, gain_max: np.ndarray) -> tuple[int, int]:
    """Steps ``step .. stop-1`` of the closed loop, compiled; returns (next step, reason).

    Per step, as :meth:`ClosedLoop.control` + ``physics.step`` + :meth:`ClosedLoop.observe`:
    the wave references, the control law, the gain adaptation, ``physics_step(physics_state,
    u, sin_slope, spike_force)`` (compiled for the backend's state type), the interval loads
    and the run's maxima. Without transitions (``track_loads`` False) it also ends the
    intervals itself; with them it stops before a
    step whose time ends an interval of some worm (STOP_INTERVAL), after a step that carries
    some worm past its next slope change (STOP_SLOPE), after a step that is a record sample
    (STOP_RECORD), after a faulty step (STOP_FAULT), or at ``stop`` (STOP_END).
    """
    n = x.shape[1]
    batch = x.shape[0]
    while step < stop:
        t = step * dt
        for b in range(batch):
            while t >= interval_start[b] + 1.0 / (n * frequency[b]) - 1e-12:
                if track_loads:
                    return step, STOP_INTERVAL
                close_interval_into(b, interval_start, frequency, displacement, moving,
                                    interval, periods, moving_tables, stroke)
        wave_reference_into(t, interval_start, frequency, displacement, moving, stroke,
                            rest_length, l_ref, l_ref_rate)
        tracking_force_into(x, v, l_ref, l_ref_rate, gain, kappa, saturation, length,
                            error_norm, actuator_force)
        gain_rate_into(t, error_norm, gain, entered, inside, lam, gamma, sigma, t_d, rate)
        for b in range(batch):
            gain[b] += dt * rate[b]
        ok = physics_step(physics_state, actuator_force, sin_slope, spike_force)
        if track_loads:
            accumulate_loads_into(spike_force, actuator_force, dt, spike_peak, actuator_peak,
                                  actuator_integral, interval_time)
        update_maxima_into(spike_force, actuator_force, gain, max_spike, max_actuator,
                           gain_max)
        step += 1
        if not ok:
            return step, STOP_FAULT
        for b in range(batch):
            if x[b].mean() - mean_start[b] >= next_change_at[b]:
                return step, STOP_SLOPE
        if record_every > 0 and step % record_every == 0:
            return step, STOP_RECORD
    return step, STOP_END


def scenario_gait(scenario: Scenario) -> Gait:
    """The scenario's starting gait, checked against its N."""
    g = scenario.gait
    return Gait(n=scenario.worm.n, a=g.a, start=g.start, direction=g.direction)


def start_frequency(scenario: Scenario, gait: Gait) -> float:
    """Hz, the first frequency: gait.frequency, or f_max(a) on the starting slope for "max"."""
    frequency = scenario.gait.frequency
    if frequency == FREQUENCY_MAX:
        if scenario.gait.reference == "sinusoid":
            raise ParameterError("gait.frequency", frequency,
                                 'the sinusoidal reference needs a frequency in Hz, not "max"')
        return gaits.f_max(scenario.worm.n, gait.a, scenario.gait.epsilon,
                           scenario.worm.rest_length, math.radians(scenario.ramp.slope_deg),
                           scenario.ramp.gravity)
    return float(frequency)


class ClosedLoop:
    """Reference, adaptive controller, transition, loads and slope for ``batch`` worms.

    ``gaits`` and ``frequencies`` give each worm its own starting gait and frequency (the
    ranking runs all gaits at once); by default there is one worm with the scenario's gait.
    """

    def __init__(self, scenario: Scenario, gaits_: Sequence[Gait] | None = None,
                 frequencies: Sequence[float] | None = None) -> None:
        self.scenario = scenario
        worm = scenario.worm
        self.n = worm.n
        self.dt = scenario.integration.dt
        wave = scenario.gait.reference == "wave"
        if gaits_ is None:
            gaits_ = [scenario_gait(scenario)] if wave else [None]
        self.batch = len(gaits_)
        if frequencies is None:
            if wave:
                frequencies = [start_frequency(scenario, g) for g in gaits_]
            else:
                frequencies = [start_frequency(scenario, None)] * self.batch
        frequencies = [float(f) for f in frequencies]
        for f in frequencies:
            if not (math.isfinite(f) and f > 0):
                raise ParameterError("gait.frequency", f, "must be a finite number > 0 Hz")
        if wave:
            self.reference = WaveSchedule(gaits_, frequencies, epsilon=scenario.gait.epsilon,
                                          rest_length=worm.rest_length)
        else:
            self.reference = SinusoidReference(self.n, frequencies[0],
                                               epsilon=scenario.gait.epsilon,
                                               rest_length=worm.rest_length, batch=self.batch)
        self.tracker = LambdaTracker(scenario.controller, self.batch)
        tp = scenario.transition
        self.saturation = tp.actuator_saturation
        self.transitions: list[GaitTransition] | None = None
        if tp.enabled:
            if not wave:
                raise ParameterError("transition.enabled", True,
                                     'the transition needs gait.reference = "wave"')
            self.transitions = [
                GaitTransition(tp, start=g, epsilon=scenario.gait.epsilon,
                               rest_length=worm.rest_length, gravity=scenario.ramp.gravity)
                for g in gaits_
            ]
        self.load_measure = tp.load_measure
        links = worm.links
        self._spike_peak = np.zeros(self.batch)
        self._actuator_peak = np.zeros((self.batch, links))
        self._actuator_integral = np.zeros((self.batch, links))
        self._interval_time = np.zeros(self.batch)
        self.slope_deg = np.full(self.batch, float(scenario.ramp.slope_deg))
        self.slope_rad = np.radians(self.slope_deg)
        self._next_change = np.zeros(self.batch, dtype=int)
        self._change_at = np.array(
            [c.at_mean_distance for c in scenario.ramp.changes] + [math.inf])
        self.mean_start = np.mean(self.initial_positions(), axis=1)  # m, mean x at t = 0
        a0 = [g.a if g is not None else 0 for g in gaits_]
        self.gait_changes: list[list[dict]] = [
            [{"t": 0.0, "a": a0[b], "f": frequencies[b]}] for b in range(self.batch)
        ]
        self.slope_changes: list[list[dict]] = [[] for _ in range(self.batch)]
        self.link_length = np.full((self.batch, links), worm.rest_length)
        self.link_length_ref = self.link_length.copy()
        self.link_length_ref_rate = np.zeros((self.batch, links))
        self.error_norm = np.zeros(self.batch)
        self.actuator_force = np.zeros((self.batch, links))
        self.gain_rate_buffer = np.zeros(self.batch)

    def initial_positions(self) -> np.ndarray:
        """m, x_i(0) = -i l0 for every worm, (B, N)."""
        x = -np.arange(self.n) * self.scenario.worm.rest_length
        return np.tile(x, (self.batch, 1))

    @property
    def frequency(self) -> np.ndarray:
        """Hz, each worm's current frequency, (B,)."""
        return self.reference.frequency

    @property
    def gait_a(self) -> np.ndarray:
        """Each worm's current number of resting points a (0 for the sinusoid), (B,)."""
        if isinstance(self.reference, WaveSchedule):
            return self.reference.a
        return np.zeros(self.batch, dtype=int)

    @property
    def gain(self) -> np.ndarray:
        """N/m, each worm's adaptive gain k, (B,)."""
        return self.tracker.gain

    def control(self, t: float, x: np.ndarray, v: np.ndarray) -> np.ndarray:
        """N, actuator forces u (B, N-1) at time ``t`` for positions and velocities (B, N).

        Ends the intervals that are over (frequency control and shifting), computes the
        references and the controller's force, saturates it, and advances the gain by dt.
        """
        ended = self.reference.ended(t)
        if ended.any():
            for worm in np.flatnonzero(ended):
                self._end_intervals(int(worm), t)
        u = self.measure(t, x, v)
        self.tracker.update(t, self.error_norm, self.dt, out=self.gain_rate_buffer)
        return u

    def measure(self, t: float, x: np.ndarray, v: np.ndarray) -> np.ndarray:
        """N, the actuator forces at time ``t`` without advancing anything but the readings.

        Sets :attr:`link_length`, :attr:`link_length_ref`, :attr:`error_norm` and
        :attr:`actuator_force`.
        """
        self.reference.reference_into(t, self.link_length_ref, self.link_length_ref_rate)
        tracking_force_into(np.asarray(x, dtype=float), np.asarray(v, dtype=float),
                            self.link_length_ref, self.link_length_ref_rate, self.tracker.gain,
                            self.tracker.params.kappa, self.saturation, self.link_length,
                            self.error_norm, self.actuator_force)
        return self.actuator_force

    def run_compiled(self, physics_state: tuple, x: np.ndarray, v: np.ndarray,
                     spike_force: np.ndarray, step: int, stop: int, record_every: int,
                     stats) -> tuple[int, int]:
        """Run steps ``step .. stop-1`` in one compiled call (:func:`closed_loop_run`).

        ``physics_state`` comes from the backend (see :func:`physics_step`); ``x``, ``v`` and
        ``spike_force`` are its (B, N) arrays, and ``stats`` the runner's RunStats. Only the
        rest-move wave runs compiled (:attr:`compiled`).
        """
        schedule = self.reference
        p = self.tracker.params
        return closed_loop_run(
            physics_state, step, stop, self.dt, record_every, x, v, spike_force,
            np.sin(self.slope_rad), schedule.interval_start, schedule.frequency,
            schedule.displacement, schedule.moving, schedule.interval, schedule.periods,
            schedule.moving_tables, schedule.stroke, schedule.rest_length,
            self.link_length_ref, self.link_length_ref_rate, self.link_length,
            self.error_norm, self.actuator_force, self.tracker.gain, self.tracker.entered,
            self.tracker.inside, p.lam, p.kappa, p.gamma, p.sigma, p.t_d,
            self.gain_rate_buffer, self.saturation, self.transitions is not None,
            *self.load_buffers(), self.mean_start, self.change_thresholds(),
            stats.max_spike_force, stats.max_abs_actuator_force, stats.gain_max)

    @property
    def compiled(self) -> bool:
        """Whether :meth:`run_compiled` applies (the rest-move wave reference)."""
        return isinstance(self.reference, WaveSchedule)

    def load_buffers(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The running interval loads: spike peak (B,), |u| peak, u integral (B, L), time."""
        return (self._spike_peak, self._actuator_peak, self._actuator_integral,
                self._interval_time)

    def change_thresholds(self) -> np.ndarray:
        """m, the mean-distance advance at which each worm's next slope change falls (B,)."""
        return self._change_at[self._next_change]

    def _end_intervals(self, worm: int, t: float) -> None:
        schedule = self.reference
        while schedule.ended(t)[worm]:
            frequency = float(schedule.frequency[worm])
            period_end = int(schedule.interval[worm]) == self.n - 1
            if self.transitions is None:
                schedule.close_interval(worm)
                continue
            loads = self._pop_loads(worm)
            decision = self.transitions[worm].decide(
                frequency, loads, float(self.slope_rad[worm]), period_end)
            boundary = float(schedule.interval_end()[worm])
            schedule.close_interval(worm, decision.frequency, decision.gait)
            if decision.gait is not None:
                self.gait_changes[worm].append(
                    {"t": boundary, "a": decision.gait.a, "f": decision.frequency})

    def interval_loads(self, worm: int = 0) -> IntervalLoads:
        """The loads of worm ``worm``'s running interval so far, as eq. 10 will read them."""
        duration = self._interval_time[worm]
        if self.load_measure == "mean":
            mean = self._actuator_integral[worm] / duration if duration > 0 else 0.0
            actuator = float(np.max(mean))
        else:
            actuator = float(np.max(self._actuator_peak[worm]))
        return IntervalLoads(spike_force=float(self._spike_peak[worm]), actuator_force=actuator)

    def _pop_loads(self, worm: int) -> IntervalLoads:
        loads = self.interval_loads(worm)
        self._spike_peak[worm] = 0.0
        self._actuator_peak[worm] = 0.0
        self._actuator_integral[worm] = 0.0
        self._interval_time[worm] = 0.0
        return loads

    def observe(self, t: float, x: np.ndarray, spike_force: np.ndarray, u: np.ndarray) -> bool:
        """Take in one step's spike forces (B, N) and forces u; True if a slope changed.

        ``t`` is the time at the end of the step and ``x`` the positions there.
        """
        self.accumulate(spike_force, u)
        return self.update_slope(t, x)

    def accumulate(self, spike_force: np.ndarray, u: np.ndarray) -> None:
        """Add one step's spike forces (B, N) and actuator forces to the interval loads."""
        if self.transitions is not None:
            accumulate_loads_into(np.asarray(spike_force, dtype=float),
                                  np.asarray(u, dtype=float), self.dt, *self.load_buffers())

    def update_slope(self, t: float, x: np.ndarray) -> bool:
        """Apply the slope changes the worms' mean positions (B, N) have reached; True if any."""
        changes = self.scenario.ramp.changes
        if not changes:
            return False
        advance = x.mean(axis=1) - self.mean_start
        due = advance >= self._change_at[self._next_change]
        if not due.any():
            return False
        for worm in np.flatnonzero(due):
            index = self._next_change[worm]
            while index < len(changes) and advance[worm] >= changes[index].at_mean_distance:
                self.slope_deg[worm] = changes[index].slope_deg
                self.slope_changes[worm].append(
                    {"t": t, "slope_deg": changes[index].slope_deg,
                     "mean_distance": float(advance[worm])})
                index += 1
            self._next_change[worm] = index
        self.slope_rad = np.radians(self.slope_deg)
        return True
