"""Slip-aware gear choice on a friction ground: the transition's extension for Coulomb friction.

On ideal spikes every gait holds, and the paper's transition (:mod:`mjworm.core.transition`)
shifts by the loads alone. On anisotropic Coulomb friction (:mod:`mjworm.core.ground`) a gait
with too few resting points slides back: the ground force is capped at ``mu_b m g cos(alpha)``,
so eq. 10 sees headroom and upshifts into gaits that slip (docs/friction.md). The rules here
choose the gear from what the worm measures and knows instead (docs/transition.md, "On a
friction ground"):

- **Prediction.** The quasi-static holding condition of docs/friction.md,
  ``a mu_sb >= N tan(alpha) + (N - a) mu_f``, is necessary: a gait that violates it slips, so
  it is never tried (:func:`holding_gait` with margin 1). With the load times ``hold_margin``
  it names the gait to jump to, several gears at once, when the worm enters a slope (at the
  start, or after a slope change) in a gait that would slip there.
- **Measurement.** Over every full period the worm's mean position advances by its net
  progress; progress ``<= 0`` is slip (the gait does not hold), and progress per period time is
  the gait's measured speed on this slope (after ``settle_periods`` periods in the gait).
- **Memory per slope.** A gait that slipped, and every faster one, is not tried again on that
  slope; a gait measured slower than its slower neighbour is not shifted up into again.
- **Search.** From the measured gait the worm explores an unmeasured neighbour, and moves to
  the neighbour that was measured faster: a hill climb on the measured speed, which ends in
  the fastest gait that holds. The slower neighbour is explored first, where its eq. 13 speed
  at f_max could beat the measured speed; the faster one only when eq. 10 asks for an upshift
  and the gait reaches ``explore_efficiency`` of its eq. 13 speed (one that already loses more
  to slip will lose more with fewer resting points).
- **No gait holds.** When every allowed gait is predicted or measured to slip, the worm settles
  in the measured gait that loses least (the slowest allowed gait without a measurement) and
  stays there: :attr:`SlipRules.no_hold_since` records from when.

The friction coefficients are taken as known (the ground's parameters): they enter only the
prediction; the search itself uses measured progress. This module imports no MuJoCo.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

from mjworm.core.gait import faster_gait, slower_gait
from mjworm.core.params import GroundParams


def holds(n: int, a: int, slope_rad: float, ground: GroundParams, margin: float = 1.0) -> bool:
    """Whether ``a`` resting points hold the worm quasi-statically: ``a mu_sb >= margin (N
    tan(alpha) + (N - a) mu_f)`` (docs/friction.md). Downhill or flat always holds here."""
    if math.sin(slope_rad) <= 0:
        return True
    load = n * math.tan(slope_rad) + (n - a) * ground.mu_forward
    return a * ground.static_backward >= margin * load


def holding_gait(n: int, allowed: tuple[int, ...], slope_rad: float, ground: GroundParams,
                 margin: float = 1.0) -> int | None:
    """The fastest allowed gait (smallest a) that :func:`holds` with ``margin``, or None."""
    for a in allowed:
        if holds(n, a, slope_rad, ground, margin):
            return a
    return None


@dataclass
class SlopeMemory:
    """What the worm learnt on one slope: measured speeds, and gaits not to shift into."""

    speed: dict[int, float] = field(default_factory=dict)  # m/s, measured per gait a
    slipped: set[int] = field(default_factory=set)  # predicted or measured to slip
    slower: set[int] = field(default_factory=set)  # measured slower than its slower neighbour
    settled: int | None = None  # the gait chosen where none holds, kept (no hunting)


@dataclass
class SlipRules:
    """The slip-aware gear choice of one worm (see the module docstring).

    :meth:`interval_end` takes every interval's end (its duration and the worm's mean
    position), :meth:`period_end` returns the gait to shift to at a period end, or None.
    """

    n: int
    allowed: tuple[int, ...]  # allowed a, ascending
    ground: GroundParams
    hold_margin: float  # -, on the quasi-static load: the gait a slope is entered with
    speed_margin: float  # -, relative: how much faster a neighbour must be measured
    settle_periods: int  # periods in a gait before its speed is measured
    explore_efficiency: float = 0.9  # -, of the eq. 13 speed: the least a gait must reach
    # before the faster neighbour is explored
    top_speed: Callable[[int, float], float] | None = None  # m/s, gait a's eq. 13 speed at
    # f_max on a slope (rad): an unmeasured slower gait that cannot beat the measured one by
    # speed_margin even at that speed is not explored
    memories: dict[float, SlopeMemory] = field(default_factory=dict)  # by slope (rad)
    slope_rad: float = math.nan  # rad, the slope of the running period's memory
    period_start_position: float = math.nan  # m, mean position at the running period's start
    period_time: float = 0.0  # s, of the running period so far
    periods_in_gait: int = 0  # full periods in the current gait on this slope
    time: float = 0.0  # s, since the start (the sum of the interval durations)
    no_hold_since: float | None = None  # s, when every gait was first found to slip
    no_hold_slope_deg: float | None = None  # deg, on which slope
    entered: bool = False  # a period end has been taken on the running slope

    def memory(self, slope_rad: float) -> SlopeMemory:
        """The memory of ``slope_rad``: new ones start with the gaits predicted to slip."""
        key = round(float(slope_rad), 12)
        memory = self.memories.get(key)
        if memory is None:
            memory = self.memories[key] = SlopeMemory()
            for a in self.allowed:
                if not holds(self.n, a, slope_rad, self.ground):
                    memory.slipped.add(a)
        return memory

    def interval_end(self, duration: float) -> None:
        """Take one interval's end: its duration (s)."""
        self.period_time += duration
        self.time += duration

    def start(self, mean_position: float, slope_rad: float) -> None:
        """A period starts at ``mean_position`` (m) on ``slope_rad``."""
        self.period_start_position = float(mean_position)
        self.period_time = 0.0
        self.slope_rad = float(slope_rad)

    def period_end(self, a: int, mean_position: float, slope_rad: float, *,
                   upshift: bool, downshift: bool) -> int | None:
        """The gait to shift to at this period end (None: stay), after gait ``a``'s period.

        ``upshift`` and ``downshift`` are the load rules' wishes (eq. 10 at f_max, eq. 14):
        a downshift for the loads is kept, an upshift only explores a gait not known to slip
        or to be slower. Then the next period starts.
        """
        memory = self.memory(slope_rad)
        entering = slope_rad != self.slope_rad or not self.entered
        if not entering and self.period_time > 0:  # a whole period on this slope: measure
            self.periods_in_gait += 1
            progress = float(mean_position) - self.period_start_position
            speed = progress / self.period_time
            if progress <= 0:  # net backward over a whole period: the gait does not hold
                memory.slipped.update(b for b in self.allowed if b <= a)
                memory.speed[a] = speed
            elif self.periods_in_gait > self.settle_periods:
                memory.speed[a] = speed
        self.entered = True
        target = self._enter(a, memory, slope_rad) if entering else \
            self._choose(a, memory, slope_rad, upshift=upshift, downshift=downshift)
        self.start(mean_position, slope_rad)
        shift = target is not None and target != a
        if entering or shift:  # the count of measured periods starts over
            self.periods_in_gait = 0
        return target if shift else None

    def _no_hold(self, memory: SlopeMemory, slope_rad: float) -> int:
        """Every gait slips here: the measured gait that loses least (else the slowest)."""
        if self.no_hold_since is None:
            self.no_hold_since = self.time
            self.no_hold_slope_deg = round(math.degrees(slope_rad), 9)
        if memory.settled is None:
            memory.settled = max(memory.speed, key=lambda b: (memory.speed[b], b)) \
                if memory.speed else self.allowed[-1]
        return memory.settled

    def _enter(self, a: int, memory: SlopeMemory, slope_rad: float) -> int | None:
        """The first period end on a slope: the best gait measured there before, else the
        gait the holding condition with ``hold_margin`` names (several gears at once)."""
        holding = tuple(b for b in self.allowed if b not in memory.slipped)
        if not holding:
            return self._no_hold(memory, slope_rad)
        known = {b: v for b, v in memory.speed.items() if b in holding}
        if known:
            return max(known, key=lambda b: (known[b], b))
        jump = holding_gait(self.n, holding, slope_rad, self.ground, self.hold_margin)
        return jump if jump is not None else holding[-1]

    def _choose(self, a: int, memory: SlopeMemory, slope_rad: float, *, upshift: bool,
                downshift: bool) -> int | None:
        """A later period end: leave a slipping gait, else climb on the measured speed."""
        holding = [b for b in self.allowed if b not in memory.slipped]
        if not holding:
            return self._no_hold(memory, slope_rad)
        if a in memory.slipped:  # it slipped: the next slower gait that may hold
            slower = [b for b in holding if b > a]
            return min(slower) if slower else self._no_hold(memory, slope_rad)
        speed = memory.speed.get(a)
        faster, slower = faster_gait(self.allowed, a), slower_gait(self.allowed, a)
        if speed is None:  # settling in the gait: only the loads may shift it
            return slower if downshift else None
        if downshift:
            return slower
        margin = self.speed_margin * abs(speed)
        if slower is not None and memory.speed.get(slower, -math.inf) - speed > margin:
            memory.slower.add(a)
            return slower
        usable = faster is not None and faster not in memory.slipped \
            and faster not in memory.slower
        if usable and memory.speed.get(faster, -math.inf) - speed > margin:
            return faster
        if slower is not None and slower not in memory.speed and \
                (self.top_speed is None
                 or self.top_speed(slower, slope_rad) > speed + margin):
            return slower  # explore the slower neighbour, which may be faster
        if usable and upshift and faster not in memory.speed and (
                self.top_speed is None
                or speed >= self.explore_efficiency * self.top_speed(a, slope_rad)):
            return faster  # explore the faster neighbour: this gait hardly slips
        return None
