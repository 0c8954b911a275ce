"""The slip-aware gear choice on a friction ground (mjworm.core.slip), on its own.

The holding condition is checked against the formula of docs/friction.md written out by hand;
the search is driven by a synthetic world whose speed per gait is known, so that where it ends
can be compared with the table's maximum.
"""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mjworm.core.gait import default_gait
from mjworm.core.params import GroundParams, TransitionParams
from mjworm.core.slip import SlipRules, holding_gait, holds
from mjworm.core.transition import GaitTransition, IntervalLoads
from mjworm.errors import ParameterError

COULOMB = GroundParams(model="coulomb", mu_forward=0.1, mu_backward=3.0)


def hand_holds(n: int, a: int, slope_deg: float, mu_f: float, mu_sb: float,
               margin: float = 1.0) -> bool:
    """a mu_sb >= margin (N tan(alpha) + (N - a) mu_f), written out."""
    return a * mu_sb >= margin * (n * math.tan(math.radians(slope_deg)) + (n - a) * mu_f)


@pytest.mark.parametrize("slope_deg, expected", [(30.0, 3), (60.0, 6)])
def test_the_holding_condition_of_example3_coulomb(slope_deg: float, expected: int) -> None:
    # tasks/example3_coulomb.toml: "a >= 3 at 30 degrees and a >= 6 at 60 degrees"
    assert holding_gait(10, tuple(range(1, 10)), math.radians(slope_deg), COULOMB) == expected


@given(n=st.integers(2, 30), slope=st.floats(0.5, 80.0), mu_f=st.floats(0.0, 1.0),
       mu_b=st.floats(0.05, 10.0), margin=st.floats(1.0, 2.0))
@settings(max_examples=200, deadline=None)
def test_holds_is_the_formula_and_holding_gait_the_first_that_holds(
        n: int, slope: float, mu_f: float, mu_b: float, margin: float) -> None:
    ground = GroundParams(model="coulomb", mu_forward=mu_f, mu_backward=mu_b)
    slope_rad = math.radians(slope)
    allowed = tuple(range(1, n))
    flags = [holds(n, a, slope_rad, ground, margin) for a in allowed]
    assert flags == [hand_holds(n, a, slope, mu_f, mu_b, margin) for a in allowed]
    first = holding_gait(n, allowed, slope_rad, ground, margin)
    assert first == next((a for a, ok in zip(allowed, flags, strict=True) if ok), None)
    # more resting points hold more: once a gait holds, every slower one does
    if first is not None:
        assert all(flags[first - 1:])


def test_flat_and_downhill_always_hold() -> None:
    assert holds(10, 1, 0.0, COULOMB) and holds(10, 1, math.radians(-20.0), COULOMB)


class World:
    """A synthetic ground: gait a advances ``speeds[a]`` m/s over every period of ``periods[a]``
    s (except the first period after a shift, at ``settle_factor`` times that)."""

    def __init__(self, speeds: dict[int, float], periods: dict[int, float],
                 settle_factor: float = 0.7) -> None:
        self.speeds, self.periods, self.settle_factor = speeds, periods, settle_factor

    def run(self, rules: SlipRules, start: int, slope_rad: float, count: int,
            position: float = 0.0) -> list[int]:
        """The gait of each of ``count`` periods, driving ``rules`` period by period."""
        a, fresh, visited = start, True, []
        self.slipped_after: list[frozenset[int]] = []  # the memory's slipped gaits, per period
        rules.start(position, slope_rad)
        for _ in range(count):
            visited.append(a)
            period = self.periods[a]
            factor = self.settle_factor if fresh else 1.0
            position += factor * self.speeds[a] * period
            n = rules.n
            for _ in range(n):
                rules.interval_end(period / n)
            target = rules.period_end(a, position, slope_rad, upshift=True, downshift=False)
            self.slipped_after.append(frozenset(rules.memory(slope_rad).slipped))
            fresh = target is not None
            a = target if target is not None else a
        return visited


def rules_for(n: int, ground: GroundParams = COULOMB, **params) -> SlipRules:
    tp = TransitionParams(enabled=True, **params)
    return SlipRules(n=n, allowed=tuple(range(1, n)), ground=ground,
                     hold_margin=tp.hold_margin, speed_margin=tp.speed_margin,
                     settle_periods=tp.settle_periods)


#: A ground on which the prediction allows every gait (the search alone decides).
HOLDS_ALL = GroundParams(model="coulomb", mu_forward=0.0, mu_backward=math.inf)


@given(n=st.integers(3, 12), data=st.data())
@settings(max_examples=150, deadline=None)
def test_the_search_ends_in_the_fastest_gait_that_holds(n: int, data: st.DataObject) -> None:
    # a unimodal speed table over a: gaits below `lowest` slide back, the peak lies above it
    allowed = list(range(1, n))
    lowest = data.draw(st.integers(1, n - 1), label="lowest holding gait")
    peak = data.draw(st.integers(lowest, n - 1), label="fastest gait")
    top = data.draw(st.floats(0.1, 1.0), label="peak speed")
    speeds = {}
    for a in allowed:
        if a < lowest:
            speeds[a] = -0.05 * (lowest - a)
        else:
            speeds[a] = top * (1.0 - 0.15 * abs(a - peak))
    periods = {a: 2.0 + 0.3 * a for a in allowed}
    rules = rules_for(n, HOLDS_ALL)
    start = data.draw(st.sampled_from(allowed), label="start")
    visited = World(speeds, periods).run(rules, start, math.radians(20.0), 6 * n + 10)
    assert visited[-1] == peak
    assert visited[-4:] == [peak] * 4  # and it stays: no hunting
    # a gait known to slip is not entered again, nor is any faster one
    world = World(speeds, periods)
    rules = rules_for(n, HOLDS_ALL)
    visited = world.run(rules, start, math.radians(20.0), 6 * n + 10)
    for index in range(1, len(visited)):
        known = world.slipped_after[index - 1]
        assert visited[index] not in known
        assert all(b in known for b in allowed if b <= max(known, default=0))
    memory = rules.memory(math.radians(20.0))
    assert memory.slipped >= {a for a in allowed if a < lowest and a in visited}


def test_where_no_gait_holds_it_settles_and_says_from_when() -> None:
    n = 6
    speeds = {a: -0.3 + 0.02 * a for a in range(1, n)}  # all slide back, a = 5 least
    periods = {a: 2.0 for a in range(1, n)}
    rules = rules_for(n, HOLDS_ALL)
    visited = World(speeds, periods).run(rules, 1, math.radians(20.0), 20)
    assert visited[-1] == n - 1
    assert visited[-10:] == [n - 1] * 10
    assert rules.no_hold_since is not None and rules.no_hold_slope_deg == pytest.approx(20.0)
    first = rules.no_hold_since
    World(speeds, periods).run(rules, n - 1, math.radians(20.0), 5)
    assert rules.no_hold_since == first  # it is said once, from the first time


def test_a_slope_the_prediction_rules_out_is_declared_at_once() -> None:
    # tan(30 deg) > mu_backward = 0.5: not even N - 1 resting points hold
    ground = GroundParams(model="coulomb", mu_forward=0.1, mu_backward=0.5)
    rules = rules_for(10, ground)
    speeds = {a: -1.0 for a in range(1, 10)}
    visited = World(speeds, {a: 3.0 for a in range(1, 10)}).run(rules, 9, math.radians(30.0), 8)
    assert visited == [9] * 8
    assert rules.no_hold_since == pytest.approx(3.0)


def test_entering_a_steeper_slope_jumps_several_gears() -> None:
    # example3_coulomb: in a = 4 at 30 deg, the slope turns to 60 deg; the holding condition
    # with the default margin 1.25 names a = 8 there (a >= 6 is the bare condition)
    rules = rules_for(10)
    slope_60 = math.radians(60.0)
    assert holding_gait(10, tuple(range(1, 10)), slope_60, COULOMB, 1.25) == 8
    world = World({a: 0.1 * a for a in range(1, 10)}, {a: 4.0 for a in range(1, 10)})
    world.run(rules, 4, math.radians(30.0), 1)
    rules.start(0.0, math.radians(30.0))
    for _ in range(10):
        rules.interval_end(0.4)
    assert rules.period_end(4, -1.0, slope_60, upshift=True, downshift=False) == 8


def test_the_memory_of_a_slope_is_kept_for_a_return_to_it() -> None:
    rules = rules_for(10, HOLDS_ALL)
    slope_30, slope_60 = math.radians(30.0), math.radians(60.0)
    speeds = {a: 0.4 - 0.05 * abs(a - 4) for a in range(1, 10)}
    World(speeds, {a: 3.0 for a in range(1, 10)}).run(rules, 9, slope_30, 40)
    rules.start(0.0, slope_60)
    for _ in range(10):
        rules.interval_end(0.3)
    rules.period_end(4, 1.0, slope_60, upshift=True, downshift=False)
    # back on 30 degrees in some other gait: the best gait measured there before
    for _ in range(10):
        rules.interval_end(0.3)
    assert rules.period_end(7, 2.0, slope_30, upshift=True, downshift=False) == 4


def test_the_transition_on_spikes_has_no_slip_rules() -> None:
    tp = TransitionParams(enabled=True)
    kwargs = dict(start=default_gait(10, 9), epsilon=0.4, rest_length=1.0, gravity=9.806)
    assert GaitTransition(tp, **kwargs).slip is None
    assert GaitTransition(tp, ground=GroundParams(), **kwargs).slip is None
    assert GaitTransition(tp, ground=COULOMB, **kwargs).slip is not None
    off = TransitionParams(enabled=True, slip_rules=False)
    assert GaitTransition(off, ground=COULOMB, **kwargs).slip is None


def test_without_a_mean_position_the_transition_is_the_papers() -> None:
    # the loads alone (no observed position) leave the slip rules waiting: eq. 10-15 decide
    kwargs = dict(start=default_gait(10, 9), epsilon=0.4, rest_length=1.0, gravity=9.806)
    tp = TransitionParams(enabled=True)
    paper = GaitTransition(tp, **kwargs)
    friction = GaitTransition(tp, ground=COULOMB, **kwargs)
    loads = IntervalLoads(spike_force=10.0, actuator_force=20.0)
    slope = math.radians(30.0)
    f = paper.f_max(9, slope)
    for period_end in (False, True):
        assert paper.decide(f, loads, slope, period_end) == \
            friction.decide(f, loads, slope, period_end)


@pytest.mark.parametrize("key, value", [("hold_margin", 0.9), ("hold_margin", math.nan),
                                        ("speed_margin", -0.1), ("settle_periods", -1),
                                        ("settle_periods", 1.5), ("slip_rules", "yes")])
def test_bad_slip_settings_name_the_key(key: str, value: object) -> None:
    with pytest.raises(ParameterError, match=f"transition.{key}"):
        TransitionParams(enabled=True, **{key: value})
