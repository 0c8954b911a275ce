"""The planar body's closed loop: references, the adaptive lambda-tracker on link lengths and
bending angles, one physics step of the engine, and the record samples, compiled.

One step is, for a batch of planar chains: end the rest-move intervals that are over (the
rectilinear gait), the references (:mod:`mjworm.core.gait` for the link lengths,
:mod:`mjworm.core.planar_gait` for the bending angles or torques), the control law and the
gain of eq. 5 (:mod:`mjworm.core.controller`, the line worm's), one engine step
(:func:`planar_physics_step`, registered by each engine for its state type) and, every
``record_every`` steps, a sample. The law, the gait generator and the gain are the line worm's
own functions; this loop only adds the bending half (docs/planar.md).

**The tracker on a planar body.** The error vector stacks the link lengths' errors
``e_j = |l_j| - l_ref,j`` (m) and the bending angles' errors scaled to a length,
``l0 (theta_i - theta_ref,i)`` (m, the arc the angle error makes over one link), so that one
norm ``||e||`` drives one gain ``k`` (eq. 5 as printed, with its tube ``lambda``). The axial
actuators give ``u_j = k (e_j + kappa e_j')`` (N, a tension), the bending actuators
``tau_i = l0 k (l0 (e_theta + kappa e_theta'))`` (N m, a moment that bends the joint back),
each clipped at the actuators' saturation (``tau`` at ``l0`` times the force limit). Without
the controller (``controller.enabled = false``) or with the open-loop muscle torques, ``u = 0``
and ``tau`` is the gait's own torque.

This module imports no MuJoCo.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from mjworm.core.controller import LambdaTracker, control_law, gain_rate_into
from mjworm.core.gait import WaveSchedule, close_interval_into, interval_ended, wave_reference_into
from mjworm.core.kernel import copy_into, kernel
from mjworm.core.loop import (
    Schedule,
    StopReason,
    Tracker,
    all_finite,
    scenario_gait,
    start_frequency,
)
from mjworm.core.params import Scenario
from mjworm.core.planar_body import joint_angle, link_frames_into
from mjworm.core.planar_gait import (
    MUSCLE_TORQUE,
    PLANAR_GAIT_CODES,
    RECTILINEAR,
    SERPENOID,
    arc_coordinates,
    muscle_torque_profile,
)
from mjworm.errors import SimulationDiverged

_END, _RECORD, _FAULT = int(StopReason.END), int(StopReason.RECORD), int(StopReason.FAULT)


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
    count: np.ndarray  # rows written, (1,) int


#: The columns of :class:`PlanarSamples`: the fields of a planar run's trajectory, in order.
PLANAR_SAMPLE_FIELDS = ("t", "x", "v", "link_length", "bending_angle", "bending_angle_ref",
                        "axial_force", "bending_torque", "ground_force", "gain", "error_norm")


class PlanarSettings(NamedTuple):
    """How :func:`planar_loop_run` steps."""

    dt: float  # s
    record_every: int  # sample after every step that is a multiple of this (0: never)
    controlled: bool  # the tracker sets u and tau (else the gait's open-loop torques)
    rest_length: float  # m, l0
    torque_limit: float  # N m, |tau| is clipped to this (inf: none)


def planar_physics_step(state: tuple, axial_force: np.ndarray, bending_torque: np.ndarray,
                        sin_slope: float, cos_slope: float, ground_force: np.ndarray) -> bool:
    """Advance a planar engine one step, compiled; False on a fault.

    A generic function like :func:`mjworm.core.loop.physics_step`: each engine registers its
    implementation for its state type with ``numba.extending.overload``. It advances the
    positions and velocities (B, N, 2) in place under the actuator forces (B, N-1, tensions)
    and torques (B, N-2) and writes each point's ground force (B, N, 2).
    """
    raise NotImplementedError("planar_physics_step runs compiled, inside planar_loop_run")


@kernel
def planar_physics_step_once(state: tuple, axial_force: np.ndarray,
                             bending_torque: np.ndarray, sin_slope: float, cos_slope: float,
                             ground_force: np.ndarray) -> bool:
    """:func:`planar_physics_step` called from Python: one engine step outside the loop."""
    return planar_physics_step(state, axial_force, bending_torque, sin_slope, cos_slope,
                               ground_force)


@kernel(inline="always")
def _clip(value: float, limit: float) -> float:
    return min(max(value, -limit), limit)


@kernel(inline="always")
def planar_control_into(t: float, x: np.ndarray, v: np.ndarray, schedule: Schedule,
                        wave: BendingWave, tracker: Tracker, signals: PlanarSignals,
                        settings: PlanarSettings, controlled: bool, read: bool) -> None:
    """The references and actuator outputs at time ``t`` and, with the controller, k advanced
    by dt; the readings (link lengths, bending angles, ||e||) are taken where the controller
    needs them or ``read`` asks for them (a sample).

    Along the body the wave's phase ``omega t - K s_i`` (``s_i = i / (N-1)``) falls by
    ``K / (N-1)`` per joint: its sine and cosine are turned joint by joint
    (:attr:`BendingWave.turn`) instead of evaluated anew.
    """
    l0 = settings.rest_length
    tracks = wave.gait != MUSCLE_TORQUE  # the gait has references the errors are taken of
    if wave.gait == RECTILINEAR:
        wave_reference_into(t, schedule.interval_start, schedule.frequency,
                            schedule.displacement, schedule.moving, schedule.stroke, l0,
                            signals.length_ref, signals.length_ref_rate)
    kappa = tracker.kappa
    turn_cos, turn_sin = wave.turn[0], wave.turn[1]
    ramp = min(1.0, t / wave.ramp_up)
    for b in range(x.shape[0]):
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
                signals.angle_ref[b, i - 1] = wave.offset
                signals.bending_torque[b, i - 1] = -(ramp * wave.torque_profile[i - 1] * sin) \
                    + wave.offset_torque
                continue
            if wave.gait == SERPENOID:  # its amplitude ramps up as the muscle torques do
                reference = ramp * wave.amplitude * sin + wave.offset
                reference_rate = ramp * wave.amplitude * wave.omega * cos
                if t < wave.ramp_up:
                    reference_rate += wave.amplitude * sin / wave.ramp_up
            else:
                reference, reference_rate = wave.offset, 0.0
            signals.angle_ref[b, i - 1] = reference
            error = l0 * (angle - reference)
            if controlled or read:
                squares += error * error
            if controlled:
                signals.bending_torque[b, i - 1] = _clip(
                    l0 * control_law(gain, error, l0 * (angle_rate - reference_rate), kappa),
                    settings.torque_limit)
        if controlled or read:
            signals.error_norm[b] = math.sqrt(squares)
    if controlled:
        gain_rate_into(t, signals.error_norm, tracker.gain, tracker.entered, tracker.inside,
                       tracker.lam, tracker.gamma, tracker.sigma, tracker.t_d, tracker.rate)
        for b in range(x.shape[0]):
            tracker.gain[b] += settings.dt * tracker.rate[b]


@kernel(inline="always")
def planar_sample_into(t: float, x: np.ndarray, v: np.ndarray, ground_force: np.ndarray,
                       tracker: Tracker, signals: PlanarSignals, samples: PlanarSamples) -> bool:
    """Write one sample row (the signals as read at the sample's instant); True when the
    state is not finite or the columns are full."""
    row = samples.count[0]
    if row < samples.t.shape[0]:
        samples.t[row] = t
        copy_into(x, samples.x[row])
        copy_into(v, samples.v[row])
        copy_into(signals.length, samples.link_length[row])
        copy_into(signals.angle, samples.bending_angle[row])
        copy_into(signals.angle_ref, samples.bending_angle_ref[row])
        copy_into(signals.axial_force, samples.axial_force[row])
        copy_into(signals.bending_torque, samples.bending_torque[row])
        copy_into(ground_force, samples.ground_force[row])
        copy_into(tracker.gain, samples.gain[row])
        copy_into(signals.error_norm, samples.error_norm[row])
        samples.count[0] = row + 1
    if not (all_finite(x) and all_finite(v) and all_finite(tracker.gain)):
        return True
    return samples.count[0] == samples.t.shape[0]


@kernel(nogil=True)
def planar_loop_run(physics_state: tuple, x: np.ndarray, v: np.ndarray,
                    ground_force: np.ndarray, step: int, stop: int, settings: PlanarSettings,
                    schedule: Schedule, wave: BendingWave, tracker: Tracker,
                    signals: PlanarSignals, slope: np.ndarray,
                    samples: PlanarSamples) -> tuple[int, int]:
    """Steps ``step .. stop-1`` of the planar loop, compiled; returns (next step, reason).

    ``slope`` holds (sin, cos) of the ramp's slope. Returns :attr:`StopReason.RECORD` after
    a sample that found the state not finite or filled the columns.
    """
    n = x.shape[1]
    dt = settings.dt
    while step < stop:
        t = step * dt
        if wave.gait == RECTILINEAR:
            for b in range(x.shape[0]):
                while interval_ended(t, schedule.interval_start[b], schedule.frequency[b], n):
                    close_interval_into(b, schedule.interval_start, schedule.frequency,
                                        schedule.displacement, schedule.moving,
                                        schedule.interval, schedule.periods,
                                        schedule.moving_tables, schedule.stroke)
        planar_control_into(t, x, v, schedule, wave, tracker, signals, settings,
                            settings.controlled, False)
        ok = planar_physics_step(physics_state, signals.axial_force, signals.bending_torque,
                                 slope[0], slope[1], ground_force)
        step += 1
        if not ok:
            return step, _FAULT
        if settings.record_every > 0 and step % settings.record_every == 0:
            planar_control_into(step * dt, x, v, schedule, wave, tracker, signals, settings,
                                False, True)
            if planar_sample_into(step * dt, x, v, ground_force, tracker, signals, samples):
                return step, _RECORD
    return step, _END


class PlanarPhysics:
    """What a planar engine offers the loop (a protocol, for the type hints)."""

    x: np.ndarray  # m, (B, N, 2)
    v: np.ndarray  # m/s, (B, N, 2)
    ground_force: np.ndarray  # N, (B, N, 2)
    state: tuple

    def place(self, x0: np.ndarray) -> None:
        """Put every chain at rest at positions x0 (B, N, 2)."""
        ...

    def raise_fault(self, t: float) -> None:
        """Raise the error behind a faulty step at time ``t``."""
        ...


def planar_controlled(scenario: Scenario) -> bool:
    """Whether the tracker sets a planar scenario's actuators: the controller is on and the
    gait has references to track (else the muscle torques, or the caller, set them)."""
    return bool(scenario.controller.enabled and scenario.gait.reference != "muscle_torque")


def straight_positions(scenario: Scenario, batch: int = 1) -> np.ndarray:
    """m, the planar chains at rest and straight along +x, the head at x = 0 (B, N, 2)."""
    worm = scenario.worm
    x = np.zeros((batch, worm.n, 2))
    x[:, :, 0] = -worm.rest_length * np.arange(worm.n)
    return x


class PlanarLoop:
    """References, tracker and record buffers of ``batch`` planar chains of one scenario."""

    def __init__(self, scenario: Scenario, batch: int = 1) -> None:
        worm, gait = scenario.worm, scenario.gait
        if worm.body != "planar":
            raise ValueError(f"worm.body = {worm.body!r}: the planar loop needs \"planar\"")
        self.scenario = scenario
        self.n, self.batch, self.dt = worm.n, batch, scenario.integration.dt
        n, links, joints = worm.n, worm.n - 1, worm.n - 2
        code = PLANAR_GAIT_CODES[gait.reference]
        if code == RECTILINEAR:
            start = scenario_gait(scenario)
            frequency = start_frequency(scenario, start)
            reference = WaveSchedule([start] * batch, [frequency] * batch,
                                     epsilon=gait.epsilon, rest_length=worm.rest_length)
            self.schedule = Schedule(
                interval_start=reference.interval_start, frequency=reference.frequency,
                displacement=reference.displacement, moving=reference.moving,
                interval=reference.interval, periods=reference.periods,
                moving_tables=reference.moving_tables, stroke=reference.stroke,
                rest_length=reference.rest_length, sinusoid=False, phase=np.zeros(links))
        else:
            frequency = float(gait.frequency)
            self.schedule = Schedule(
                interval_start=np.zeros(batch), frequency=np.full(batch, frequency),
                displacement=np.zeros((batch, n)), moving=np.zeros((batch, n)),
                interval=np.zeros(batch, dtype=np.int64),
                periods=np.zeros(batch, dtype=np.int64), moving_tables=np.zeros((batch, n, n)),
                stroke=0.0, rest_length=worm.rest_length, sinusoid=False,
                phase=np.zeros(links))
        self.frequency = frequency
        arc = arc_coordinates(n)
        profile = np.zeros(joints)
        if code == MUSCLE_TORQUE:
            profile = gait.torque_scale * muscle_torque_profile(gait.torque_coefficients, arc)
        self.wave = BendingWave(
            gait=code, omega=2.0 * math.pi * frequency,
            wave_number=2.0 * math.pi / gait.wave_length, amplitude=float(gait.bending_amplitude),
            offset=float(gait.bending_offset), arc=arc, torque_profile=profile,
            ramp_up=gait.ramp_up_periods / frequency,
            offset_torque=-worm.bending_stiffness * float(gait.bending_offset),
            turn=np.array([math.cos(2.0 * math.pi / gait.wave_length / (n - 1)),
                           math.sin(2.0 * math.pi / gait.wave_length / (n - 1))]))
        cp = scenario.controller
        lt = LambdaTracker(cp, batch)
        saturation = scenario.transition.actuator_saturation
        self.tracker = Tracker(gain=lt.gain, entered=lt.entered, inside=lt.inside,
                               rate=np.zeros(batch), lam=cp.lam, kappa=cp.kappa,
                               gamma=cp.gamma, sigma=cp.sigma, t_d=cp.t_d,
                               saturation=saturation)
        self.controlled = planar_controlled(scenario)
        self.signals = PlanarSignals(
            length=np.full((batch, links), worm.rest_length),
            length_ref=np.full((batch, links), worm.rest_length),
            length_ref_rate=np.zeros((batch, links)), angle=np.zeros((batch, joints)),
            angle_ref=np.zeros((batch, joints)), error_norm=np.zeros(batch),
            axial_force=np.zeros((batch, links)), bending_torque=np.zeros((batch, joints)),
            links=np.zeros((batch, links, 4)))
        slope = math.radians(scenario.ramp.slope_deg)
        self.slope = np.array([math.sin(slope), math.cos(slope)])
        self._settings: dict[int, PlanarSettings] = {}

    def settings(self, record_every: int) -> PlanarSettings:
        """The loop's :class:`PlanarSettings` for a record interval (steps; 0: none)."""
        settings = self._settings.get(record_every)
        if settings is None:
            settings = self._settings[record_every] = PlanarSettings(
                dt=self.dt, record_every=int(record_every), controlled=self.controlled,
                rest_length=self.scenario.worm.rest_length,
                torque_limit=self.tracker.saturation * self.scenario.worm.rest_length)
        return settings

    def new_samples(self, rows: int) -> PlanarSamples:
        """Empty record columns for ``rows`` samples."""
        b, n = self.batch, self.n
        shapes = {"t": (rows,), "x": (rows, b, n, 2), "v": (rows, b, n, 2),
                  "link_length": (rows, b, n - 1), "bending_angle": (rows, b, n - 2),
                  "bending_angle_ref": (rows, b, n - 2), "axial_force": (rows, b, n - 1),
                  "bending_torque": (rows, b, n - 2), "ground_force": (rows, b, n, 2),
                  "gain": (rows, b), "error_norm": (rows, b)}
        return PlanarSamples(**{name: np.zeros(shape) for name, shape in shapes.items()},
                             count=np.zeros(1, dtype=np.int64))

    def advance(self, physics: PlanarPhysics, step: int, stop: int, record_every: int,
                samples: PlanarSamples) -> tuple[int, StopReason]:
        """Run steps ``step .. stop-1`` on ``physics``; returns (next step, reason).

        Two points that meet make a link of length 0, whose direction is undefined: that
        raises :class:`mjworm.errors.SimulationDiverged` (the state up to the last stretch
        is the caller's)."""
        try:
            step, reason = planar_loop_run(
                physics.state, physics.x, physics.v, physics.ground_force, int(step),
                int(stop), self.settings(record_every), self.schedule, self.wave,
                self.tracker, self.signals, self.slope, samples)
        except ZeroDivisionError:
            raise SimulationDiverged(step * self.dt, "the planar chain degenerated (two "
                                     "points met)") from None
        return step, StopReason(reason)

    def sample(self, t: float, physics: PlanarPhysics, samples: PlanarSamples) -> bool:
        """Take the readings at ``t`` (without advancing k) and write a sample row."""
        planar_control_into(float(t), physics.x, physics.v, self.schedule, self.wave,
                            self.tracker, self.signals, self.settings(0), False, True)
        return bool(planar_sample_into(float(t), physics.x, physics.v, physics.ground_force,
                                       self.tracker, self.signals, samples))
