"""Frequency control and gear shifting (section 4), reconstructed in DESIGN.md section 1.

After every interval ``T/N`` the frequency follows the P-law of eq. 10 from the interval's
loads, clipped to ``[frequency_floor, f_max(a)]``. After every full period the worm upshifts
(to the next faster allowed gait, smaller a) when ``f >= f_max(a)``, and downshifts (to the next
slower one) when ``f <= f_min(a)`` (eq. 14); after a shift the frequency keeps the mean
velocity (eq. 15). ``f_max`` and ``f_min`` use the slope the worm is on now. On a slope with
no ``f_max`` (flat or downhill) the frequency is not capped and the gear is held. This module
imports no MuJoCo.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from mjworm import gait as gaits
from mjworm.gait import Gait
from mjworm.params import TransitionParams


@dataclass(frozen=True, kw_only=True)
class IntervalLoads:
    """The loads of one interval that eq. 10-11 feed back."""

    spike_force: float  # N, largest spike force on any point during the interval (F_Z,act)
    actuator_force: float  # N, u_act: largest interval-mean u_j ("mean") or peak |u_j| ("peak")


@dataclass(frozen=True, kw_only=True)
class Decision:
    """What the transition decided at the end of an interval."""

    frequency: float  # Hz, for the next interval
    gait: Gait | None  # the new gait after a shift, else None
    shifted: int  # -1 upshift (faster), +1 downshift (slower), 0 none


class GaitTransition:
    """The gear box of one worm: its allowed gaits, current gait and frequency."""

    def __init__(self, params: TransitionParams, *, start: Gait, epsilon: float,
                 rest_length: float, gravity: float) -> None:
        self.params = params
        self.n = start.n
        self.epsilon = epsilon
        self.rest_length = rest_length
        self.gravity = gravity
        allowed = params.gaits or tuple(range(1, self.n))
        for a in allowed:
            if not 1 <= a < self.n:
                raise ValueError(
                    f"transition.gaits = {list(allowed)}: a = {a} is outside [1, {self.n - 1}]"
                )
        if start.a not in allowed:
            raise ValueError(
                f"gait.a = {start.a} is not among transition.gaits = {list(allowed)}"
            )
        self.allowed = tuple(sorted(allowed))
        table = {a: Gait(n=self.n, a=a, start=s, direction=d) for a, s, d in params.gait_table}
        self.table = {a: table.get(a) or gaits.default_gait(self.n, a) for a in self.allowed}
        self.table[start.a] = start
        self.gait = start

    def f_max(self, a: int, slope_rad: float) -> float:
        """Hz, f_max(a) of eq. 12 on the given slope; inf where the slope has none."""
        if math.sin(slope_rad) <= 0:
            return math.inf
        return gaits.f_max(self.n, a, self.epsilon, self.rest_length, slope_rad, self.gravity)

    def frequency_update(self, frequency: float, loads: IntervalLoads, slope_rad: float) -> float:
        """Hz, eq. 10 from the interval's loads, clipped to [floor, f_max(a)]."""
        p = self.params
        spike_term = p.weight_spike * frequency * (
            1.0 + p.gain_spike * (p.spike_force_set - loads.spike_force))
        actuator_term = p.weight_actuator * frequency * (
            1.0 + p.gain_actuator * (p.actuator_force_set - loads.actuator_force))
        new = (spike_term + actuator_term) / (p.weight_spike + p.weight_actuator)
        return max(min(new, self.f_max(self.gait.a, slope_rad)), p.frequency_floor)

    def decide(self, frequency: float, loads: IntervalLoads, slope_rad: float,
               period_end: bool) -> Decision:
        """The frequency for the next interval and, at a period end, a possible shift."""
        new = self.frequency_update(frequency, loads, slope_rad)
        if not period_end or math.sin(slope_rad) <= 0:
            return Decision(frequency=new, gait=None, shifted=0)
        a = self.gait.a
        index = self.allowed.index(a)
        faster = self.allowed[index - 1] if index > 0 else None
        slower = self.allowed[index + 1] if index + 1 < len(self.allowed) else None
        if faster is not None and new >= self.f_max(a, slope_rad) * (1.0 - 1e-12):
            return self._shift(faster, new, -1, slope_rad)
        if slower is not None:
            threshold = gaits.f_min(self.n, a, slower, self.f_max(slower, slope_rad))
            if new <= threshold:
                return self._shift(slower, new, +1, slope_rad)
        return Decision(frequency=new, gait=None, shifted=0)

    def _shift(self, a_new: int, frequency: float, direction: int, slope_rad: float) -> Decision:
        matched = gaits.f_new(self.n, self.gait.a, a_new, frequency)
        matched = max(min(matched, self.f_max(a_new, slope_rad)), self.params.frequency_floor)
        self.gait = self.table[a_new]
        return Decision(frequency=matched, gait=self.gait, shifted=direction)
