"""The compiled pieces of a control step around the closed loop's stretch.

A control step of the suite's environments is one compiled stretch of
:meth:`mjworm.core.loop.ClosedLoop.advance`; what comes before and after it (the actions
mapped onto their physical bounds, the peaks reset, the observations and the reward) works on
arrays of a few values, where each numpy call costs about as much as a physics step. These
functions do that work in one compiled call each, for a batch of worms (one row per worm),
and give bitwise the values of the numpy expressions they replace (numpy's pairwise sum for the
mean position, its NaN-propagating minimum and maximum).
"""

from __future__ import annotations

import numpy as np

from mjworm.core.gait import interval_ended
from mjworm.core.kernel import copy_into, kernel
from mjworm.core.loop import (
    Loads,
    Maxima,
    Schedule,
    all_finite,
    interval_actuator_load,
    max_of,
    mean_advance_into,
    mean_of,
)


@kernel(inline="always")
def _clip(value: float, low: float, high: float) -> float:
    """``np.minimum(np.maximum(value, low), high)`` for one value (NaN stays NaN)."""
    if value != value:
        return value
    if not value >= low:
        value = low
    if not value <= high:
        value = high
    return value


@kernel
def reward_value(speed: float, spike_force: float, actuator_force: float,
                 reference_speed: float, spike_force_max: float, actuator_force_max: float,
                 margin: float) -> float:
    """The reward of :func:`mjworm.suite.worm.crawl_reward` for one worm."""
    progress = _clip(speed / reference_speed, 0.0, 1.0)
    spike = _clip(1.0 - (spike_force / spike_force_max - 1.0) / margin, 0.0, 1.0)
    actuator = _clip(1.0 - (actuator_force / actuator_force_max - 1.0) / margin, 0.0, 1.0)
    return progress * spike * actuator


@kernel
def reward_values_into(speed: np.ndarray, spike_force: np.ndarray,
                       actuator_force: np.ndarray, reference_speed: float,
                       spike_force_max: float, actuator_force_max: float, margin: float,
                       out: np.ndarray) -> None:
    """:func:`reward_value` of each element of three 1-D arrays of one length, into ``out``."""
    for i in range(out.shape[0]):
        out[i] = reward_value(speed[i], spike_force[i], actuator_force[i], reference_speed,
                              spike_force_max, actuator_force_max, margin)


@kernel
def physical_into(actions: np.ndarray, low: np.ndarray, high: np.ndarray, centre: np.ndarray,
                  half: np.ndarray, normalised: bool, out: np.ndarray) -> None:
    """The actions (B, A) clipped to [low, high] and, if ``normalised``, mapped linearly as
    ``centre + half * clipped``, into ``out`` (B, A)."""
    for b in range(actions.shape[0]):
        for j in range(actions.shape[1]):
            clipped = _clip(actions[b, j], low[j], high[j])
            out[b, j] = centre[j] + half[j] * clipped if normalised else clipped


@kernel
def nearest_allowed_into(allowed: np.ndarray, a: np.ndarray, out: np.ndarray) -> None:
    """The allowed gait nearest to each requested a (the first of a tie), into ``out`` (B,)."""
    for b in range(a.shape[0]):
        best = 0
        distance = abs(allowed[0] - a[b])
        for k in range(1, allowed.shape[0]):
            d = abs(allowed[k] - a[b])
            if d < distance:
                best, distance = k, d
        out[b] = allowed[best]


@kernel
def requests_into(allowed: np.ndarray, physical: np.ndarray, requests: np.ndarray) -> None:
    """The gait task's requests (B, 2) from its physical actions (B, 2): the allowed gait
    nearest to each a (:func:`nearest_allowed_into`) and the frequency."""
    nearest_allowed_into(allowed, physical[:, 0], requests[:, 0])
    for b in range(physical.shape[0]):
        requests[b, 1] = physical[b, 1]


@kernel
def mean_positions_into(x: np.ndarray, out: np.ndarray) -> None:
    """m, each worm's mean position (B,), bitwise ``x.sum(axis=1) / N``."""
    for b in range(x.shape[0]):
        out[b] = mean_of(x[b])


@kernel
def begin_step_into(x: np.ndarray, mean_before: np.ndarray, x_before: np.ndarray,
                    peak_spike: np.ndarray, peak_actuator: np.ndarray, peak_gain: np.ndarray,
                    held: np.ndarray, actuator_force: np.ndarray, hold: bool) -> None:
    """Before a control step: the mean positions and positions, zero peaks and (``hold``) the
    held forces as the actuator forces."""
    mean_positions_into(x, mean_before)
    copy_into(x, x_before)
    peak_spike[:] = 0.0
    peak_actuator[:] = 0.0
    peak_gain[:] = 0.0
    if hold:
        copy_into(held, actuator_force)


@kernel
def end_step_into(steps: np.ndarray, taken: int, force: np.ndarray,
                  actuator_force: np.ndarray) -> None:
    """After a control step: ``taken`` more steps on each worm's count and the actuator
    forces of the last physics step kept in ``force``."""
    for b in range(steps.shape[0]):
        steps[b] += taken
    copy_into(actuator_force, force)


@kernel
def rewards_into(x: np.ndarray, mean_before: np.ndarray, duration: float,
                 peak_spike: np.ndarray, peak_actuator: np.ndarray, reference_speed: float,
                 spike_force_max: float, actuator_force_max: float, margin: float,
                 out: np.ndarray) -> None:
    """Each worm's reward (B,) of the control step of ``duration`` s just taken."""
    for b in range(x.shape[0]):
        speed = (mean_of(x[b]) - mean_before[b]) / duration
        out[b] = reward_value(speed, max_of(peak_spike[b], 1.0),
                              max_of(peak_actuator[b], 1.0),
                              reference_speed, spike_force_max, actuator_force_max, margin)


@kernel(inline="always")
def backward_slip(before: float, after: float) -> float:
    """m, how far a point moved back (downhill) over a control step: ``max(0, before -
    after)``; 0 on ideal spikes, which forbid backward motion."""
    drop = before - after
    return drop if drop > 0.0 else 0.0


@kernel
def info_into(steps: np.ndarray, dt: float, x: np.ndarray, mean_start: np.ndarray,
              peaks: Maxima, x_before: np.ndarray, episode_slip: np.ndarray,
              out: np.ndarray) -> None:
    """The environments' info arrays, the rows of ``out`` (6, B): time since the reset, mean
    advance since the start, the largest spike and actuator force of the control step
    (``peaks``), the largest backward slip of a point over the control step
    (:func:`backward_slip`) and the largest drop of a point below its own highest position
    since the reset (``episode_slip``, (B, N))."""
    mean_advance_into(x, mean_start, out[1])
    for b in range(x.shape[0]):
        out[0, b] = steps[b] * dt
        out[2, b] = max_of(peaks.spike_force[b], 1.0)
        out[3, b] = max_of(peaks.actuator_force[b], 1.0)
        largest = 0.0
        for i in range(x.shape[1]):
            largest = max(largest, backward_slip(x_before[b, i], x[b, i]))
        out[4, b] = largest
        out[5, b] = max_of(episode_slip[b], 1.0)


#: Bits of what :func:`step_outcome_into` returns.
ANY_TERMINATED, ANY_DONE = 1, 2


@kernel
def step_outcome_into(x: np.ndarray, v: np.ndarray, failed: bool, elapsed: np.ndarray,
                      step_limit: float, rewards: np.ndarray, terminated: np.ndarray,
                      truncated: np.ndarray) -> int:
    """After a control step of the rewards (B,) just computed: each worm's end of episode.

    A worm whose state is non-finite terminates, or all of them if the step ``failed`` with
    every state finite; a terminated worm's reward is 0. ``elapsed`` counts one more step;
    a worm not terminated is truncated at ``step_limit`` steps. Returns the bits
    :data:`ANY_TERMINATED` and :data:`ANY_DONE`.
    """
    batch = x.shape[0]
    any_bad = False
    for b in range(batch):
        terminated[b] = not (all_finite(x[b]) and all_finite(v[b]))
        any_bad = any_bad or terminated[b]
    if failed and not any_bad:
        terminated[:] = True
    flags = ANY_TERMINATED if any_bad or failed else 0
    for b in range(batch):
        if terminated[b]:
            rewards[b] = 0.0
        elapsed[b] += 1
        truncated[b] = elapsed[b] >= step_limit and not terminated[b]
        if terminated[b] or truncated[b]:
            flags |= ANY_DONE
    return flags


@kernel
def observe_crawl_into(steps: np.ndarray, dt: float, x: np.ndarray, v: np.ndarray,
                       peak_spike: np.ndarray, force: np.ndarray, slope_rad: np.ndarray,
                       observes_slope: bool, egocentric: bool, x_before: np.ndarray,
                       out: np.ndarray) -> int:
    """The force task's observations of each worm, in spec order, into the rows of ``out``
    (B, D); returns the number of columns written.

    ``egocentric`` (the ``-v1`` observations): no time, the positions relative to the mean
    position (the centre of mass), and each point's :func:`backward_slip` over the control
    step after the actuator forces.
    """
    n = x.shape[1]
    column = 0
    for b in range(x.shape[0]):
        row = out[b]
        column = 0
        if not egocentric:
            row[0] = steps[b] * dt
            column = 1
        centre = mean_of(x[b]) if egocentric else 0.0
        for i in range(n):
            row[column + i] = x[b, i] - centre if egocentric else x[b, i]
        column += n
        for i in range(n):
            row[column + i] = v[b, i]
        column += n
        for j in range(n - 1):
            row[column + j] = x[b, j] - x[b, j + 1]
        column += n - 1
        for j in range(n - 1):
            row[column + j] = v[b, j] - v[b, j + 1]
        column += n - 1
        row[column] = v[b, 0]
        column += 1
        for i in range(n):
            row[column + i] = peak_spike[b, i]
        column += n
        for j in range(n - 1):
            row[column + j] = force[b, j]
        column += n - 1
        if egocentric:
            for i in range(n):
                row[column + i] = backward_slip(x_before[b, i], x[b, i])
            column += n
        if observes_slope:
            row[column] = slope_rad[b]
            column += 1
    return column


@kernel
def observe_gait_into(gait_a: np.ndarray, schedule: Schedule, now: float, last: float,
                      loads: Loads, mean_measure: bool, gain: np.ndarray,
                      error_norm: np.ndarray, egocentric: bool, out: np.ndarray,
                      column: int) -> None:
    """The gait task's own observations of each worm, into ``out[:, column:]``, from the
    loop's :class:`~mjworm.core.loop.Schedule` and :class:`~mjworm.core.loop.Loads`.

    ``interval_ends`` is whether the running interval has ended by ``last`` (the time of the
    next control step's last physics step); ``interval_loads`` F_Z,act and u_act of eq. 11
    (``mean_measure``: the largest mean |u_j|, 0 before any step; else the largest peak).
    ``egocentric`` (``-v1``) adds ``interval_phase`` after ``interval``: the fraction of the
    running interval (of 1/(N f)) elapsed at ``now``, the phase of the gait clock.
    """
    frequency, interval_start = schedule.frequency, schedule.interval_start
    n = schedule.displacement.shape[1]
    for b in range(gait_a.shape[0]):
        row = out[b]
        row[column] = gait_a[b]
        row[column + 1] = frequency[b]
        row[column + 2] = schedule.interval[b]
        k = column + 3
        if egocentric:
            phase = (now - interval_start[b]) * n * frequency[b]
            row[k] = min(max(phase, 0.0), 1.0)
            k += 1
        row[k] = 1.0 if interval_ended(last, interval_start[b], frequency[b], n) else 0.0
        row[k + 1] = loads.spike_peak[b]
        row[k + 2] = interval_actuator_load(loads.actuator_peak[b], loads.actuator_integral[b],
                                            loads.interval_time[b], mean_measure)
        row[k + 3] = gain[b]
        row[k + 4] = error_norm[b]
