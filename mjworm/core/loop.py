"""The closed loop: the one step pipeline (control, physics, observe) of every engine and task.

One step is, for a batch of worms: end the reference intervals that are over (frequency
control and gear shifting, in Python: :meth:`ClosedLoop.end_intervals`), the wave references
and the adaptive controller (:func:`control_into`), one physics step of the engine
(:func:`physics_step`, compiled for the engine's state type), then the interval loads and the
run's maxima. :func:`closed_loop_run` runs that compiled over a stretch of steps and returns to
Python at each event (:class:`StopReason`); :meth:`ClosedLoop.advance` handles the events a
loop owns (interval ends, slope changes) and returns the others. The runner, the dm-control
environment and the policies all step through here; a single step is a stretch of one.

The compiled loop's state is grouped into typed bundles: :class:`Schedule` (the reference),
:class:`Tracker` (the lambda-tracker), :class:`Signals` (the readings and forces of the last
step), :class:`Loads` (the running interval's loads, eq. 11), :class:`Maxima` (the largest
loads seen), :class:`Terrain` (slope and where it changes next) and :class:`Settings`. This
module imports no MuJoCo.
"""

from __future__ import annotations

import copy
import dataclasses
import inspect
import math
import operator
from collections.abc import Callable, Sequence
from enum import IntEnum
from typing import Any, NamedTuple, Protocol

import numpy as np
from numba import literal_unroll
from numba.core import types as numba_types
from numba.extending import overload

from mjworm.core import gait as gaits
from mjworm.core import params
from mjworm.core.controller import LambdaTracker, gain_rate_into, tracking_force_into
from mjworm.core.gait import (
    Gait,
    SinusoidReference,
    WaveSchedule,
    close_interval_into,
    interval_ended,
    sinusoid_reference_into,
    wave_reference_into,
)
from mjworm.core.kernel import KERNEL_OPTIONS, copy_into, kernel
from mjworm.core.params import FREQUENCY_MAX, Scenario
from mjworm.core.transition import GaitTransition, IntervalLoads
from mjworm.errors import ParameterError, SimulationDiverged


class StopReason(IntEnum):
    """Why :func:`closed_loop_run` (or :meth:`ClosedLoop.advance`) returned."""

    END = 0  # the stretch is done
    INTERVAL = 1  # before a step whose time ends an interval of some worm (with transitions)
    SLOPE = 2  # after a step that carried some worm past its next slope change
    RECORD = 3  # after a step that is a record sample
    FAULT = 4  # after a step the engine reported as faulty


_END, _INTERVAL, _SLOPE, _RECORD, _FAULT = (int(r) for r in StopReason)
_STOP_REASONS = tuple(StopReason)  # by value

#: Fields of the bundles that all worms share (not one row per worm): kept by reset_worm.
_SHARED_FIELDS = frozenset({"phase", "arc", "torque_profile", "turn"})
#: The loop's bundles that hold a row per worm (reset_worm resets the row).
_ROW_BUNDLES = ("schedule", "tracker", "signals", "loads", "terrain", "slip", "bending")


class Schedule(NamedTuple):
    """The reference of every worm: the rest-move wave's state, or the sinusoid of eq. 6."""

    interval_start: np.ndarray  # s, start of each worm's running interval (B,)
    frequency: np.ndarray  # Hz, (B,)
    displacement: np.ndarray  # m, kinematic displacement at the interval's start (B, N)
    moving: np.ndarray  # 1.0 where a point moves in the running interval (B, N)
    interval: np.ndarray  # index p of the running interval in its period (B,) int
    periods: np.ndarray  # periods completed (B,) int
    moving_tables: np.ndarray  # 1.0 where a point moves, per interval (B, N, N)
    stroke: float  # m, epsilon l0: a moving point's advance per interval (sinusoid amplitude)
    rest_length: float  # m, l0
    sinusoid: bool  # the sinusoidal reference (no intervals) instead of the wave
    phase: np.ndarray  # rad, the sinusoid's phase of each link (N-1,)


class Gears(NamedTuple):
    """Requested gears: each worm's outside choice of gait a and frequency (a learning agent's),
    which its interval ends apply inside the compiled loop (:meth:`ClosedLoop.follow_requests`).

    At every interval end the frequency becomes the requested one clipped to
    ``[frequency_floor, f_max(a)]`` (:func:`requested_frequency`); a requested new gait waits
    for a period end, where the loop returns to Python to shift (the transitions' ``decide``).
    """

    requests: np.ndarray  # each worm's requested a (an allowed one) and f in Hz (B, 2)
    current_a: np.ndarray  # each worm's running gait a (B,) int (WaveSchedule.current_a)
    slope_rad: np.ndarray  # rad, each worm's slope (B,) (ClosedLoop.slope_rad)
    frequency_floor: float  # Hz
    epsilon: float  # the stroke's share of l0
    rest_length: float  # m, l0
    gravity: float  # m/s^2


@kernel(inline="always")
def requested_frequency(requested: float, floor: float, f_max: float) -> float:
    """Hz, a requested frequency clipped to ``[floor, f_max]`` (f_max of the running gait, inf
    off an uphill slope): what a gearbox that follows requests applies at an interval end."""
    return min(max(requested, floor), f_max)


@kernel(inline="always")
def clear_loads_into(worm: int, loads: Loads) -> None:
    """Start worm ``worm``'s interval loads over (an interval's end), in place."""
    loads.spike_peak[worm] = 0.0
    loads.interval_time[worm] = 0.0
    for j in range(loads.actuator_peak.shape[1]):
        loads.actuator_peak[worm, j] = 0.0
        loads.actuator_integral[worm, j] = 0.0


@kernel(inline="always")
def follow_request_into(worm: int, schedule: Schedule, loads: Loads, gears: Gears) -> bool:
    """End worm ``worm``'s interval at the requested frequency, its loads cleared; False
    (nothing changed) where Python must decide: a requested new gait at a period end, or a
    frequency that is not > 0."""
    n = schedule.displacement.shape[1]
    a = gears.current_a[worm]
    if schedule.interval[worm] == n - 1 and int(gears.requests[worm, 0]) != a:
        return False
    f_max = gaits.f_max_or_inf(n, a, gears.epsilon, gears.rest_length, gears.slope_rad[worm],
                               gears.gravity)
    frequency = requested_frequency(gears.requests[worm, 1], gears.frequency_floor, f_max)
    if not frequency > 0:
        return False
    clear_loads_into(worm, loads)
    close_interval_into(worm, schedule.interval_start, schedule.frequency,
                        schedule.displacement, schedule.moving, schedule.interval,
                        schedule.periods, schedule.moving_tables, schedule.stroke)
    schedule.frequency[worm] = frequency
    return True


class Tracker(NamedTuple):
    """The adaptive lambda-tracker of eq. 5 and the actuators' saturation."""

    gain: np.ndarray  # N/m, k of each worm (B,)
    entered: np.ndarray  # s, t_E: when ||e|| last entered the tube (B,)
    inside: np.ndarray  # ||e|| < lambda at the last update (B,) bool
    rate: np.ndarray  # N/(m s), k' of the last update (B,)
    lam: float  # m, lambda
    kappa: float  # s
    gamma: float  # -
    sigma: float  # 1/s
    t_d: float  # s
    saturation: float  # N, |u| is clipped to this (inf: no saturation)


class Signals(NamedTuple):
    """The readings of the last control update and the actuator forces applied."""

    length: np.ndarray  # m, link lengths l (B, N-1)
    length_ref: np.ndarray  # m, l_ref (B, N-1)
    length_ref_rate: np.ndarray  # m/s, l_ref' (B, N-1)
    error_norm: np.ndarray  # m, ||e|| (B,)
    actuator_force: np.ndarray  # N, u (B, N-1): the controller's, or held by the caller
    link_damping: np.ndarray  # N s/m, du_j/dl_j' (B, N-1): k kappa, 0 saturated or held


class Loads(NamedTuple):
    """The running interval's loads that eq. 10-11 feed back."""

    spike_peak: np.ndarray  # N, largest F_Z on any point (B,)
    actuator_peak: np.ndarray  # N, largest |u_j| (B, N-1)
    actuator_integral: np.ndarray  # N s, integral of u_j (B, N-1)
    interval_time: np.ndarray  # s, time integrated (B,)


class Maxima(NamedTuple):
    """The largest loads over the steps taken (reset them to start a new window)."""

    spike_force: np.ndarray  # N, per point (B, N)
    actuator_force: np.ndarray  # N, largest |u_j| per link (B, N-1)
    gain: np.ndarray  # N/m, largest k after a step (B,)
    bending_torque: np.ndarray  # N m, largest |tau_i| per joint (B, N-2); (B, 0): no bending


class Terrain(NamedTuple):
    """The slope each worm is on and the mean advance at which it changes next."""

    sin_slope: np.ndarray  # sin(alpha) of each worm (B,)
    cos_slope: np.ndarray  # cos(alpha) of each worm (B,): the ground's normal force m g cos
    mean_start: np.ndarray  # m, mean position at t = 0 (B,)
    next_change_at: np.ndarray  # m, mean advance of the next slope change (B,), inf: none


class Slip(NamedTuple):
    """How far each mass has slid back: the drop below the running maximum of its position."""

    peak_position: np.ndarray  # m, max over the steps so far of x_i (B, N)
    backward_slip: np.ndarray  # m, max over the steps so far of peak_position - x_i (B, N)


class Samples(NamedTuple):
    """The record samples and divergence checks :func:`closed_loop_run` makes itself.

    After every step that is a multiple of ``Settings.record_every`` it checks that x, v, u, k
    and the ground forces are finite and that k is at most ``gain_limit`` (the run's
    divergence guard, ``mjworm.sim.run.DivergenceGuard``), and with ``record`` it first takes
    the readings there (:func:`readings_into`, keeping u where
    :attr:`ClosedLoop.keeps_actuator_force`) and writes row ``count[0]`` of the
    column arrays (of :data:`SAMPLE_FIELDS`, one row per sample,
    ``(C, B, ...)``). It returns to Python (:attr:`StopReason.RECORD`) only when the columns
    are full or a check fails; ``checked_*`` hold the last instant the check found finite.
    Without ``check`` it returns at every such step, for the caller to do both.
    """

    t: np.ndarray  # s, (C,)
    x: np.ndarray  # m, (C, B, N)
    v: np.ndarray  # m/s, (C, B, N)
    link_length: np.ndarray  # m, (C, B, N-1)
    link_length_ref: np.ndarray  # m, (C, B, N-1)
    error_norm: np.ndarray  # m, (C, B)
    gain: np.ndarray  # N/m, (C, B)
    actuator_force: np.ndarray  # N, (C, B, N-1)
    spike_force: np.ndarray  # N, (C, B, N)
    gait_a: np.ndarray  # -, (C, B) int
    frequency: np.ndarray  # Hz, (C, B)
    slope_deg: np.ndarray  # deg, (C, B)
    count: np.ndarray  # rows written, (1,) int
    gait_a_now: np.ndarray  # -, each worm's current a (B,) int: ClosedLoop.current_gait_a
    slope_deg_now: np.ndarray  # deg, each worm's current slope (B,): the loop's own array
    held_force: np.ndarray  # N, (B, N-1) work buffer
    keep_force: bool  # the readings keep u as the step applied it (implicit, or held)
    record: bool  # write the rows (else only check)
    check: bool  # check, and record (else return at every record step)
    gain_limit: float  # N/m, the largest k the scheme's step can take
    checked_t: np.ndarray  # s, (1,)
    checked_steps: np.ndarray  # (1,) int, -1 before the first check
    checked_x: np.ndarray  # m, (B, N)
    checked_gain: np.ndarray  # N/m, (B,)
    checked_maxima: Maxima  # the run's maxima up to that instant


@kernel(inline="always")
def max_of(values: np.ndarray, divisor: float) -> float:
    """The largest of a 1-D array's values each divided by ``divisor`` (1.0: the values as
    they are, to the bit), NaN if any is NaN, as numpy's max."""
    result = values[0] / divisor
    for i in range(1, values.shape[0]):
        value = values[i] / divisor
        if not (result >= value or result != result):
            result = value
    return result


@kernel
def all_finite(values: np.ndarray) -> bool:
    """Whether every value of an array is finite."""
    for value in values.flat:
        if not math.isfinite(value):
            return False
    return True


@kernel  # not inlined: numba unrolls the loop over the pairs in a function of its own
def record_row_into(t: float, columns: tuple, samples: tuple) -> None:
    """Write time ``t`` and each (reading, column) pair of ``columns`` as the next row of the
    body's ``samples`` (their columns (C, ...) and their ``count``)."""
    row = samples.count[0]
    samples.t[row] = t
    for pair in literal_unroll(columns):
        copy_into(pair[0], pair[1][row])
    samples.count[0] = row + 1


@kernel
def sample_into(t: float, steps: int, x: np.ndarray, v: np.ndarray, spike_force: np.ndarray,
                schedule: Schedule, tracker: Tracker, signals: Signals, maxima: Maxima,
                samples: Samples) -> bool:
    """Record (with ``samples.record``) and check the state after ``steps`` steps, at ``t``.

    True when the caller must take over: the columns are full or the check failed.
    """
    if samples.record:
        if samples.keep_force:
            copy_into(signals.actuator_force, samples.held_force)
        readings_into(t, x, v, schedule, tracker, signals)
        if samples.keep_force:
            copy_into(samples.held_force, signals.actuator_force)
        record_row_into(t, ((x, samples.x), (v, samples.v),
                            (signals.length, samples.link_length),
                            (signals.length_ref, samples.link_length_ref),
                            (signals.error_norm, samples.error_norm), (tracker.gain, samples.gain),
                            (signals.actuator_force, samples.actuator_force),
                            (spike_force, samples.spike_force),
                            (samples.gait_a_now, samples.gait_a),
                            (schedule.frequency, samples.frequency),
                            (samples.slope_deg_now, samples.slope_deg)), samples)
    if not (all_finite(x) and all_finite(v) and all_finite(signals.actuator_force)
            and all_finite(tracker.gain) and all_finite(spike_force)):
        return True
    return checked_into(t, steps, x, tracker.gain, maxima, samples)


@kernel(inline="always")
def checked_into(t: float, steps: int, x: np.ndarray, gain: np.ndarray, maxima: Maxima,
                 samples: tuple) -> bool:
    """After a sample whose state is finite: True if a gain is past ``samples.gain_limit``,
    else the instant noted as the last checked one (``samples.checked_*``) and True only if
    the columns are full. Every body's samples have these fields."""
    for b in range(gain.shape[0]):
        if gain[b] > samples.gain_limit:
            return True
    samples.checked_t[0] = t
    samples.checked_steps[0] = steps
    copy_into(x, samples.checked_x)
    copy_into(gain, samples.checked_gain)
    copy_into(maxima.spike_force, samples.checked_maxima.spike_force)
    copy_into(maxima.actuator_force, samples.checked_maxima.actuator_force)
    copy_into(maxima.gain, samples.checked_maxima.gain)
    copy_into(maxima.bending_torque, samples.checked_maxima.bending_torque)
    return samples.record and samples.count[0] == samples.t.shape[0]


#: The columns of :class:`Samples`: the fields of a run's trajectory, in order.
SAMPLE_FIELDS = ("t", "x", "v", "link_length", "link_length_ref", "error_norm", "gain",
                 "actuator_force", "spike_force", "gait_a", "frequency", "slope_deg")


def sample_shapes(batch: int, n: int) -> dict[str, tuple[tuple[int, ...], type]]:
    """Each of :data:`SAMPLE_FIELDS`' shape per sample and dtype, for B worms of N points."""
    links = n - 1
    shapes = {"t": (), "x": (batch, n), "v": (batch, n), "link_length": (batch, links),
              "link_length_ref": (batch, links), "error_norm": (batch,), "gain": (batch,),
              "actuator_force": (batch, links), "spike_force": (batch, n),
              "gait_a": (batch,), "frequency": (batch,), "slope_deg": (batch,)}
    return {name: (shape, np.int64 if name == "gait_a" else np.float64)
            for name, shape in shapes.items()}


def new_samples(batch: int, n: int, columns: dict[str, np.ndarray], count: np.ndarray,
                gait_a_now: np.ndarray, slope_deg_now: np.ndarray, *, keep_force: bool,
                gain_limit: float, record: bool, check: bool = True) -> Samples:
    """A :class:`Samples` over ``columns`` (the recorder's buffers; empty ones if missing)."""
    arrays = {name: columns.get(name, np.zeros((0, *shape), dtype))
              for name, (shape, dtype) in sample_shapes(batch, n).items()}
    return Samples(**arrays, count=count, gait_a_now=gait_a_now, slope_deg_now=slope_deg_now,
                   held_force=np.zeros((batch, n - 1)), keep_force=bool(keep_force),
                   record=bool(record), check=bool(check), gain_limit=float(gain_limit),
                   checked_t=np.zeros(1), checked_steps=np.full(1, -1, dtype=np.int64),
                   checked_x=np.zeros((batch, n)), checked_gain=np.zeros(batch),
                   checked_maxima=Maxima(spike_force=np.zeros((batch, n)),
                                         actuator_force=np.zeros((batch, n - 1)),
                                         gain=np.zeros(batch),
                                         bending_torque=np.zeros((batch, 0))))


class Settings(NamedTuple):
    """How :func:`closed_loop_run` steps."""

    dt: float  # s
    record_every: int  # stop after every step that is a multiple of this (0: never)
    track_loads: bool  # accumulate the interval loads and stop before interval ends
    controlled: bool  # the controller sets u; else u is held as the caller set it
    follow_requests: bool  # interval ends apply the requested gears (:class:`Gears`) here
    ends_intervals: bool  # the rest-move wave's intervals end in the loop (its reference)


def physics_step(state: tuple, actuator_force: np.ndarray, link_damping: np.ndarray,
                 sin_slope: np.ndarray, cos_slope: np.ndarray, spike_force: np.ndarray) -> bool:
    """Advance an engine's physics one step, compiled; False on a fault.

    ``link_damping`` is the controller's velocity gain per link (``du/dl'``), which the
    implicit scheme takes at the end of the step; that scheme then writes the actuator forces
    it applied (at the end-of-step velocities) back into ``actuator_force``.

    A generic function: each engine registers its implementation for the ``NamedTuple`` type
    of its state with ``numba.extending.overload`` (see :class:`mjworm.engines.ode.OdeState`).
    It advances x and v in place and writes the ground forces (the spike forces, or the
    friction of :mod:`mjworm.core.ground`; positive pushes forward).
    """
    raise NotImplementedError("physics_step runs compiled, inside closed_loop_run")


@kernel
def physics_step_once(state: tuple, actuator_force: np.ndarray, link_damping: np.ndarray,
                      sin_slope: np.ndarray, cos_slope: np.ndarray,
                      spike_force: np.ndarray) -> bool:
    """:func:`physics_step` called from Python: one engine step outside the closed loop."""
    return physics_step(state, actuator_force, link_damping, sin_slope, cos_slope, spike_force)


@kernel  # not inlined: each level below calls it twice (mean_of compiled in 6.6 s CPU, now 2.8)
def _block_sum(values: np.ndarray, start: int, count: int) -> float:
    """numpy's pairwise summation of a block of at most 128 values, operation for operation."""
    if count < 8:
        total = 0.0
        for i in range(start, start + count):
            total += values[i]
        return total
    r0, r1, r2, r3 = values[start], values[start + 1], values[start + 2], values[start + 3]
    r4, r5, r6, r7 = values[start + 4], values[start + 5], values[start + 6], values[start + 7]
    i = 8
    while i < count - count % 8:
        k = start + i
        r0 += values[k]
        r1 += values[k + 1]
        r2 += values[k + 2]
        r3 += values[k + 3]
        r4 += values[k + 4]
        r5 += values[k + 5]
        r6 += values[k + 6]
        r7 += values[k + 7]
        i += 8
    total = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < count:
        total += values[start + i]
        i += 1
    return total


@kernel(inline="always")
def _half(count: int) -> int:
    half = count // 2
    return half - half % 8


# numpy halves a sum of more than 128 values recursively; numba's cache does not keep
# recursive functions, so the levels are spelled out: exact up to 1900 values (checked),
# beyond the 1000 points a worm may have (params.MAX_POINTS).
@kernel
def _sum_256(values: np.ndarray, start: int, count: int) -> float:
    if count <= 128:
        return _block_sum(values, start, count)
    h = _half(count)
    return _block_sum(values, start, h) + _block_sum(values, start + h, count - h)


@kernel
def _sum_512(values: np.ndarray, start: int, count: int) -> float:
    if count <= 128:
        return _block_sum(values, start, count)
    h = _half(count)
    return _sum_256(values, start, h) + _sum_256(values, start + h, count - h)


@kernel
def _sum_1024(values: np.ndarray, start: int, count: int) -> float:
    if count <= 128:
        return _block_sum(values, start, count)
    h = _half(count)
    return _sum_512(values, start, h) + _sum_512(values, start + h, count - h)


@kernel
def _pairwise_sum(values: np.ndarray, start: int, count: int) -> float:
    """numpy's pairwise summation of ``values[start:start+count]`` (exact for count <= 1900)."""
    if count <= 128:
        return _block_sum(values, start, count)
    h = _half(count)
    return _sum_1024(values, start, h) + _sum_1024(values, start + h, count - h)


@kernel
def mean_of(values: np.ndarray) -> float:
    """The mean of a 1-D array, bitwise as ``numpy.mean`` (pairwise summation)."""
    return _pairwise_sum(values, 0, values.shape[0]) / values.shape[0]


@kernel
def mean_advance_into(x: np.ndarray, mean_start: np.ndarray, advance: np.ndarray) -> None:
    """m, each worm's mean-position advance since t = 0 (B,), in place: the slope trigger."""
    for b in range(x.shape[0]):
        advance[b] = mean_of(x[b]) - mean_start[b]


@kernel(inline="always")
def accumulate_loads_into(spike_force: np.ndarray, actuator_force: np.ndarray, dt: float,
                          loads: Loads) -> None:
    """Add one step to each worm's interval loads (eq. 11), in place."""
    for b in range(spike_force.shape[0]):
        for i in range(spike_force.shape[1]):
            loads.spike_peak[b] = max(loads.spike_peak[b], spike_force[b, i])
        for j in range(actuator_force.shape[1]):
            loads.actuator_peak[b, j] = max(loads.actuator_peak[b, j],
                                            abs(actuator_force[b, j]))
            loads.actuator_integral[b, j] += actuator_force[b, j] * dt
        loads.interval_time[b] += dt


@kernel(inline="always")
def update_maxima_into(spike_force: np.ndarray, actuator_force: np.ndarray, gain: np.ndarray,
                       maxima: Maxima) -> None:
    """The largest spike force per point, |u| per link and k per worm, in place."""
    for b in range(spike_force.shape[0]):
        for i in range(spike_force.shape[1]):
            maxima.spike_force[b, i] = max(maxima.spike_force[b, i], spike_force[b, i])
        for j in range(actuator_force.shape[1]):
            maxima.actuator_force[b, j] = max(maxima.actuator_force[b, j],
                                              abs(actuator_force[b, j]))
        maxima.gain[b] = max(maxima.gain[b], gain[b])


@kernel(inline="always")
def update_slip_into(x: np.ndarray, slip: Slip) -> None:
    """The running maximum of each position and the largest drop below it, in place."""
    for b in range(x.shape[0]):
        for i in range(x.shape[1]):
            peak = max(slip.peak_position[b, i], x[b, i])
            slip.peak_position[b, i] = peak
            slip.backward_slip[b, i] = max(slip.backward_slip[b, i], peak - x[b, i])


@kernel(inline="always")
def readings_into(t: float, x: np.ndarray, v: np.ndarray, schedule: Schedule,
                  tracker: Tracker, signals: Signals) -> None:
    """The references, link lengths, error norms and actuator forces at time t, in place."""
    if schedule.sinusoid:
        sinusoid_reference_into(t, schedule.frequency, schedule.phase, schedule.stroke,
                                schedule.rest_length, signals.length_ref,
                                signals.length_ref_rate)
    else:
        wave_reference_into(t, schedule.interval_start, schedule.frequency,
                            schedule.displacement, schedule.moving, schedule.stroke,
                            schedule.rest_length, signals.length_ref, signals.length_ref_rate)
    tracking_force_into(x, v, signals.length_ref, signals.length_ref_rate, tracker.gain,
                        tracker.kappa, tracker.saturation, signals.length, signals.error_norm,
                        signals.actuator_force)


@kernel(inline="always")
def control_into(t: float, x: np.ndarray, v: np.ndarray, schedule: Schedule,
                 tracker: Tracker, signals: Signals, dt: float) -> None:
    """The control half of a step: :func:`readings_into`, then k advanced by dt (eq. 5)."""
    readings_into(t, x, v, schedule, tracker, signals)
    gain_rate_into(t, signals.error_norm, tracker.gain, tracker.entered, tracker.inside,
                   tracker.lam, tracker.gamma, tracker.sigma, tracker.t_d, tracker.rate)
    for b in range(tracker.gain.shape[0]):
        velocity_gain = tracker.gain[b] * tracker.kappa  # before k advances: u used this k
        for j in range(signals.actuator_force.shape[1]):
            unsaturated = abs(signals.actuator_force[b, j]) < tracker.saturation
            signals.link_damping[b, j] = velocity_gain if unsaturated else 0.0
        tracker.gain[b] += dt * tracker.rate[b]


class LoopState(NamedTuple):
    """The loop's bundles, as :func:`closed_loop_run` takes them: the generic ones and the
    body's own (its :class:`Signals`-like readings and its ``bending`` half of the gait)."""

    schedule: Schedule
    tracker: Tracker
    signals: tuple  # the body's readings and actuator outputs (Signals for the line body)
    loads: Loads
    terrain: Terrain
    slip: Slip
    gears: Gears
    bending: tuple  # the body's bending half of the gait (NoBending for the line body)


class NoBending(NamedTuple):
    """The bending half of the gait of a body that does not bend (the line worm)."""

    amplitude: float  # rad, always 0


def signals_type(state: numba_types.BaseNamedTuple) -> numba_types.Type | None:
    """The numba type of a :class:`LoopState`'s ``signals`` (for the bodies' overloads)."""
    if isinstance(state, numba_types.BaseNamedTuple) and "signals" in state.fields:
        return state.types[state.fields.index("signals")]
    return None


def body_part(part: str, accepts: Callable[..., bool], *, inline: str = "always"
              ) -> Callable[[Callable], Callable]:
    """A decorator: the decorated function becomes the compiled implementation, inlined, of
    the part ``part`` of a step (the function ``body_<part>`` of this module) for the
    argument types that ``accepts`` takes (those of one body: its readings' type, or its
    positions' dimensions); numba's ``overload``, with the part's own signature."""
    stub = globals()[f"body_{part}"]

    def register(implementation: Callable) -> Callable:
        def typer(*argument_types):
            return implementation if accepts(*argument_types) else None
        stub_signature = inspect.signature(stub)  # numba compares it with the implementation's
        typer.__signature__ = stub_signature.replace(
            parameters=[p.replace(annotation=inspect.Parameter.empty)
                        for p in stub_signature.parameters.values()],
            return_annotation=inspect.Signature.empty)
        overload(stub, inline=inline, jit_options=KERNEL_OPTIONS)(typer)
        return implementation
    return register


def readings_are(readings: type, index: int, *, in_state: bool = False
                 ) -> Callable[..., bool]:
    """For :func:`body_part`: whether the argument at ``index`` is a ``readings`` bundle (the
    type of a body's signals), or with ``in_state`` a :class:`LoopState` holding one."""
    def accepts(*argument_types) -> bool:
        kind = argument_types[index]
        if in_state:
            kind = signals_type(kind)
        return isinstance(kind, numba_types.BaseNamedTuple) and kind.instance_class is readings
    return accepts


def positions_are(ndim: int) -> Callable[..., bool]:
    """For :func:`body_part`: whether the positions (the first argument) have ``ndim``
    dimensions ((B, N) on the line, (B, N, 2) in the plane)."""
    return lambda *argument_types: (isinstance(argument_types[0], numba_types.Array)
                                    and argument_types[0].ndim == ndim)


# The parts of a step that differ by body. Each body registers its implementations with
# :func:`body_part` (mjworm.core.bodies), as each engine registers its ``physics_step``.


def body_control_into(t: float, x: np.ndarray, v: np.ndarray, state: LoopState,
                      settings: Settings) -> None:
    """The control half of a step at time ``t``: references, actuator outputs, k advanced."""
    raise NotImplementedError("body_control_into runs compiled, inside closed_loop_run")


def body_physics_step(physics_state: tuple, signals: tuple, terrain: Terrain,
                      ground_force: np.ndarray) -> bool:
    """One engine step under the body's actuator outputs; False on a fault."""
    raise NotImplementedError("body_physics_step runs compiled, inside closed_loop_run")


def body_loads_into(ground_force: np.ndarray, signals: tuple, dt: float, loads: Loads) -> None:
    """Add one step's ground and actuator loads to the running interval's (eq. 10-11)."""
    raise NotImplementedError("body_loads_into runs compiled, inside closed_loop_run")


def body_maxima_into(ground_force: np.ndarray, signals: tuple, gain: np.ndarray,
                     maxima: Maxima) -> None:
    """The largest loads so far, after one step, in place."""
    raise NotImplementedError("body_maxima_into runs compiled, inside closed_loop_run")


def body_slip_into(x: np.ndarray, slip: Slip) -> None:
    """The running maximum of each point's uphill position and the drop below it."""
    raise NotImplementedError("body_slip_into runs compiled, inside closed_loop_run")


def body_mean_advance(x: np.ndarray, worm: int) -> float:
    """m, worm ``worm``'s mean uphill position (its slope changes fall by it)."""
    raise NotImplementedError("body_mean_advance runs compiled, inside closed_loop_run")


def body_sample_into(t: float, steps: int, x: np.ndarray, v: np.ndarray,
                     ground_force: np.ndarray, state: LoopState, maxima: Maxima,
                     samples: tuple) -> bool:
    """Record (with ``samples.record``) and check the state after ``steps`` steps; True when
    the caller must take over (the columns are full or the check failed)."""
    raise NotImplementedError("body_sample_into runs compiled, inside closed_loop_run")


@kernel
def body_sample_once(t: float, steps: int, x: np.ndarray, v: np.ndarray,
                     ground_force: np.ndarray, state: LoopState, maxima: Maxima,
                     samples: tuple) -> bool:
    """:func:`body_sample_into` called from Python (:meth:`ClosedLoop.sample`)."""
    return body_sample_into(t, steps, x, v, ground_force, state, maxima, samples)


@kernel(nogil=True)
def closed_loop_run(physics_state: tuple, x: np.ndarray, v: np.ndarray,
                    ground_force: np.ndarray, step: int, stop: int, settings: Settings,
                    state: LoopState, maxima: Maxima, samples: tuple) -> tuple[int, int]:
    """Steps ``step .. stop-1`` of the closed loop, compiled; returns (next step, reason).

    ``x``, ``v`` and ``ground_force`` are the engine's arrays (B, N) or (B, N, 2) that the
    engine's step updates. Without interval loads to track the intervals end here; with them
    it stops before a step whose time ends an interval of some worm
    (:attr:`StopReason.INTERVAL`), so that the transition decides in Python, unless
    ``settings.follow_requests`` and :func:`follow_request_into` can end it here. After a
    step that is a multiple of ``settings.record_every`` it samples and checks (the body's
    samples), and returns :attr:`StopReason.RECORD` when the caller must act. The parts that
    differ by body (``body_*``) compile to each body's own code.
    """
    n = x.shape[1]
    batch = x.shape[0]
    dt = settings.dt
    schedule, terrain = state.schedule, state.terrain
    while step < stop:
        t = step * dt
        if settings.ends_intervals:
            for b in range(batch):
                while interval_ended(t, schedule.interval_start[b], schedule.frequency[b], n):
                    if settings.track_loads:
                        if settings.follow_requests and follow_request_into(
                                b, schedule, state.loads, state.gears):
                            continue
                        return step, _INTERVAL
                    close_interval_into(b, schedule.interval_start, schedule.frequency,
                                        schedule.displacement, schedule.moving,
                                        schedule.interval, schedule.periods,
                                        schedule.moving_tables, schedule.stroke)
        body_control_into(t, x, v, state, settings)
        ok = body_physics_step(physics_state, state.signals, terrain, ground_force)
        if settings.track_loads:
            body_loads_into(ground_force, state.signals, dt, state.loads)
        body_maxima_into(ground_force, state.signals, state.tracker.gain, maxima)
        body_slip_into(x, state.slip)
        step += 1
        if not ok:
            return step, _FAULT
        for b in range(batch):  # the mean only where a slope change lies ahead
            if terrain.next_change_at[b] < math.inf and \
                    body_mean_advance(x, b) - terrain.mean_start[b] >= terrain.next_change_at[b]:
                return step, _SLOPE
        if settings.record_every > 0 and step % settings.record_every == 0:
            if not samples.check or body_sample_into(step * dt, step, x, v, ground_force,
                                                     state, maxima, samples):
                return step, _RECORD
    return step, _END


@kernel(inline="always")
def interval_actuator_load(peak: np.ndarray, integral: np.ndarray, duration: float,
                           mean_measure: bool) -> float:
    """N, u_act of eq. 11 of one worm's interval from its |u_j| peaks and u_j integrals (N-1,)
    and its duration: the largest mean force (``mean_measure``; 0 before any step) or the
    largest peak. A NaN load gives NaN, as numpy's max."""
    if not mean_measure:
        return max_of(peak, 1.0)
    return max_of(integral, duration) if duration > 0 else 0.0


@kernel
def interval_actuator_loads_into(loads: Loads, mean_measure: bool, out: np.ndarray) -> None:
    """N, :func:`interval_actuator_load` of every worm's running interval, into ``out`` (B,)."""
    for b in range(out.shape[0]):
        out[b] = interval_actuator_load(loads.actuator_peak[b], loads.actuator_integral[b],
                                        loads.interval_time[b], mean_measure)


class CompiledCall:
    """A compiled function called again and again with the same state objects, without numba's
    dispatch on every call.

    numba's dispatcher types every field of every bundle on each call (about 40 us, where the
    50 steps of a control step take about 300 us). The first call goes through the dispatcher
    and keeps the compiled entry point for the argument types; later calls use it while each
    argument that holds arrays is the very same object (so its types cannot have changed) and
    every other argument has the same Python types as then. Anything else goes through the
    dispatcher again.
    """

    def __init__(self, function) -> None:
        self.function = function
        self._entry = None
        self._count = -1  # arguments of the kept entry point
        self._same: tuple = ()  # the arguments that hold arrays, which must be these objects
        self._pick_same = None  # operator.itemgetter of those arguments
        self._plain: tuple = ()  # (index, the argument then, its Python type(s)) of the others

    @staticmethod
    def _holds_arrays(a) -> bool:
        return isinstance(a, np.ndarray) or (isinstance(a, tuple) and any(
            isinstance(f, np.ndarray | tuple) for f in a))

    @staticmethod
    def _types_of(a) -> tuple | type:
        return (type(a), *(type(f) for f in a)) if isinstance(a, tuple) else type(a)

    def _keep(self, args: tuple) -> None:
        same = [i for i, a in enumerate(args) if self._holds_arrays(a)]
        self._count = len(args)
        self._same = tuple(args[i] for i in same)
        self._pick_same = operator.itemgetter(*same) if len(same) > 1 else (
            (lambda values, i=same[0]: (values[i],)) if same else (lambda values: ()))
        self._plain = tuple((i, args[i], self._types_of(args[i]))
                            for i in range(len(args)) if i not in same)

    def _matches(self, args: tuple) -> bool:
        if self._entry is None or len(args) != self._count:
            return False
        if not all(map(operator.is_, self._pick_same(args), self._same)):
            return False
        for i, then, types in self._plain:
            a = args[i]
            if a is not then and self._types_of(a) != types:
                return False
        return True

    def __call__(self, *args):
        if self._matches(args):
            return self._entry(*args)
        result = self.function(*args)
        types_ = tuple(self.function.typeof_pyval(a) for a in args)
        compiled = self.function.overloads.get(types_)
        self._entry = None if compiled is None else compiled.entry_point
        self._keep(args)
        return result


class Physics(Protocol):
    """What an engine offers the closed loop: its state arrays and its compiled step."""

    x: np.ndarray  # m, positions (B, N)
    v: np.ndarray  # m/s, velocities (B, N)
    spike_force: np.ndarray  # N, the spike forces of the last step (B, N)
    ground_force: np.ndarray  # N, the ground's force on each point of the last step
    state: tuple  # the NamedTuple that the engine's step is compiled for

    def set_slope(self, slope_rad: np.ndarray) -> None:
        """Put each worm on its slope (rad, (B,)); a no-op where it is there already."""
        ...

    def raise_fault(self, t: float) -> None:
        """Raise the error behind a faulty step at time ``t``."""
        ...


class Body(Protocol):
    """What differs by body (``worm.body``), beside the compiled ``body_*`` parts: the
    bundles it starts from, its record fields and samples, and the slope's terms."""

    name: str  # the value of worm.body
    bends: bool  # its joints bend (bending torques, their maxima)
    own_keys: tuple[str, ...]  # the keys it alone reads ("section.name"), refused elsewhere
    min_points: int  # the fewest points it needs
    #: what it cannot do (a study: "ranking"), each with why
    lacks: dict[str, str]

    def check(self, scenario: Scenario) -> None:
        """What it asks of the scenario's other sections; ParameterError naming the key."""
        ...

    def check_step(self, scenario: Scenario) -> None:
        """``integration.dt`` against the stability of its step; ParameterError if not."""
        ...

    def runaway(self, scenario: Scenario, physics: Physics) -> str:
        """What shows a finite state has diverged all the same ('' if nothing)."""
        ...

    def validation_mode(self, scenario: Scenario) -> str:
        """The engines' agreement it is held to (a key of mjworm.studies.validate's table)."""
        ...

    def initial_positions(self, scenario: Scenario, batch: int) -> np.ndarray:
        """m, the worms' starting positions."""
        ...

    def uphill_positions(self, x: np.ndarray) -> np.ndarray:
        """m, the points' uphill coordinates (B, N) from positions x."""
        ...

    def course_positions(self, scenario: Scenario, x: np.ndarray) -> np.ndarray:
        """m, the points' coordinates along the course the body keeps (..., N) from its
        positions x: the studies' speeds are along it."""
        ...

    def link_forces(self, signals: tuple) -> np.ndarray:
        """N, the links' actuator forces (B, N-1) in its readings."""
        ...

    def controlled(self, scenario: Scenario) -> bool:
        """Whether the tracker sets the actuators (else the gait's or the caller's outputs)."""
        ...

    def ends_intervals(self, scenario: Scenario, controlled: bool) -> bool:
        """Whether the loop ends the rest-move wave's intervals."""
        ...

    def slope_terms(self, slope_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """sin and cos of each worm's slope (B,), as the body's kernels take them."""
        ...

    def new_signals(self, scenario: Scenario, batch: int) -> tuple:
        """The readings and actuator outputs before the first step."""
        ...

    def new_bending(self, scenario: Scenario, frequency: float, batch: int = 1) -> tuple:
        """The bending half of the gait (with any per-worm state for ``batch`` worms)."""
        ...

    def sample_shapes(self, batch: int, n: int) -> dict[str, tuple[tuple[int, ...], type]]:
        """Each record field's shape per sample and dtype."""
        ...

    def new_samples(self, loop: ClosedLoop, columns: dict[str, np.ndarray],
                    count: np.ndarray, *, gain_limit: float, record: bool,
                    check: bool = True) -> tuple:
        """The samples the compiled loop writes into ``columns`` and checks with."""
        ...


#: The bodies by name (``worm.body``); each registers itself (mjworm.core.bodies).
BODIES: dict[str, Body] = {}


def register_body(body: Body) -> Body:
    """Add ``body`` to :data:`BODIES` under its name, with its checks of a scenario
    (:data:`mjworm.core.params.BODY_CHECKS` and the keys it alone reads)."""
    BODIES[body.name] = body
    params.BODY_CHECKS[body.name] = body.check
    params.BODY_KEYS[body.name] = body.own_keys
    params.BODY_MIN_POINTS[body.name] = body.min_points
    return body


def body_named(name: str) -> Body:
    """The registered body ``name``; ParameterError on ``worm.body`` for another name."""
    try:
        return BODIES[name]
    except KeyError:
        raise ParameterError("worm.body", name,
                             f"must be one of {', '.join(sorted(BODIES))}") from None


def ground_and_gait_fields(loop: ClosedLoop, worm: int, t: float, maxima: Maxima
                           ) -> dict[str, Any]:
    """The summary fields every body has of its ground and its gaits at time ``t``: the
    largest spike (or ground) force, the largest backward slip, and the gait and slope
    changes made up to ``t``."""
    until = t + 0.5 * loop.dt  # the changes made up to that instant
    return {
        "max_spike_force": float(np.max(maxima.spike_force[worm])),
        # m, the largest drop of any mass below its running maximum uphill position (loop.slip)
        "max_backward_slip": float(np.max(loop.slip.backward_slip[worm])),
        # on a friction ground: from when no allowed gait held (mjworm.core.slip), else None
        "no_gait_holds": _no_gait_holds(loop, worm, until),
        "gait_changes": [c for c in loop.gait_changes[worm] if c["t"] <= until],
        "slope_changes": [c for c in loop.slope_changes[worm] if c["t"] <= until],
    }


def _no_gait_holds(loop: ClosedLoop, worm: int, until: float) -> dict[str, Any] | None:
    """``{"t", "slope_deg", "a"}``: when the slip rules found that no allowed gait holds, on
    which slope, and the gait they settled in; None where every slope had one that holds."""
    if loop.transitions is None:
        return None
    box = loop.transitions[worm]
    slip = box.slip
    if slip is None or slip.no_hold_since is None or slip.no_hold_since > until:
        return None
    return {"t": float(slip.no_hold_since), "slope_deg": float(slip.no_hold_slope_deg),
            "a": int(box.gait.a)}


def require(scenario: Scenario, what: str) -> None:
    """ParameterError on ``worm.body`` if the scenario's body lacks ``what``
    (:attr:`Body.lacks`), saying why."""
    body = body_named(scenario.worm.body)
    if what in body.lacks:
        raise ParameterError("worm.body", body.name, body.lacks[what])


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
    With :attr:`controlled` False the controller is off and the actuator forces
    ``signals.actuator_force`` are held as the caller sets them.
    """

    def __init__(self, scenario: Scenario, gaits_: Sequence[Gait] | None = None,
                 frequencies: Sequence[float] | None = None) -> None:
        self.scenario = scenario
        worm = scenario.worm
        self.body = body_named(worm.body)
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
        self._starts = (list(gaits_), frequencies)  # each worm's start, for reset_worm
        #: Hz, each worm's first frequency (the speed windows' periods count in it)
        self.start_frequencies = np.array(frequencies, dtype=float)
        for f in frequencies:
            if not (math.isfinite(f) and f > 0):
                raise ParameterError("gait.frequency", f, "must be a finite number > 0 Hz")
        links = worm.links
        if wave:
            self.reference = WaveSchedule(gaits_, frequencies, epsilon=scenario.gait.epsilon,
                                          rest_length=worm.rest_length)
            r = self.reference
            self.schedule = Schedule(
                interval_start=r.interval_start, frequency=r.frequency,
                displacement=r.displacement, moving=r.moving, interval=r.interval,
                periods=r.periods, moving_tables=r.moving_tables, stroke=r.stroke,
                rest_length=r.rest_length, sinusoid=False, phase=np.zeros(links))
        else:
            self.reference = SinusoidReference(self.n, frequencies[0],
                                               epsilon=scenario.gait.epsilon,
                                               rest_length=worm.rest_length, batch=self.batch)
            r = self.reference
            self.schedule = Schedule(
                interval_start=np.zeros(self.batch), frequency=r.frequency,
                displacement=np.zeros((self.batch, self.n)),
                moving=np.zeros((self.batch, self.n)),
                interval=np.zeros(self.batch, dtype=np.int64),
                periods=np.zeros(self.batch, dtype=np.int64),
                moving_tables=np.zeros((self.batch, self.n, self.n)), stroke=r.amplitude,
                rest_length=r.rest_length, sinusoid=True, phase=r.phase)
        tp = scenario.transition
        self.saturation = tp.actuator_saturation
        cp = scenario.controller
        lt = LambdaTracker(scenario.controller, self.batch)  # k0 and the t_E bookkeeping
        self.tracker = Tracker(gain=lt.gain, entered=lt.entered, inside=lt.inside,
                               rate=np.zeros(self.batch), lam=cp.lam, kappa=cp.kappa,
                               gamma=cp.gamma, sigma=cp.sigma, t_d=cp.t_d,
                               saturation=self.saturation)
        self.transitions: list[GaitTransition] | None = None
        if tp.enabled:
            if not wave:
                raise ParameterError("transition.enabled", True,
                                     'the transition needs gait.reference = "wave"')
            self.transitions = [
                GaitTransition(tp, start=g, epsilon=scenario.gait.epsilon,
                               rest_length=worm.rest_length, gravity=scenario.ramp.gravity,
                               ground=scenario.ground)
                for g in gaits_
            ]
        self.load_measure = tp.load_measure
        self.controlled = self.body.controlled(scenario)
        self.loads = Loads(spike_peak=np.zeros(self.batch),
                           actuator_peak=np.zeros((self.batch, links)),
                           actuator_integral=np.zeros((self.batch, links)),
                           interval_time=np.zeros(self.batch))
        self.slope_deg = np.full(self.batch, float(scenario.ramp.slope_deg))
        self.slope_rad = np.radians(self.slope_deg)
        self._next_change = np.zeros(self.batch, dtype=int)
        self._change_at = np.array(
            [c.at_mean_distance for c in scenario.ramp.changes] + [math.inf])
        sin_slope, cos_slope = self.body.slope_terms(self.slope_rad)
        uphill = self.body.uphill_positions(self.initial_positions())
        self.terrain = Terrain(sin_slope=sin_slope, cos_slope=cos_slope,
                               mean_start=np.mean(uphill, axis=1),
                               next_change_at=self._change_at[self._next_change])
        self.mean_start = self.terrain.mean_start  # m, mean x at t = 0
        self.slip = Slip(peak_position=uphill.copy(),
                         backward_slip=np.zeros((self.batch, self.n)))
        a0 = [g.a if g is not None else 0 for g in gaits_]
        self.gait_changes: list[list[dict]] = [
            [{"t": 0.0, "a": a0[b], "f": frequencies[b]}] for b in range(self.batch)
        ]
        self.slope_changes: list[list[dict]] = [[] for _ in range(self.batch)]
        self.signals = self.body.new_signals(scenario, self.batch)
        self.bending = self.body.new_bending(scenario, frequencies[0], self.batch)
        self._following = False  # follow_requests: the interval ends apply self.gears
        current_a = self.reference.current_a if wave else np.zeros(self.batch, dtype=np.int64)
        self.gears = Gears(requests=np.zeros((self.batch, 2)), current_a=current_a,
                           slope_rad=self.slope_rad, frequency_floor=tp.frequency_floor,
                           epsilon=scenario.gait.epsilon, rest_length=worm.rest_length,
                           gravity=scenario.ramp.gravity)
        self._run = CompiledCall(closed_loop_run)
        self._sample = CompiledCall(body_sample_once)
        self._settings: dict[tuple, Settings] = {}  # by record_every and the modes
        self._ends_intervals = self.body.ends_intervals(scenario, self.controlled)
        self._state: LoopState | None = None
        self._no_samples = self.new_samples({}, np.zeros(1, dtype=np.int64),
                                            gain_limit=math.inf, record=False, check=False)
        # for reset_worm: a new loop of each worm alone, and its rows of the bundles' arrays
        self._fresh: dict[int, tuple[ClosedLoop, list]] = {}

    def initial_positions(self) -> np.ndarray:
        """m, every worm's starting positions (the body's: x_i(0) = -i l0 on the line, (B, N);
        the straight chain along +x on the plane, (B, N, 2))."""
        return self.body.initial_positions(self.scenario, self.batch)

    @property
    def state(self) -> LoopState:
        """The loop's bundles as :func:`closed_loop_run` takes them (kept while they stay)."""
        state = self._state
        if state is None or state.gears is not self.gears:
            state = self._state = LoopState(
                schedule=self.schedule, tracker=self.tracker, signals=self.signals,
                loads=self.loads, terrain=self.terrain, slip=self.slip, gears=self.gears,
                bending=self.bending)
        return state

    def sample_shapes(self) -> dict[str, tuple[tuple[int, ...], type]]:
        """Each record field's shape per sample and dtype (the body's fields)."""
        return self.body.sample_shapes(self.batch, self.n)

    def new_samples(self, columns: dict[str, np.ndarray], count: np.ndarray, *,
                    gain_limit: float, record: bool, check: bool = True) -> tuple:
        """The body's samples over ``columns`` (a recorder's buffers; empty ones if missing),
        checking the gain against ``gain_limit``."""
        return self.body.new_samples(self, columns, count, gain_limit=gain_limit,
                                     record=record, check=check)

    def reset_worm(self, worm: int, x0: np.ndarray | None = None, t: float = 0.0,
                   slope_deg: float | None = None) -> None:
        """Start worm ``worm`` over at time ``t``, the other worms untouched.

        Its reference (its starting gait and frequency), gain, loads, signals, transition and
        slope become those of a new loop's worm; ``x0`` (N,) is where it starts (default
        ``-i l0``, which sets where its slope changes fall) and ``slope_deg`` the slope it
        starts on (default the scenario's). At ``t = 0`` it then steps bitwise as the same
        worm in a loop of its own; at a later ``t`` its interval and ``t_E`` count from ``t``.
        The caller resets the engine's row too (``reset_worm`` of the engines).
        """
        if not 0 <= worm < self.batch:
            raise IndexError(f"worm = {worm!r}: the loop holds worms 0..{self.batch - 1}")
        entry = self._fresh.get(worm)
        if entry is None:  # kept: reset_worm only reads it
            gaits_, frequencies = self._starts
            fresh = ClosedLoop(self.scenario, [gaits_[worm]], [frequencies[worm]])
            rows = [(target, value[0]) for name in _ROW_BUNDLES
                    for field, target, value in zip(getattr(self, name)._fields,
                                                    getattr(self, name), getattr(fresh, name),
                                                    strict=True)
                    if isinstance(value, np.ndarray) and field not in _SHARED_FIELDS]
            entry = self._fresh[worm] = (fresh, rows)
        fresh, rows = entry
        start = fresh.initial_positions() if x0 is None else \
            np.asarray(x0, dtype=float).reshape(1, self.n)
        for target, row in rows:  # the worm's row of every per-worm array of every bundle
            target[worm] = row
        if isinstance(self.reference, WaveSchedule):
            self.reference.gaits[worm] = fresh.reference.gaits[0]
            self.reference.current_a[worm] = fresh.reference.current_a[0]
        self.schedule.interval_start[worm] += t
        self.tracker.entered[worm] += t
        self.terrain.mean_start[worm] = np.mean(start, axis=1)[0]
        if hasattr(fresh, "slip"):
            self.slip.peak_position[worm] = start[0]
        if self.transitions is not None:  # its state is the current gait: a copy of its own
            self.transitions[worm] = copy.copy(fresh.transitions[0])
        self._next_change[worm] = 0
        self.gait_changes[worm] = [dict(c, t=c["t"] + t) for c in fresh.gait_changes[0]]
        self.slope_changes[worm] = []
        self.slope_deg[worm] = fresh.slope_deg[0] if slope_deg is None else float(slope_deg)
        self._slope_deg_changed()

    def _slope_deg_changed(self) -> None:
        """After :attr:`slope_deg` changed: the radians and the terrain's sine and cosine, in
        place (the bundles hold these arrays)."""
        np.radians(self.slope_deg, out=self.slope_rad)
        np.sin(self.slope_rad, out=self.terrain.sin_slope)
        np.cos(self.slope_rad, out=self.terrain.cos_slope)

    def new_maxima(self) -> Maxima:
        """Maxima to start a run or a window with: zero loads, the current gain."""
        joints = self.n - 2 if self.body.bends else 0
        return Maxima(spike_force=np.zeros((self.batch, self.n)),
                      actuator_force=np.zeros((self.batch, self.n - 1)),
                      gain=self.gain.copy(), bending_torque=np.zeros((self.batch, joints)))

    @property
    def frequency(self) -> np.ndarray:
        """Hz, each worm's current frequency, (B,)."""
        return self.reference.frequency

    @property
    def gait_a(self) -> np.ndarray:
        """Each worm's current number of resting points a (0 for the sinusoid), (B,)."""
        return self.current_gait_a.copy()

    @property
    def current_gait_a(self) -> np.ndarray:
        """:attr:`gait_a` as the loop keeps it, changing as the gaits change (do not write)."""
        if isinstance(self.reference, WaveSchedule):
            return self.reference.current_a
        if "_no_gait" not in self.__dict__:
            self._no_gait = np.zeros(self.batch, dtype=np.int64)
        return self._no_gait

    @property
    def gain(self) -> np.ndarray:
        """N/m, each worm's adaptive gain k, (B,)."""
        return self.tracker.gain

    @property
    def link_length(self) -> np.ndarray:
        """m, the link lengths of the last reading (B, N-1)."""
        return self.signals.length

    @property
    def link_length_ref(self) -> np.ndarray:
        """m, the reference link lengths of the last reading (B, N-1)."""
        return self.signals.length_ref

    @property
    def error_norm(self) -> np.ndarray:
        """m, ||e|| of the last reading (B,)."""
        return self.signals.error_norm

    @property
    def actuator_force(self) -> np.ndarray:
        """N, the links' actuator forces u of the last step (B, N-1) (the body's: a planar
        body's axial forces; its bending torques are ``signals.bending_torque``)."""
        return self.body.link_forces(self.signals)

    def control(self, t: float, x: np.ndarray, v: np.ndarray) -> np.ndarray:
        """N, actuator forces u (B, N-1) at time ``t`` for positions and velocities (B, N).

        The control half of a step, for a caller that steps the physics itself (a policy):
        ends the intervals that are over, then :func:`control_into`.
        """
        self.end_intervals(t, x)
        control_into(float(t), np.asarray(x, dtype=float), np.asarray(v, dtype=float),
                     self.schedule, self.tracker, self.signals, self.dt)
        return self.signals.actuator_force

    @property
    def keeps_actuator_force(self) -> bool:
        """Whether the readings of a sample keep u as the last step applied it: without the
        controller (u is held as the caller set it) and under the implicit scheme (u at the
        step's end-of-step velocities)."""
        return not self.controlled or self.scenario.integration.scheme == "implicit"

    def sample(self, samples: Samples, steps: int, physics: Physics, maxima: Maxima,
               spike_force: np.ndarray | None = None) -> bool:
        """:func:`sample_into` from Python: the sample and check after ``steps`` steps, as the
        compiled loop takes them; True if the columns are full or the check failed.

        ``spike_force`` defaults to the engine's of the last step.
        """
        spike = physics.ground_force if spike_force is None else spike_force
        return bool(self._sample(steps * self.dt, int(steps), physics.x, physics.v, spike,
                                 self.state, maxima, samples))

    def advance(self, physics: Physics, step: int, stop: int, maxima: Maxima, *,
                record_every: int = 0, samples: Samples | None = None
                ) -> tuple[int, StopReason]:
        """Run steps ``step .. stop-1`` on ``physics``; returns (next step, reason).

        Interval ends and slope changes are handled here; it returns at ``stop``
        (:attr:`StopReason.END`) or after a step that is a multiple of ``record_every``
        (:attr:`StopReason.RECORD`). With ``samples`` (:func:`new_samples`) such a step is
        sampled and checked here, and it returns there only when the samples' columns are full
        or the check failed. A faulty step raises the engine's error.
        """
        track_loads = self.transitions is not None
        key = (record_every, self.controlled, track_loads, self._following and track_loads)
        settings = self._settings.get(key)
        if settings is None:
            settings = self._settings[key] = Settings(
                dt=self.dt, record_every=int(record_every), track_loads=track_loads,
                controlled=self.controlled, follow_requests=key[3],
                ends_intervals=self._ends_intervals)
        physics.set_slope(self.slope_rad)
        run = self._run
        if samples is None:
            samples = self._no_samples
        step, stop = int(step), int(stop)
        state = self.state
        while True:
            try:
                step, reason = run(physics.state, physics.x, physics.v, physics.ground_force,
                                   step, stop, settings, state, maxima, samples)
            except ZeroDivisionError:  # a link of length 0: two points met
                raise SimulationDiverged(step * self.dt, "the chain degenerated (two points "
                                         "met)") from None
            if reason == _INTERVAL:
                self.end_intervals(step * self.dt, physics.x)
            elif reason == _SLOPE:
                if self.update_slope(step * self.dt, physics.x):
                    physics.set_slope(self.slope_rad)
                if record_every > 0 and step % record_every == 0 and (
                        not samples.check or self.sample(samples, step, physics, maxima)):
                    return step, StopReason.RECORD
                if step >= stop:
                    return step, StopReason.END
            elif reason == _FAULT:
                physics.raise_fault(step * self.dt)
                return step, StopReason.FAULT
            else:
                return step, _STOP_REASONS[reason]

    def follow_requests(self, requests: np.ndarray | None) -> None:
        """Let the interval ends apply each worm's requested gait and frequency compiled.

        ``requests`` (B, 2) holds each worm's requested a (an allowed gait) and f in Hz, read
        at every interval end (:class:`Gears`); the transitions must be gearboxes whose
        ``decide`` applies those requests and ignores the loads (the gait task's), since they
        still decide the gear shifts at period ends. None goes back to deciding every
        interval end in Python.
        """
        if requests is None:
            self._following = False
            return
        if self.transitions is None or not isinstance(self.reference, WaveSchedule):
            raise ParameterError("transition.enabled", False,
                                 "requested gears need the transition and the wave")
        requests = np.asarray(requests)
        if requests.shape != (self.batch, 2) or requests.dtype != np.float64:
            raise ValueError(f"requests must be a float array of shape ({self.batch}, 2), "
                             f"got {requests.dtype} {requests.shape}")
        self.gears = self.gears._replace(requests=requests)
        self._following = True

    def end_intervals(self, t: float, x: np.ndarray | None = None) -> None:
        """End every interval that is over at time ``t``: eq. 10 and the gear shifts.

        ``x`` (the body's positions, (B, N) or (B, N, 2)) are the positions at ``t``, whose
        mean uphill coordinate the slip rules of a friction ground read
        (:mod:`mjworm.core.slip`); without them those rules wait.
        """
        ended = self.reference.ended(t)
        if ended.any():
            for worm in np.flatnonzero(ended):
                self._end_intervals(int(worm), t, x)

    def _end_intervals(self, worm: int, t: float, x: np.ndarray | None = None) -> None:
        schedule = self.reference
        while schedule.ended(t)[worm]:
            frequency = float(schedule.frequency[worm])
            period_end = int(schedule.interval[worm]) == self.n - 1
            if self.transitions is None:
                schedule.close_interval(worm)
                continue
            loads = self._pop_loads(worm)
            if x is not None and self.transitions[worm].slip is not None:
                uphill = np.ascontiguousarray(self.body.uphill_positions(np.asarray(x))[worm])
                loads = dataclasses.replace(loads, mean_position=float(np.mean(uphill)))
            decision = self.transitions[worm].decide(
                frequency, loads, float(self.slope_rad[worm]), period_end)
            boundary = float(schedule.interval_end()[worm])
            schedule.close_interval(worm, decision.frequency, decision.gait)
            if decision.gait is not None:
                self.gait_changes[worm].append(
                    {"t": boundary, "a": decision.gait.a, "f": decision.frequency})

    def interval_loads(self, worm: int = 0) -> IntervalLoads:
        """The loads of worm ``worm``'s running interval so far, as eq. 10 will read them."""
        loads = self.loads
        actuator = interval_actuator_load(loads.actuator_peak[worm],
                                          loads.actuator_integral[worm],
                                          float(loads.interval_time[worm]),
                                          self.load_measure == "mean")
        return IntervalLoads(spike_force=float(loads.spike_peak[worm]),
                             actuator_force=float(actuator))

    def interval_load_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """N, F_Z,act and u_act of every worm's running interval so far, (B,) each: what
        :meth:`interval_loads` gives, for all worms at once."""
        loads = self.loads
        actuator = np.empty(self.batch)
        interval_actuator_loads_into(loads, self.load_measure == "mean", actuator)
        return loads.spike_peak.copy(), actuator

    def _pop_loads(self, worm: int) -> IntervalLoads:
        result = self.interval_loads(worm)
        clear_loads_into(worm, self.loads)
        return result

    def observe(self, t: float, x: np.ndarray, spike_force: np.ndarray, u: np.ndarray) -> bool:
        """Take in one step's spike forces (B, N) and forces u; True if a slope changed.

        The observe half of a step, for a caller that steps the physics itself. ``t`` is
        the time at the end of the step and ``x`` the positions there.
        """
        if self.transitions is not None:
            accumulate_loads_into(np.asarray(spike_force, dtype=float),
                                  np.asarray(u, dtype=float), self.dt, self.loads)
        return self.update_slope(t, x)

    def update_slope(self, t: float, x: np.ndarray) -> bool:
        """Apply the slope changes the worms' mean uphill positions have reached (positions x
        of the body, (B, N) or (B, N, 2)); True if any."""
        changes = self.scenario.ramp.changes
        if not changes:
            return False
        advance = np.empty(self.batch)
        mean_advance_into(self.body.uphill_positions(np.asarray(x, dtype=float)),
                          self.mean_start, advance)
        due = advance >= self.terrain.next_change_at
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
        self._slope_deg_changed()
        self.terrain.next_change_at[:] = self._change_at[self._next_change]
        return True

    def set_slope_deg(self, worm: int, slope_deg: float, t: float, x: np.ndarray) -> bool:
        """Put worm ``worm`` on ``slope_deg`` now (time ``t``, positions ``x`` (B, N)).

        A change from outside the scenario (a viewer's slider), recorded in
        :attr:`slope_changes` like a scheduled one; the scheduled changes still follow. The
        caller turns the engine's ramp (``physics.set_slope(loop.slope_rad)``). True if the
        slope changed.
        """
        slope_deg = float(slope_deg)
        if not (math.isfinite(slope_deg) and -90.0 < slope_deg < 90.0):
            raise ParameterError("ramp.slope_deg", slope_deg, "must lie in (-90, 90) degrees")
        if slope_deg == self.slope_deg[worm]:
            return False
        advance = np.empty(self.batch)
        mean_advance_into(self.body.uphill_positions(np.asarray(x, dtype=float)),
                          self.mean_start, advance)
        self.slope_deg[worm] = slope_deg
        self.slope_changes[worm].append(
            {"t": float(t), "slope_deg": slope_deg, "mean_distance": float(advance[worm])})
        self._slope_deg_changed()
        return True
