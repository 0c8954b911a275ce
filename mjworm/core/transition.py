"""Frequency control and gear shifting (section 4), reconstructed in DESIGN.md section 1.

The paper's Fig. 4 (the algorithm) is missing from its text; this is the reconstruction:

- After every interval ``T/N`` (the paper's "single period") the frequency follows the P-law
  of eq. 10 from the interval's loads (:class:`IntervalLoads`, measured by
  :class:`mjworm.core.loop.ClosedLoop`), clipped to ``[frequency_floor, f_max(a)]``.
- After every full period ``T``, with that updated frequency, the worm upshifts to the next
  faster allowed gait (smaller a) when ``f >= f_max(a)``, else downshifts to the next slower
  allowed one when ``f <= f_min(a)`` (eq. 14, with that slower gait's ``f_max``). After a shift
  the frequency keeps the mean reference velocity ``(N - a) eps l0 f`` (eq. 15).
- ``f_max`` and ``f_min`` use the slope the worm is on now. On a slope with no ``f_max`` (flat
  or downhill) the frequency is not capped and the gear is held.

The load measure is an open point of fidelity (DESIGN.md): ``u_act`` is the largest
interval-mean ``u_j`` (``load_measure = "mean"``, the literal eq. 11) or the largest peak
``|u_j|`` within the interval (``"peak"``, which matches the paper's Examples 3 and 5). This
module imports no MuJoCo.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

from mjworm.core import gait as gaits
from mjworm.core.gait import Gait
from mjworm.core.params import GroundParams, TransitionParams
from mjworm.core.slip import SlipRules
from mjworm.errors import ParameterError


@dataclass(frozen=True, kw_only=True)
class IntervalLoads:
    """The loads of one interval that eq. 10-11 feed back."""

    spike_force: float  # N, largest spike force on any point during the interval (F_Z,act)
    actuator_force: float  # N, u_act: largest interval-mean u_j ("mean") or peak |u_j| ("peak")
    mean_position: float = math.nan  # m, the worm's mean position at the interval's end (the
    # slip rules' measure of progress on a friction ground; NaN: not observed, rules off)


@dataclass(frozen=True, kw_only=True)
class Decision:
    """What the transition decided at the end of an interval."""

    frequency: float  # Hz, for the next interval
    gait: Gait | None  # the new gait after a shift, else None
    shifted: int  # -1 upshift (faster), +1 downshift (slower), 0 none


class GaitTransition:
    """The gear box of one worm: its allowed gaits and its current gait.

    The frequency itself lives in the reference schedule; :meth:`decide` takes the current
    one and returns the next. ``start`` is the starting gait; it is the gait used for its
    ``a`` from then on, the others come from ``params.gait_table`` or
    :func:`mjworm.core.gait.default_gait` (the paper's Tables 1-3).
    """

    def __init__(self, params: TransitionParams, *, start: Gait, epsilon: float,
                 rest_length: float, gravity: float, ground: GroundParams | None = None
                 ) -> None:
        self.params = params
        self.n = start.n
        self.epsilon = epsilon
        self.rest_length = rest_length
        self.gravity = gravity
        allowed = params.gaits or tuple(range(1, self.n))
        for a in allowed:
            if not 1 <= a < self.n:
                raise ParameterError("transition.gaits", list(allowed),
                                     f"a = {a} is outside [1, N-1] = [1, {self.n - 1}]")
        if start.a not in allowed:
            raise ParameterError("gait.a", start.a,
                                 f"must be one of transition.gaits = {list(allowed)}")
        self.allowed = tuple(sorted(allowed))
        table = {a: Gait(n=self.n, a=a, start=s, direction=d) for a, s, d in params.gait_table}
        self.table = {a: table.get(a) or gaits.default_gait(self.n, a) for a in self.allowed}
        self.table[start.a] = start
        self.gait = start
        #: The slip-aware gear choice (:mod:`mjworm.core.slip`) on a Coulomb ground, else None.
        self.slip: SlipRules | None = None
        if ground is not None and ground.model == "coulomb" and params.slip_rules:
            self.slip = SlipRules(n=self.n, allowed=self.allowed, ground=ground,
                                  hold_margin=params.hold_margin,
                                  speed_margin=params.speed_margin,
                                  settle_periods=params.settle_periods,
                                  explore_efficiency=params.explore_efficiency,
                                  top_speed=self.top_speed)

    def __copy__(self) -> GaitTransition:
        """A gearbox in the same state whose slip memory is its own (``copy.copy``)."""
        clone = object.__new__(type(self))
        clone.__dict__.update(self.__dict__)
        if self.slip is not None:  # its top_speed is bound to the clone, not to this gearbox
            clone.slip = copy.deepcopy(self.slip, {id(self): clone})
        return clone

    def f_max(self, a: int, slope_rad: float) -> float:
        """Hz, f_max(a) of eq. 12 on the given slope; inf where the slope has none."""
        return gaits.f_max_or_inf(int(self.n), int(a), float(self.epsilon),
                                  float(self.rest_length), float(slope_rad), float(self.gravity))

    def top_speed(self, a: int, slope_rad: float) -> float:
        """m/s, gait a's mean reference velocity (eq. 13) at its f_max on the given slope."""
        return gaits.mean_velocity(self.n, a, self.epsilon, self.rest_length,
                                   self.f_max(a, slope_rad))

    def frequency_update(self, frequency: float, loads: IntervalLoads, slope_rad: float) -> float:
        """Hz, eq. 10 from the interval's loads, clipped to [floor, f_max(a)]."""
        p = self.params
        spike_term = p.weight_spike * frequency * (
            1.0 + p.gain_spike * (p.spike_force_set - loads.spike_force))
        actuator_term = p.weight_actuator * frequency * (
            1.0 + p.gain_actuator * (p.actuator_force_set - loads.actuator_force))
        new = (spike_term + actuator_term) / (p.weight_spike + p.weight_actuator)
        return max(min(new, self.f_max(self.gait.a, slope_rad)), p.frequency_floor)

    def faster(self, a: int) -> int | None:
        """The next faster allowed gait (the largest allowed a' < a), or None."""
        return gaits.faster_gait(self.allowed, a)

    def slower(self, a: int) -> int | None:
        """The next slower allowed gait (the smallest allowed a' > a), or None."""
        return gaits.slower_gait(self.allowed, a)

    def f_min(self, a: int, slope_rad: float) -> float:
        """Hz, the downshift frequency of eq. 14 towards the next slower allowed gait.

        0 for the slowest allowed gait, which cannot downshift.
        """
        slower = self.slower(a)
        if slower is None:
            return 0.0
        return gaits.f_min(self.n, a, slower, self.f_max(slower, slope_rad))

    def decide(self, frequency: float, loads: IntervalLoads, slope_rad: float,
               period_end: bool) -> Decision:
        """The frequency for the next interval and, at a period end, a possible shift.

        The shift test uses the frequency just updated by eq. 10 from the last interval.
        """
        new = self.frequency_update(frequency, loads, slope_rad)
        slip = self.slip if self.slip is not None and not math.isnan(loads.mean_position) \
            else None
        if slip is not None:
            slip.interval_end(1.0 / (self.n * frequency))
        if not period_end or math.sin(slope_rad) <= 0:
            if slip is not None and period_end:
                slip.start(loads.mean_position, slope_rad)
            return Decision(frequency=new, gait=None, shifted=0)
        a = self.gait.a
        faster = self.faster(a)
        upshift = faster is not None and new >= self.f_max(a, slope_rad) * (1.0 - 1e-12)
        slower = self.slower(a)
        downshift = not upshift and slower is not None and new <= self.f_min(a, slope_rad)
        if slip is not None:
            target = slip.period_end(a, loads.mean_position, slope_rad, upshift=upshift,
                                     downshift=downshift)
            if target is None:
                return Decision(frequency=new, gait=None, shifted=0)
            return self._shift(target, new, -1 if target < a else 1, slope_rad)
        if upshift:
            return self._shift(faster, new, -1, slope_rad)
        if downshift:
            return self._shift(slower, new, +1, slope_rad)
        return Decision(frequency=new, gait=None, shifted=0)

    def _shift(self, a_new: int, frequency: float, direction: int, slope_rad: float) -> Decision:
        """Shift to ``a_new`` with the frequency of eq. 15 (kept within [floor, f_max])."""
        matched = gaits.f_new(self.n, self.gait.a, a_new, frequency)
        matched = max(min(matched, self.f_max(a_new, slope_rad)), self.params.frequency_floor)
        self.gait = self.table[a_new]
        return Decision(frequency=matched, gait=self.gait, shifted=direction)
