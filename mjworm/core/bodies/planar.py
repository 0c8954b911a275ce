"""The planar body (``worm.body = "planar"``): the chain of N points in the ramp's plane, its
references, the adaptive lambda-tracker on link lengths and bending angles, and its record
samples, as the compiled parts of the one closed loop (:func:`mjworm.core.loop.closed_loop_run`).

A step of a batch of planar chains is the loop's: end the rest-move intervals that are over
(the rectilinear gait), the references (:mod:`mjworm.core.gait` for the link lengths,
:mod:`mjworm.core.planar_gait` for the bending angles or torques), the control law and the
gain of eq. 5 (:mod:`mjworm.core.controller`, the line worm's), one engine step
(:func:`planar_physics_step`, registered by each engine for its state type), the maxima and,
every ``record_every`` steps, a sample and its checks. The law, the gait generator and the gain
are the line worm's own functions; this body only adds the bending half (docs/planar.md).

**The tracker on a planar body.** The error vector stacks the link lengths' errors
``e_j = |l_j| - l_ref,j`` (m) and the bending angles' errors scaled to a length,
``l0 (theta_i - theta_ref,i)`` (m, the arc the angle error makes over one link), so that one
norm ``||e||`` drives one gain ``k`` (eq. 5 as printed, with its tube ``lambda``). The axial
actuators give ``u_j = k (e_j + kappa e_j')`` (N, a tension), the bending actuators
``tau_i = l0 k (l0 (e_theta + kappa e_theta')))`` (N m, a moment that bends the joint back),
each clipped at the actuators' saturation (``tau`` at ``l0`` times the force limit). Without
the controller (``controller.enabled = false``) or with the open-loop muscle torques, ``u = 0``
and ``tau`` is the gait's own torque.

This module imports no MuJoCo.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from mjworm.core.controller import control_law, gain_rate_into
from mjworm.core.gait import wave_reference_into
from mjworm.core.geometry import centre_of_mass, heading_frame, speed_window, speeds_between
from mjworm.core.kernel import kernel
from mjworm.core.loop import (
    ClosedLoop,
    Loads,
    LoopState,
    Maxima,
    Schedule,
    Slip,
    Tracker,
    all_finite,
    body_part,
    checked_into,
    ground_and_gait_fields,
    mean_of,
    positions_are,
    readings_are,
    record_row_into,
    register_body,
    scenario_gait,
    start_frequency,
)
from mjworm.core.params import (
    FREQUENCY_MAX,
    PLANAR_REFERENCES,
    Scenario,
    refuse_other_bodies_keys,
)
from mjworm.core.planar_body import joint_angle, link_frames_into
from mjworm.core.planar_gait import (
    MUSCLE_TORQUE,
    PLANAR_GAIT_CODES,
    RECTILINEAR,
    SERPENOID,
    arc_coordinates,
    muscle_torque_profile,
)
from mjworm.errors import ParameterError


class BendingWave(NamedTuple):
    """The bending half of the reference: the gait's wave along the body."""

    gait: int  # RECTILINEAR, SERPENOID or MUSCLE_TORQUE (mjworm.core.planar_gait)
    omega: float  # rad/s, 2 pi f of the bending wave
    wave_number: float  # rad, 2 pi / wave_length (per body length)
    amplitude: float  # rad, serpenoid amplitude
    offset: float  # rad, the steering offset of every joint
    arc: np.ndarray  # -, s_i of the inner points (N-2,)
    torque_profile: np.ndarray  # N m, beta(s_i) times the torque scale (N-2,)
    ramp_up: float  # s, the ramp-up of the muscle torques and the serpenoid's amplitude
    offset_torque: float  # N m, -k_b offset: the muscle torques' steering
    turn: np.ndarray  # (cos, sin) of K / (N-1): the phase step from one joint to the next
    torque_limit: float  # N m, |tau| is clipped to this (inf: none)
    steers: bool  # the heading controller acts (steering.enabled)
    steer_target: float  # rad, the course to hold, against the fall line
    steer_gain: float  # rad of offset per rad of heading error
    steer_limit: float  # rad, the largest offset it adds
    steer_torque: float  # N m per rad of offset: -k_b, the muscle torques' steering
    settle_time: float  # s, from when the heading error counts
    heading_error_max: np.ndarray  # rad, the largest |error| after settle_time, per chain (B,)


class PlanarSignals(NamedTuple):
    """The readings of the last control update and the actuators' outputs."""

    length: np.ndarray  # m, |l_j| (B, N-1)
    length_ref: np.ndarray  # m, (B, N-1)
    length_ref_rate: np.ndarray  # m/s, (B, N-1)
    angle: np.ndarray  # rad, theta_i (B, N-2)
    angle_ref: np.ndarray  # rad, (B, N-2)
    error_norm: np.ndarray  # m, ||e|| (B,)
    axial_force: np.ndarray  # N, u_j (B, N-1), a tension
    bending_torque: np.ndarray  # N m, tau_i (B, N-2)
    links: np.ndarray  # the link frames of the last reading (B, N-1, 4), planar_body's


class PlanarSamples(NamedTuple):
    """The record samples the compiled loop writes, one row per sample."""

    t: np.ndarray  # s, (C,)
    x: np.ndarray  # m, (C, B, N, 2)
    v: np.ndarray  # m/s, (C, B, N, 2)
    link_length: np.ndarray  # m, (C, B, N-1)
    bending_angle: np.ndarray  # rad, (C, B, N-2)
    bending_angle_ref: np.ndarray  # rad, (C, B, N-2)
    axial_force: np.ndarray  # N, (C, B, N-1)
    bending_torque: np.ndarray  # N m, (C, B, N-2)
    ground_force: np.ndarray  # N, (C, B, N, 2)
    gain: np.ndarray  # N/m, (C, B)
    error_norm: np.ndarray  # m, (C, B)
    link_length_ref: np.ndarray  # m, (C, B, N-1): the rest-move wave's reference lengths
    gait_a: np.ndarray  # -, (C, B) int: the rest-move wave's a (0 for the other gaits)
    frequency: np.ndarray  # Hz, (C, B)
    slope_deg: np.ndarray  # deg, (C, B)
    count: np.ndarray  # rows written, (1,) int
    gait_a_now: np.ndarray  # -, each chain's current a (B,) int: ClosedLoop.current_gait_a
    slope_deg_now: np.ndarray  # deg, each chain's current slope (B,): the loop's own array
    record: bool  # write a row at every sample
    check: bool  # check the state at every sample
    gain_limit: float  # N/m, a gain above it fails the check
    longest_link: float  # m, a link longer fails the check: the chain tore (RUNAWAY_STRETCH)
    checked_t: np.ndarray  # s, the last instant the checks found whole (1,)
    checked_steps: np.ndarray  # its steps (1,) int, -1 before any
    checked_x: np.ndarray  # m, the positions there (B, N, 2)
    checked_gain: np.ndarray  # N/m, (B,)
    checked_maxima: Maxima  # the maxima up to there


#: A link this many times its rest length means a torn chain: the run has diverged (a link of
#: a chain that crawls stretches by a few per cent; a blown-up one by orders of magnitude
#: before its numbers overflow).
RUNAWAY_STRETCH = 10.0


@kernel
def longest_link_of(x: np.ndarray) -> tuple[int, int, float]:
    """(chain, link row, m): the longest link of all chains of (finite) positions x (B, N, 2)."""
    worm, row, squared_max = 0, 0, -1.0
    for b in range(x.shape[0]):
        for j in range(x.shape[1] - 1):
            dx, dy = x[b, j, 0] - x[b, j + 1, 0], x[b, j, 1] - x[b, j + 1, 1]
            squared = dx * dx + dy * dy
            if squared > squared_max:
                worm, row, squared_max = b, j, squared
    return worm, row, math.sqrt(squared_max)


#: The columns of :class:`PlanarSamples`: the fields of a planar run's trajectory, in order.
PLANAR_SAMPLE_FIELDS = ("t", "x", "v", "link_length", "bending_angle", "bending_angle_ref",
                        "axial_force", "bending_torque", "ground_force", "gain", "error_norm",
                        "link_length_ref", "gait_a", "frequency", "slope_deg")


def planar_physics_step(state: tuple, axial_force: np.ndarray, bending_torque: np.ndarray,
                        sin_slope: np.ndarray, cos_slope: np.ndarray,
                        ground_force: np.ndarray) -> bool:
    """Advance a planar engine one step, compiled; False on a fault.

    A generic function like :func:`mjworm.core.loop.physics_step`: each engine registers its
    implementation for its state type with ``numba.extending.overload``. It advances the
    positions and velocities (B, N, 2) in place under the actuator forces (B, N-1, tensions)
    and torques (B, N-2) on each chain's slope (its sine and cosine, (B,)) and writes each
    point's ground force (B, N, 2).
    """
    raise NotImplementedError("planar_physics_step runs compiled, inside closed_loop_run")


@kernel(inline="always")
def _clip(value: float, limit: float) -> float:
    return min(max(value, -limit), limit)


@kernel(inline="always")
def heading_of(x: np.ndarray) -> float:
    """rad, a chain's heading against the fall line (+x): the direction from its tail to its
    head (N, 2)."""
    last = x.shape[0] - 1
    return math.atan2(x[0, 1] - x[last, 1], x[0, 0] - x[last, 0])


@kernel(inline="always")
def wrapped(angle: float) -> float:
    """rad, ``angle`` wrapped into (-pi, pi]."""
    return angle - 2.0 * math.pi * math.floor((angle + math.pi) / (2.0 * math.pi)) \
        if not -math.pi < angle <= math.pi else angle


@kernel(inline="always")
def steer_offset_into(t: float, x: np.ndarray, wave: BendingWave, b: int) -> float:
    """rad, the heading controller's offset of chain ``b`` (positions x (N, 2)) at time ``t``:
    ``clip(gain * (target - heading), +-limit)``; after the settle time it notes the largest
    heading error."""
    error = wrapped(wave.steer_target - heading_of(x))
    if t >= wave.settle_time:
        wave.heading_error_max[b] = max(wave.heading_error_max[b], abs(error))
    return min(max(wave.steer_gain * error, -wave.steer_limit), wave.steer_limit)


@kernel
def planar_control_into(t: float, x: np.ndarray, v: np.ndarray, schedule: Schedule,
                        wave: BendingWave, tracker: Tracker, signals: PlanarSignals,
                        dt: float, controlled: bool, read: bool) -> None:
    """The references and actuator outputs at time ``t`` and, with the controller, k advanced
    by dt; the readings (link lengths, bending angles, ||e||) are taken where the controller
    needs them or ``read`` asks for them (a sample).

    Along the body the wave's phase ``omega t - K s_i`` (``s_i = i / (N-1)``) falls by
    ``K / (N-1)`` per joint: its sine and cosine are turned joint by joint
    (:attr:`BendingWave.turn`) instead of evaluated anew.
    """
    l0 = schedule.rest_length
    tracks = wave.gait != MUSCLE_TORQUE  # the gait has references the errors are taken of
    if wave.gait == RECTILINEAR:
        wave_reference_into(t, schedule.interval_start, schedule.frequency,
                            schedule.displacement, schedule.moving, schedule.stroke, l0,
                            signals.length_ref, signals.length_ref_rate)
    kappa = tracker.kappa
    turn_cos, turn_sin = wave.turn[0], wave.turn[1]
    ramp = min(1.0, t / wave.ramp_up)
    for b in range(x.shape[0]):
        offset, offset_torque = wave.offset, wave.offset_torque
        if wave.steers:
            steer = steer_offset_into(t, x[b], wave, b)
            offset = wave.offset + steer
            offset_torque = wave.offset_torque + wave.steer_torque * steer
        links = signals.links[b]
        if controlled or read:
            link_frames_into(x[b], v[b], links)
        squares = 0.0
        gain = tracker.gain[b]
        for j in range(x.shape[1] - 1):
            if controlled or read:
                signals.length[b, j] = links[j, 2]
            if (controlled or read) and tracks:
                error = links[j, 2] - signals.length_ref[b, j]
                squares += error * error
            if controlled:
                rate = (v[b, j, 0] - v[b, j + 1, 0]) * links[j, 0] \
                    + (v[b, j, 1] - v[b, j + 1, 1]) * links[j, 1]
                signals.axial_force[b, j] = _clip(
                    control_law(gain, error, rate - signals.length_ref_rate[b, j], kappa),
                    tracker.saturation)
        phase = wave.omega * t - wave.wave_number * wave.arc[0]
        sin, cos = math.sin(phase), math.cos(phase)
        for i in range(1, x.shape[1] - 1):
            if i > 1:  # the phase of joint i from joint i-1's: minus K / (N-1)
                sin, cos = sin * turn_cos - cos * turn_sin, cos * turn_cos + sin * turn_sin
            angle, angle_rate = 0.0, 0.0
            if controlled or read:
                angle, angle_rate = joint_angle(links, i)
                signals.angle[b, i - 1] = angle
            if wave.gait == MUSCLE_TORQUE:
                signals.angle_ref[b, i - 1] = offset
                signals.bending_torque[b, i - 1] = -(ramp * wave.torque_profile[i - 1] * sin) \
                    + offset_torque
                continue
            if wave.gait == SERPENOID:  # its amplitude ramps up as the muscle torques do
                reference = ramp * wave.amplitude * sin + offset
                reference_rate = ramp * wave.amplitude * wave.omega * cos
                if t < wave.ramp_up:
                    reference_rate += wave.amplitude * sin / wave.ramp_up
            else:
                reference, reference_rate = offset, 0.0
            signals.angle_ref[b, i - 1] = reference
            error = l0 * (angle - reference)
            if controlled or read:
                squares += error * error
            if controlled:
                signals.bending_torque[b, i - 1] = _clip(
                    l0 * control_law(gain, error, l0 * (angle_rate - reference_rate), kappa),
                    wave.torque_limit)
        if controlled or read:
            signals.error_norm[b] = math.sqrt(squares)
    if controlled:
        gain_rate_into(t, signals.error_norm, tracker.gain, tracker.entered, tracker.inside,
                       tracker.lam, tracker.gamma, tracker.sigma, tracker.t_d, tracker.rate)
        for b in range(x.shape[0]):
            tracker.gain[b] += dt * tracker.rate[b]


@kernel
def planar_sample_into(t: float, steps: int, x: np.ndarray, v: np.ndarray,
                       ground_force: np.ndarray, state: LoopState, maxima: Maxima,
                       samples: PlanarSamples) -> bool:
    """Record (with ``samples.record``: the readings taken at ``t``, without advancing k) and
    check the state after ``steps`` steps; True when the columns are full or the check failed
    (a state, force or gain that is not finite, or a gain past ``samples.gain_limit``)."""
    tracker, signals = state.tracker, state.signals
    if samples.record:
        planar_control_into(t, x, v, state.schedule, state.bending, tracker, signals, 0.0,
                            False, True)
        record_row_into(t, ((x, samples.x), (v, samples.v),
                            (signals.length, samples.link_length),
                            (signals.angle, samples.bending_angle),
                            (signals.angle_ref, samples.bending_angle_ref),
                            (signals.axial_force, samples.axial_force),
                            (signals.bending_torque, samples.bending_torque),
                            (ground_force, samples.ground_force), (tracker.gain, samples.gain),
                            (signals.error_norm, samples.error_norm),
                            (signals.length_ref, samples.link_length_ref),
                            (samples.gait_a_now, samples.gait_a),
                            (state.schedule.frequency, samples.frequency),
                            (samples.slope_deg_now, samples.slope_deg)), samples)
    if not (all_finite(x) and all_finite(v) and all_finite(tracker.gain)
            and all_finite(signals.axial_force) and all_finite(signals.bending_torque)
            and all_finite(ground_force)):
        return True
    if longest_link_of(x)[2] > samples.longest_link:
        return True
    return checked_into(t, steps, x, tracker.gain, maxima, samples)


@kernel(inline="always")
def planar_loads_into(ground_force: np.ndarray, signals: PlanarSignals, dt: float,
                      loads: Loads) -> None:
    """The running interval's loads: the largest ground force on any point (its magnitude)
    and each link's axial force, its peak |u_j| and integral."""
    for b in range(ground_force.shape[0]):
        for i in range(ground_force.shape[1]):
            fx, fy = ground_force[b, i, 0], ground_force[b, i, 1]
            loads.spike_peak[b] = max(loads.spike_peak[b], math.sqrt(fx * fx + fy * fy))
        for j in range(signals.axial_force.shape[1]):
            u = signals.axial_force[b, j]
            loads.actuator_peak[b, j] = max(loads.actuator_peak[b, j], abs(u))
            loads.actuator_integral[b, j] += u * dt
        loads.interval_time[b] += dt


@kernel(inline="always")
def planar_maxima_into(ground_force: np.ndarray, signals: PlanarSignals, gain: np.ndarray,
                       maxima: Maxima) -> None:
    """The largest ground force per point (its magnitude), |u_j| per link, |tau_i| per joint
    and k per chain, in place."""
    for b in range(ground_force.shape[0]):
        for i in range(ground_force.shape[1]):  # the magnitude only where it is a new largest
            fx, fy = ground_force[b, i, 0], ground_force[b, i, 1]
            squared = fx * fx + fy * fy
            largest = maxima.spike_force[b, i]
            if squared > largest * largest:
                maxima.spike_force[b, i] = math.sqrt(squared)
        for j in range(signals.axial_force.shape[1]):
            maxima.actuator_force[b, j] = max(maxima.actuator_force[b, j],
                                              abs(signals.axial_force[b, j]))
        for i in range(signals.bending_torque.shape[1]):
            maxima.bending_torque[b, i] = max(maxima.bending_torque[b, i],
                                              abs(signals.bending_torque[b, i]))
        maxima.gain[b] = max(maxima.gain[b], gain[b])


@kernel(inline="always")
def planar_slip_into(x: np.ndarray, slip: Slip) -> None:
    """The running maximum of each point's uphill coordinate x_i[0] and the drop below it."""
    for b in range(x.shape[0]):
        for i in range(x.shape[1]):
            peak = max(slip.peak_position[b, i], x[b, i, 0])
            slip.peak_position[b, i] = peak
            slip.backward_slip[b, i] = max(slip.backward_slip[b, i], peak - x[b, i, 0])


def planar_controlled(scenario: Scenario) -> bool:
    """Whether the tracker sets a planar scenario's actuators: the controller is on and the
    gait has references to track (else the muscle torques, or the caller, set them)."""
    return bool(scenario.controller.enabled and scenario.gait.reference != "muscle_torque")


def straight_positions(scenario: Scenario, batch: int = 1) -> np.ndarray:
    """m, the planar chains at rest and straight, the head at the origin, heading
    ``worm.heading_deg`` against the fall line (+x; 0 by default) (B, N, 2)."""
    worm = scenario.worm
    x = np.zeros((batch, worm.n, 2))
    behind = -worm.rest_length * np.arange(worm.n)
    if worm.heading_deg == 0.0:  # exactly along +x, y = +0 (the line worm's positions)
        x[:, :, 0] = behind
    else:
        heading = math.radians(worm.heading_deg)
        x[:, :, 0] = behind * math.cos(heading)
        x[:, :, 1] = behind * math.sin(heading)
    return x


class PlanarBody:
    """The planar body's set-up for :class:`mjworm.core.loop.ClosedLoop`."""

    name = "planar"
    bends = True
    own_keys = ("worm.bending_stiffness", "worm.bending_damping", "gait.wave_length",
                "gait.bending_amplitude", "gait.bending_offset", "gait.torque_coefficients",
                "gait.torque_scale", "gait.ramp_up_periods", "ground.mu_lateral",
                "ground.mu_static_lateral", "ground.friction_set", "worm.heading_deg",
                "steering.enabled", "steering.heading_deg", "steering.gain",
                "steering.max_offset", "steering.settle_periods")
    min_points = 3
    lacks = {"ranking": "the ranking weighs the line worm's spike and actuator loads "
                        '(eq. 8-9); it needs worm.body = "line"'}

    def check(self, scenario: Scenario) -> None:
        """What a planar body asks of the other sections (docs/planar.md)."""
        ground = scenario.ground
        if ground.mu_lateral is None:
            raise ParameterError("ground.mu_lateral", None,
                                 "a planar body needs the coefficient across its axis (on "
                                 "spikes too: they hold it only against sliding backward)")
        if ground.solver != "exact":
            raise ParameterError("ground.solver", ground.solver,
                                 'a planar body has the exact ground law only')
        if ground.model == "spikes" and ground.friction_set != "ellipse":
            raise ParameterError("ground.friction_set", ground.friction_set,
                                 'is for ground.model = "coulomb"; on spikes the lateral '
                                 "friction is Coulomb's with mu_lateral (docs/planar.md)")
        if ground.model == "coulomb" and ground.friction_set != "box" and (
                ground.mu_forward <= 0 or ground.mu_lateral <= 0):
            key = "mu_forward" if ground.mu_forward <= 0 else "mu_lateral"
            raise ParameterError(f"ground.{key}", getattr(ground, key),
                                 f'must be > 0 with ground.friction_set = '
                                 f'"{ground.friction_set}" (a frictionless direction needs '
                                 'friction_set = "box")')
        if scenario.gait.reference not in PLANAR_REFERENCES:
            raise ParameterError("gait.reference", scenario.gait.reference,
                                 "a planar body's gaits are "
                                 + ", ".join(f'"{r}"' for r in PLANAR_REFERENCES))
        if scenario.gait.reference != "wave" and scenario.gait.frequency == FREQUENCY_MAX:
            raise ParameterError("gait.frequency", scenario.gait.frequency,
                                 f'gait.reference = "{scenario.gait.reference}" needs a '
                                 'frequency in Hz, not "max"')
        if scenario.integration.scheme != "explicit":
            raise ParameterError("integration.scheme", scenario.integration.scheme,
                                 'a planar body has the explicit scheme only: set '
                                 'integration.scheme = "explicit" (and a dt of about 1e-4 s)')
        if scenario.transition.enabled and scenario.gait.reference != "wave":
            raise ParameterError("gait.reference", scenario.gait.reference,
                                 "the gait transition shifts the rest-move wave's gaits: it "
                                 'needs gait.reference = "wave"')
        if scenario.spikes.mode != "exact":
            raise ParameterError("spikes.mode", scenario.spikes.mode,
                                 "a planar body has the exact ground law only")
        refuse_other_bodies_keys(scenario)

    def check_step(self, scenario: Scenario) -> None:
        """``dt`` against :func:`planar_stable_dt`, the fastest mode's bound with its dampers."""
        worm = scenario.worm
        limit, omega, rate = planar_stable_dt(worm)
        if scenario.integration.dt >= limit:
            raise ParameterError(
                "integration.dt", scenario.integration.dt,
                f"too large for the planar chain: its fastest mode (omega = {omega:.4g} rad/s, "
                f"from worm.stiffness, worm.bending_stiffness and worm.mass, damped at "
                f"{rate:.4g} 1/s by worm.damping and worm.bending_damping) needs dt < "
                f"{limit:.3g} s")

    def validation_mode(self, scenario: Scenario) -> str:
        """"planar": one ground law on both engines (mjworm.studies.validate's tolerances)."""
        return "planar"

    def initial_positions(self, scenario: Scenario, batch: int) -> np.ndarray:
        """:func:`straight_positions`."""
        return straight_positions(scenario, batch)

    def uphill_positions(self, x: np.ndarray) -> np.ndarray:
        """m, each point's coordinate up the ramp (the plane's x)."""
        return x[..., 0]

    def link_forces(self, signals: tuple) -> np.ndarray:
        """N, ``signals.axial_force``."""
        return signals.axial_force

    def course_positions(self, scenario: Scenario, x: np.ndarray) -> np.ndarray:
        """m, each point's coordinate along the course: the steering's target (or the first
        heading), the uphill coordinate itself straight up the slope."""
        worm, steering = scenario.worm, scenario.steering
        course = steering.target_rad(worm) if steering.enabled else math.radians(
            worm.heading_deg)
        if course == 0.0:
            return x[..., 0]
        return x[..., 0] * math.cos(course) + x[..., 1] * math.sin(course)

    def controlled(self, scenario: Scenario) -> bool:
        """:func:`planar_controlled`."""
        return planar_controlled(scenario)

    def ends_intervals(self, scenario: Scenario, controlled: bool) -> bool:
        """The rectilinear gait's intervals end in the loop."""
        return PLANAR_GAIT_CODES[scenario.gait.reference] == RECTILINEAR

    def slope_terms(self, slope_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """math's sin and cos of each chain's slope."""
        return (np.array([math.sin(a) for a in slope_rad]),
                np.array([math.cos(a) for a in slope_rad]))

    def new_signals(self, scenario: Scenario, batch: int) -> PlanarSignals:
        """Every link at rest length and straight, no force or torque."""
        worm = scenario.worm
        links, joints = worm.n - 1, worm.n - 2
        return PlanarSignals(
            length=np.full((batch, links), worm.rest_length),
            length_ref=np.full((batch, links), worm.rest_length),
            length_ref_rate=np.zeros((batch, links)), angle=np.zeros((batch, joints)),
            angle_ref=np.zeros((batch, joints)), error_norm=np.zeros(batch),
            axial_force=np.zeros((batch, links)), bending_torque=np.zeros((batch, joints)),
            links=np.zeros((batch, links, 4)))

    def new_bending(self, scenario: Scenario, frequency: float, batch: int = 1
                    ) -> BendingWave:
        """The gait's bending wave at ``frequency`` (Hz), with the heading controller's state
        for ``batch`` chains."""
        worm, gait, steering = scenario.worm, scenario.gait, scenario.steering
        n, code = worm.n, PLANAR_GAIT_CODES[gait.reference]
        arc = arc_coordinates(n)
        profile = np.zeros(n - 2)
        if code == MUSCLE_TORQUE:
            profile = gait.torque_scale * muscle_torque_profile(gait.torque_coefficients, arc)
        return BendingWave(
            gait=code, omega=2.0 * math.pi * frequency,
            wave_number=2.0 * math.pi / gait.wave_length, amplitude=float(gait.bending_amplitude),
            offset=float(gait.bending_offset), arc=arc, torque_profile=profile,
            ramp_up=gait.ramp_up_periods / frequency,
            offset_torque=-worm.bending_stiffness * float(gait.bending_offset),
            turn=np.array([math.cos(2.0 * math.pi / gait.wave_length / (n - 1)),
                           math.sin(2.0 * math.pi / gait.wave_length / (n - 1))]),
            torque_limit=scenario.transition.actuator_saturation * worm.rest_length,
            steers=bool(steering.enabled), steer_target=steering.target_rad(worm),
            steer_gain=float(steering.gain), steer_limit=float(steering.max_offset),
            steer_torque=-worm.bending_stiffness,
            settle_time=steering.settle_periods / frequency,
            heading_error_max=np.zeros(batch))

    def sample_shapes(self, batch: int, n: int) -> dict[str, tuple[tuple[int, ...], type]]:
        """Each of :data:`PLANAR_SAMPLE_FIELDS`' shape per sample and dtype (int64 for
        gait_a, float64 else)."""
        shapes = {"t": (), "x": (batch, n, 2), "v": (batch, n, 2),
                  "link_length": (batch, n - 1), "bending_angle": (batch, n - 2),
                  "bending_angle_ref": (batch, n - 2), "axial_force": (batch, n - 1),
                  "bending_torque": (batch, n - 2), "ground_force": (batch, n, 2),
                  "gain": (batch,), "error_norm": (batch,), "link_length_ref": (batch, n - 1),
                  "gait_a": (batch,), "frequency": (batch,), "slope_deg": (batch,)}
        return {name: (shape, np.int64 if name == "gait_a" else np.float64)
                for name, shape in shapes.items()}

    def new_samples(self, loop: ClosedLoop, columns: dict[str, np.ndarray],
                    count: np.ndarray, *, gain_limit: float, record: bool,
                    check: bool = True) -> PlanarSamples:
        """:class:`PlanarSamples` over ``columns`` (empty ones where missing)."""
        b, n = loop.batch, loop.n
        arrays = {name: columns.get(name, np.zeros((0, *shape), dtype))
                  for name, (shape, dtype) in self.sample_shapes(b, n).items()}
        return PlanarSamples(
            **arrays, count=count, gait_a_now=loop.current_gait_a,
            slope_deg_now=loop.slope_deg, record=bool(record), check=bool(check),
            gain_limit=float(gain_limit),
            longest_link=RUNAWAY_STRETCH * loop.scenario.worm.rest_length, checked_t=np.zeros(1),
            checked_steps=np.full(1, -1, dtype=np.int64), checked_x=np.zeros((b, n, 2)),
            checked_gain=np.zeros(b), checked_maxima=loop.new_maxima())


    def gain_limit(self, scenario: Scenario) -> float:
        """N/m, :func:`planar_max_gain` where the tracker acts; no limit otherwise."""
        return planar_max_gain(scenario) if planar_controlled(scenario) else math.inf

    def gain_advice(self, scenario: Scenario, gain: float) -> str:
        """What to do about a gain past :meth:`gain_limit`."""
        return ("the explicit planar step's limit (mjworm.core.bodies.planar.planar_max_gain); "
                "take a smaller integration.dt or controller.kappa")

    def checked_quantities(self, physics: Any, loop: ClosedLoop
                           ) -> tuple[tuple[str, str, np.ndarray], ...]:
        """(name, part, values) of what must stay finite: part names the index after the worm."""
        signals = loop.signals
        return (("position x", "point", physics.x), ("velocity v", "point", physics.v),
                ("axial force u", "link", signals.axial_force),
                ("bending torque tau", "joint", signals.bending_torque),
                ("gain k", "", loop.gain), ("ground force", "point", physics.ground_force))

    def runaway(self, scenario: Scenario, physics: Any) -> str:
        """A torn chain ('' if none): a link past :data:`RUNAWAY_STRETCH` times its rest
        length."""
        worm, row, longest = longest_link_of(physics.x)
        l0 = scenario.worm.rest_length
        if longest <= RUNAWAY_STRETCH * l0:
            return ""
        where = f" of chain {worm}" if physics.x.shape[0] > 1 else ""
        return (f"link {row + 1}{where} is {longest:.4g} m long, {longest / l0:.3g} x its rest "
                f"length worm.rest_length = {l0:g} m (the chain tore: more than "
                f"{RUNAWAY_STRETCH:g} x)")

    def marks(self, scenario: Scenario, loop: ClosedLoop) -> tuple[int, ...]:
        """The steps of the speed window's ends (:func:`mjworm.core.geometry.speed_window`),
        where the runner keeps the positions for the summary's speeds."""
        window = speed_window(scenario.duration, float(loop.start_frequencies[0]))
        return tuple(round(bound / loop.dt) for bound in window)

    def summary(self, scenario: Scenario, loop: ClosedLoop, worm: int, t: float,
                x: np.ndarray, gain: np.ndarray, maxima: Any,
                marked: dict[int, np.ndarray]) -> dict[str, Any]:
        """The planar chain's summary.json fields at time ``t`` (positions x (B, N, 2), gains
        and maxima there); its speeds from the positions ``marked`` at the window's ends."""
        x0 = loop.initial_positions()[worm]
        xw = x[worm]
        forward, left = heading_frame(x0)
        com = centre_of_mass(xw) - centre_of_mass(x0)
        marks = self.marks(scenario, loop)
        window = speed_window(scenario.duration, float(loop.start_frequencies[worm]))
        if all(m in marked for m in marks):
            speeds = speeds_between(*window, centre_of_mass(marked[marks[0]][worm]),
                                    centre_of_mass(marked[marks[1]][worm]), x0)
        else:  # stopped before the window's end
            speeds = speeds_between(window[0], window[0], x0[0], x0[0], x0)
        summary: dict[str, Any] = {
            "body": "planar",
            "t_end": float(t),
            "head_distance": float((xw[0] - x0[0]) @ forward),
            "mean_distance": float(com @ forward),
            "lateral_distance": float(com @ left),
        }
        summary.update(speeds)
        summary.update(_course_fields(scenario, loop, worm, x0, xw, window,
                                      [marked.get(m) for m in marks]))
        summary.update({
            "max_abs_actuator_force": float(np.max(maxima.actuator_force[worm])),
            "max_abs_bending_torque": float(np.max(maxima.bending_torque[worm])),
            "gain_final": float(gain[worm]),
            "gain_max": float(maxima.gain[worm]),
            **ground_and_gait_fields(loop, worm, t, maxima),
        })
        return summary


def _course_fields(scenario: Scenario, loop: ClosedLoop, worm: int, x0: np.ndarray,
                   xw: np.ndarray, window: tuple[float, float], at_window: list
                   ) -> dict[str, Any]:
    """The summary's heading (deg, against the fall line, at the start and now) and, with the
    heading controller, its course: the target, the largest heading error after settling,
    the centre of mass's drift across the course (m, to the left) and its speeds along and
    across it over the speed window (m/s; NaN when the run ended before the window)."""
    heading = heading_of.py_func  # the kernel's arithmetic, without compiling it for Python
    fields: dict[str, Any] = {"heading_start_deg": math.degrees(heading(x0)),
                              "heading_end_deg": math.degrees(heading(xw))}
    steering = scenario.steering
    course: dict[str, Any] = dict.fromkeys(("course_deg", "heading_error_max_deg",
                                            "course_drift", "course_speed",
                                            "course_drift_speed"))
    if steering.enabled:
        target = steering.target_rad(scenario.worm)
        along = np.array([math.cos(target), math.sin(target)])
        across = np.array([-along[1], along[0]])
        course["course_deg"] = math.degrees(target)
        course["heading_error_max_deg"] = math.degrees(
            float(loop.bending.heading_error_max[worm]))
        course["course_drift"] = float((centre_of_mass(xw) - centre_of_mass(x0)) @ across)
        course["course_speed"] = course["course_drift_speed"] = math.nan
        if all(x is not None for x in at_window) and window[1] > window[0]:
            moved = centre_of_mass(at_window[1][worm]) - centre_of_mass(at_window[0][worm])
            course["course_speed"] = float(moved @ along / (window[1] - window[0]))
            course["course_drift_speed"] = float(moved @ across / (window[1] - window[0]))
    return {**fields, **course}


def planar_stable_dt(worm: Any) -> tuple[float, float, float]:
    """(s, rad/s, 1/s): the largest stable step of the chain's fastest mode under symplectic
    Euler, with that mode's angular frequency ``omega`` and damping rate ``gamma``.

    The mode ``x'' + gamma x' + omega^2 x = 0`` steps stably while ``omega^2 dt^2 + 2 gamma dt
    < 4`` (and ``gamma dt < 2``, which follows), that is ``dt < (sqrt(gamma^2 + 4 omega^2) -
    gamma) / omega^2``: ``2 / omega`` undamped. The chain's highest modes bound both terms:
    ``omega^2 = 4 c / m + 16 k_b / (m l0^2)`` and ``gamma = 4 d / m + 16 d_b / (m l0^2)`` (the
    links' and the joints' springs and dampers, docs/planar.md)."""
    m, l0 = worm.mass, worm.rest_length
    omega_squared = 4.0 * worm.stiffness / m + 16.0 * worm.bending_stiffness / (m * l0 * l0)
    rate = 4.0 * worm.damping / m + 16.0 * worm.bending_damping / (m * l0 * l0)
    limit = (math.sqrt(rate * rate + 4.0 * omega_squared) - rate) / omega_squared
    return limit, math.sqrt(omega_squared), rate


def planar_max_gain(scenario: Scenario) -> float:
    """N/m, the largest gain k at which the planar chain's explicit step stays stable: the
    bending joints' fastest mode with the controller's stiffness ``k l0^2`` added
    (``16 (k_b + k l0^2) / (m l0^2) < (2 / dt)^2``), the links' with ``k`` added
    (``4 (c + k) / m < (2 / dt)^2``) and the controller's damping ``k kappa`` (``16 k kappa / m
    < 2 / dt``)."""
    worm, dt = scenario.worm, scenario.integration.dt
    l0, m = worm.rest_length, worm.mass
    bending = m / (4.0 * dt * dt) - worm.bending_stiffness / (l0 * l0)
    axial = m / (dt * dt) - worm.stiffness
    damping = m / (8.0 * dt * scenario.controller.kappa)
    return max(0.0, min(bending, axial, damping))


def planar_frequency(scenario: Scenario) -> float:
    """Hz, the frequency of a planar scenario's gait: its bending wave's, or the rest-move
    wave's at the start."""
    if PLANAR_GAIT_CODES[scenario.gait.reference] == RECTILINEAR:
        return start_frequency(scenario, scenario_gait(scenario))
    return float(scenario.gait.frequency)


PLANAR = register_body(PlanarBody())


@body_part("control_into", readings_are(PlanarSignals, 3, in_state=True))
def _planar_control(t, x, v, state, settings):
    planar_control_into(t, x, v, state.schedule, state.bending, state.tracker, state.signals,
                        settings.dt, settings.controlled, False)


# compiled apart, called once a step: inlined, the snake's ODE loop ran about 20 % slower
@body_part("physics_step", readings_are(PlanarSignals, 1), inline="never")
def _planar_body_step(physics_state, signals, terrain, ground_force):
    return planar_physics_step(physics_state, signals.axial_force, signals.bending_torque,
                               terrain.sin_slope, terrain.cos_slope, ground_force)


@body_part("loads_into", readings_are(PlanarSignals, 1))
def _planar_loads(ground_force, signals, dt, loads):
    planar_loads_into(ground_force, signals, dt, loads)


@body_part("maxima_into", readings_are(PlanarSignals, 1))
def _planar_maxima(ground_force, signals, gain, maxima):
    planar_maxima_into(ground_force, signals, gain, maxima)


@body_part("slip_into", positions_are(3))
def _planar_slip(x, slip):
    planar_slip_into(x, slip)


@body_part("mean_advance", positions_are(3))
def _planar_mean_advance(x, worm):
    return mean_of(x[worm, :, 0])


@body_part("sample_into", readings_are(PlanarSignals, 5, in_state=True))
def _planar_sample(t, steps, x, v, ground_force, state, maxima, samples):
    return planar_sample_into(t, steps, x, v, ground_force, state, maxima, samples)
