"""The line body (``worm.body = "line"``): the paper's chain of N mass points along the ramp.

Its positions are (B, N) along the ramp, its readings :class:`mjworm.core.loop.Signals`, its
samples :class:`mjworm.core.loop.Samples`, and its compiled parts of a step those of the
paper's worm in :mod:`mjworm.core.loop` (the reference and controller of eq. 5-7, the spike or
friction loads of eq. 10-11), registered here for the closed loop's ``body_*`` calls.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from mjworm.core.loop import (
    ClosedLoop,
    NoBending,
    Signals,
    accumulate_loads_into,
    body_part,
    control_into,
    ground_and_gait_fields,
    mean_of,
    new_samples,
    physics_step,
    positions_are,
    readings_are,
    register_body,
    sample_into,
    sample_shapes,
    update_maxima_into,
    update_slip_into,
)
from mjworm.core.params import (
    Scenario,
    expected_gain,
    max_stable_dt,
    max_stable_gain,
    refuse_other_bodies_keys,
)
from mjworm.errors import ParameterError

#: The line body's references (the planar body's others are refused, naming them).
LINE_REFERENCES = ("wave", "sinusoid")


class LineBody:
    """The line body's set-up for :class:`mjworm.core.loop.ClosedLoop`."""

    name = "line"
    bends = False
    own_keys = ()  # every key it reads is read by the planar body too
    min_points = 2
    lacks: dict[str, str] = {}  # it runs every study

    def check(self, scenario: Scenario) -> None:
        """What the line body asks of the scenario's other sections: its references, no key
        of another body, and MuJoCo's own constraints outside the implicit scheme."""
        if scenario.gait.reference not in LINE_REFERENCES:
            raise ParameterError("gait.reference", scenario.gait.reference,
                                 'is a gait of the planar body (worm.body = "planar"); the '
                                 'line body has "wave" and "sinusoid"')
        refuse_other_bodies_keys(scenario)
        if scenario.integration.scheme == "implicit":
            # the implicit step solves the ground itself: MuJoCo's own constraints are outside
            fix = 'set integration.scheme = "explicit" and integration.dt = 2e-4 with it'
            if scenario.spikes.mode != "exact":
                raise ParameterError("spikes.mode", scenario.spikes.mode,
                                     "is MuJoCo's own constraint, outside the implicit "
                                     f'integration.scheme; {fix}')
            if scenario.ground.solver != "exact":
                raise ParameterError("ground.solver", scenario.ground.solver,
                                     "is MuJoCo's own contact, outside the implicit "
                                     f'integration.scheme; {fix}')

    def check_step(self, scenario: Scenario) -> None:
        """``dt`` against the stability bound of the scheme's step
        (:func:`mjworm.core.params.max_stable_dt`) at the gain the controller is expected to
        reach (:func:`mjworm.core.params.expected_gain`)."""
        dt = scenario.integration.dt
        scheme = scenario.integration.scheme
        gain = expected_gain(scenario)
        limit = max_stable_dt(scenario.worm, scenario.controller, gain, scheme)
        if dt >= limit and limit < 1e-6 * dt:  # no step anyone would take: blame the worm
            worm = scenario.worm
            bound = f"{limit:.3g} s" if limit > 0 else "a bound that underflows to 0 s"
            raise ParameterError(
                "worm.mass", worm.mass,
                f"too small against worm.stiffness = {worm.stiffness:g} N/m and worm.damping "
                f"= {worm.damping:g} N s/m (and the expected gain k = {gain:.3g} N/m): a "
                f"stable {scheme} step would need dt < {bound} (see "
                "mjworm.core.params.max_stable_dt)")
        if dt >= limit:
            raise ParameterError(
                "integration.dt", dt,
                f"too large for a stable run: the {scheme} step needs dt < {limit:.3g} s at "
                f"the expected gain k = {gain:.0f} N/m (see mjworm.core.params.max_stable_dt"
                + ('; integration.scheme = "implicit" takes far larger steps)'
                   if scheme == "explicit" else ")"))

    def validation_mode(self, scenario: Scenario) -> str:
        """How MuJoCo realises the ground (mjworm.studies.validate's tolerances): "contact"
        for its own contact friction, else the spike mode ("exact" or "ratchet")."""
        ground = scenario.ground
        if ground.model == "coulomb" and ground.solver == "contact":
            return "contact"
        return scenario.spikes.mode

    def initial_positions(self, scenario: Scenario, batch: int) -> np.ndarray:
        """m, x_i(0) = -i l0 for every worm, (B, N)."""
        x = -np.arange(scenario.worm.n) * scenario.worm.rest_length
        return np.tile(x, (batch, 1))

    def uphill_positions(self, x: np.ndarray) -> np.ndarray:
        """m, the positions themselves: the line runs up the ramp."""
        return x

    def link_forces(self, signals: tuple) -> np.ndarray:
        """N, ``signals.actuator_force``."""
        return signals.actuator_force

    def course_positions(self, scenario: Scenario, x: np.ndarray) -> np.ndarray:
        """m, the positions themselves: the course runs up the ramp."""
        return x

    def controlled(self, scenario: Scenario) -> bool:
        """The controller is on (``controller.enabled``); else u is held as the caller sets it."""
        return bool(scenario.controller.enabled)

    def ends_intervals(self, scenario: Scenario, controlled: bool) -> bool:
        """The wave's intervals end in the loop when the controller follows the wave."""
        return controlled and scenario.gait.reference == "wave"

    def slope_terms(self, slope_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """numpy's sin and cos of each worm's slope."""
        return np.sin(slope_rad), np.cos(slope_rad)

    def new_signals(self, scenario: Scenario, batch: int) -> Signals:
        """Every link at rest length, no force."""
        links, l0 = scenario.worm.links, scenario.worm.rest_length
        return Signals(length=np.full((batch, links), l0),
                       length_ref=np.full((batch, links), l0),
                       length_ref_rate=np.zeros((batch, links)), error_norm=np.zeros(batch),
                       actuator_force=np.zeros((batch, links)),
                       link_damping=np.zeros((batch, links)))

    def new_bending(self, scenario: Scenario, frequency: float, batch: int = 1) -> NoBending:
        """The line does not bend."""
        return NoBending(amplitude=0.0)

    def sample_shapes(self, batch: int, n: int) -> dict[str, tuple[tuple[int, ...], type]]:
        """:func:`mjworm.core.loop.sample_shapes`."""
        return sample_shapes(batch, n)

    def new_samples(self, loop: ClosedLoop, columns: dict[str, np.ndarray],
                    count: np.ndarray, *, gain_limit: float, record: bool,
                    check: bool = True):
        """:func:`mjworm.core.loop.new_samples` of the loop's worms."""
        return new_samples(loop.batch, loop.n, columns, count, loop.current_gait_a,
                           loop.slope_deg, keep_force=loop.keeps_actuator_force,
                           gain_limit=gain_limit, record=record, check=check)


    def gain_limit(self, scenario: Scenario) -> float:
        """N/m, :func:`mjworm.core.params.max_stable_gain` of the scheme's step."""
        return max_stable_gain(scenario.worm, scenario.controller, scenario.integration.dt,
                               scenario.integration.scheme)

    def gain_advice(self, scenario: Scenario, gain: float) -> str:
        """What to do about a gain past :meth:`gain_limit`."""
        suggestion = max_stable_dt(scenario.worm, scenario.controller, 2.0 * gain,
                                   scenario.integration.scheme)
        return f"see mjworm.core.params.max_stable_dt; use integration.dt <= {suggestion:.2g} s"

    def checked_quantities(self, physics: Any, loop: ClosedLoop
                           ) -> tuple[tuple[str, str, np.ndarray], ...]:
        """(name, part, values) of what must stay finite: part names the index after the worm."""
        return (("position x", "mass", physics.x), ("velocity v", "mass", physics.v),
                ("actuator force u", "link", loop.actuator_force), ("gain k", "", loop.gain),
                ("spike force F_Z", "mass", physics.ground_force))

    def runaway(self, scenario: Scenario, physics: Any) -> str:
        """Nothing beyond the finite checks: the line's points cannot pass each other unseen
        (a link of length 0 is the engines' fault)."""
        return ""

    def marks(self, scenario: Scenario, loop: ClosedLoop) -> tuple[int, ...]:
        """No steps at which the runner must keep the positions."""
        return ()

    def summary(self, scenario: Scenario, loop: ClosedLoop, worm: int, t: float,
                x: np.ndarray, gain: np.ndarray, maxima: Any,
                marked: dict[int, np.ndarray]) -> dict[str, Any]:
        """The line worm's summary.json fields at time ``t`` (positions x (B, N), gains and
        maxima there)."""
        x0 = loop.initial_positions()[worm]
        xw = x[worm]
        return {
            "t_end": float(t),
            "head_distance": float(xw[0] - x0[0]),
            "mean_distance": float(np.mean(xw) - np.mean(x0)),
            "max_abs_actuator_force": float(np.max(maxima.actuator_force[worm])),
            "gain_final": float(gain[worm]),
            "gain_max": float(maxima.gain[worm]),
            **ground_and_gait_fields(loop, worm, t, maxima),
        }


LINE = register_body(LineBody())


@body_part("control_into", readings_are(Signals, 3, in_state=True))
def _line_control(t, x, v, state, settings):
    if settings.controlled:
        control_into(t, x, v, state.schedule, state.tracker, state.signals, settings.dt)


@body_part("physics_step", readings_are(Signals, 1))
def _line_physics_step(physics_state, signals, terrain, ground_force):
    return physics_step(physics_state, signals.actuator_force, signals.link_damping,
                        terrain.sin_slope, terrain.cos_slope, ground_force)


@body_part("loads_into", readings_are(Signals, 1))
def _line_loads(ground_force, signals, dt, loads):
    accumulate_loads_into(ground_force, signals.actuator_force, dt, loads)


@body_part("maxima_into", readings_are(Signals, 1))
def _line_maxima(ground_force, signals, gain, maxima):
    update_maxima_into(ground_force, signals.actuator_force, gain, maxima)


@body_part("slip_into", positions_are(2))
def _line_slip(x, slip):
    update_slip_into(x, slip)


@body_part("mean_advance", positions_are(2))
def _line_mean_advance(x, worm):
    return mean_of(x[worm])


@body_part("sample_into", readings_are(Signals, 5, in_state=True))
def _line_sample(t, steps, x, v, ground_force, state, maxima, samples):
    return sample_into(t, steps, x, v, ground_force, state.schedule, state.tracker,
                       state.signals, maxima, samples)
