"""Unit tests of the gait transition (section 4): eq. 10, clipping, shifting, eq. 14-15.

Expected values are computed by hand from the paper's formulas, not by the module under test.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mjworm.core.gait import Gait, default_gait
from mjworm.core.params import Scenario, TransitionParams, WormParams
from mjworm.core.transition import GaitTransition, IntervalLoads
from mjworm.errors import ParameterError

G = 9.806
EPS = 0.4
L0 = 1.0
N = 10
SLOPE_30 = math.radians(30.0)
SLOPE_60 = math.radians(60.0)


def hand_f_max(a: int, slope_rad: float, n: int = N) -> float:
    """Eq. 12 written out."""
    return math.sqrt(G * math.sin(slope_rad) / (2 * math.pi * EPS * L0 * n * (n - a)))


def transition(a: int = 5, n: int = N, **params) -> GaitTransition:
    tp = TransitionParams(enabled=True, **params)
    return GaitTransition(tp, start=default_gait(n, a), epsilon=EPS, rest_length=L0, gravity=G)


def loads(spike: float, actuator: float) -> IntervalLoads:
    return IntervalLoads(spike_force=spike, actuator_force=actuator)


def test_f_max_is_the_papers_value_for_example1():
    # Paper, Example 1: f_max = 0.147 Hz for a = 1 on 30 degrees.
    assert transition(a=1).f_max(1, SLOPE_30) == pytest.approx(0.147, abs=5e-4)


def test_eq10_against_hand_computation():
    tr = transition(a=3, weight_spike=3.0, weight_actuator=1.0, safety_factor=0.8)
    f0 = 0.15
    # F_set = 0.8*100 = 80 N, u_set = 0.8*90 = 72 N, k_p = 0.02 / N.
    spike_term = 3.0 * f0 * (1 + 0.02 * (80.0 - 90.0))  # 0.36
    actuator_term = 1.0 * f0 * (1 + 0.02 * (72.0 - 60.0))  # 0.186
    expected = (spike_term + actuator_term) / 4.0
    assert expected == pytest.approx(0.1365)
    assert expected < hand_f_max(3, SLOPE_30)
    assert tr.frequency_update(f0, loads(90.0, 60.0), SLOPE_30) == pytest.approx(expected)


def test_eq10_at_the_set_points_keeps_the_frequency():
    tr = transition(a=4, safety_factor=0.8)
    assert tr.frequency_update(0.1, loads(80.0, 72.0), SLOPE_30) == pytest.approx(0.1)


def test_frequency_is_clipped_to_f_max_of_the_current_gait_and_slope():
    tr = transition(a=4)
    light = loads(0.0, 0.0)  # far below the set points: eq. 10 raises f by a factor 2.9
    assert tr.frequency_update(0.1, light, SLOPE_30) == pytest.approx(hand_f_max(4, SLOPE_30))
    assert tr.frequency_update(0.1, light, SLOPE_60) == pytest.approx(hand_f_max(4, SLOPE_60))


def test_frequency_is_kept_above_the_floor():
    tr = transition(a=4, frequency_floor=0.01)
    heavy = loads(500.0, 500.0)  # eq. 10 gives a negative frequency
    assert tr.frequency_update(0.1, heavy, SLOPE_30) == 0.01
    tr = transition(a=4, frequency_floor=0.03)
    assert tr.frequency_update(0.1, heavy, SLOPE_30) == 0.03


def test_no_cap_and_no_shift_on_flat_ground():
    tr = transition(a=4)
    decision = tr.decide(0.1, loads(0.0, 0.0), 0.0, period_end=True)
    assert decision.frequency == pytest.approx(0.1 * 2.9)  # 1 + 0.02*(100+90)/2
    assert decision.gait is None and decision.shifted == 0


def test_upshift_at_f_max_only_at_a_period_end():
    tr = transition(a=5)
    f = hand_f_max(5, SLOPE_30)
    light = loads(0.0, 0.0)
    within = tr.decide(f, light, SLOPE_30, period_end=False)
    assert within.shifted == 0 and within.gait is None
    assert within.frequency == pytest.approx(f)
    end = tr.decide(f, light, SLOPE_30, period_end=True)
    assert end.shifted == -1
    assert end.gait == default_gait(N, 4) == tr.gait
    assert end.frequency == pytest.approx(f * (N - 5) / (N - 4))  # eq. 15


def test_no_upshift_below_f_max():
    tr = transition(a=5, safety_factor=0.8)
    f = 0.9 * hand_f_max(5, SLOPE_30)
    decision = tr.decide(f, loads(80.0, 72.0), SLOPE_30, period_end=True)
    assert decision.shifted == 0 and tr.gait.a == 5


def test_downshift_at_f_min_of_eq14():
    tr = transition(a=5, safety_factor=0.8)
    f_min = (N - 6) / (N - 5) * hand_f_max(6, SLOPE_30)  # eq. 14
    assert tr.f_min(5, SLOPE_30) == pytest.approx(f_min)
    at_set = loads(80.0, 72.0)  # eq. 10 keeps f
    above = tr.decide(f_min * 1.001, at_set, SLOPE_30, period_end=True)
    assert above.shifted == 0
    below = tr.decide(f_min * 0.999, at_set, SLOPE_30, period_end=True)
    assert below.shifted == +1 and tr.gait.a == 6
    assert below.frequency == pytest.approx(f_min * 0.999 * (N - 5) / (N - 6))
    assert below.frequency <= hand_f_max(6, SLOPE_30)


def test_subset_of_gaits_shifts_between_neighbours_of_the_subset():
    tr = transition(a=5, gaits=(2, 5, 8), safety_factor=0.8)
    assert (tr.faster(5), tr.slower(5), tr.faster(2), tr.slower(8)) == (2, 8, None, None)
    # Eq. 14 against the next slower allowed gait, a = 8.
    f_min = (N - 8) / (N - 5) * hand_f_max(8, SLOPE_60)
    assert tr.f_min(5, SLOPE_60) == pytest.approx(f_min)
    down = tr.decide(0.5 * f_min, loads(80.0, 72.0), SLOPE_60, period_end=True)
    assert down.shifted == +1 and down.gait.a == 8
    assert tr.f_min(8, SLOPE_60) == 0.0
    up = tr.decide(hand_f_max(8, SLOPE_60), loads(0.0, 0.0), SLOPE_60, period_end=True)
    assert up.shifted == -1 and up.gait.a == 5


def test_fastest_and_slowest_allowed_gaits_hold():
    tr = transition(a=1)
    top = tr.decide(hand_f_max(1, SLOPE_30), loads(0.0, 0.0), SLOPE_30, period_end=True)
    assert top.shifted == 0 and tr.gait.a == 1
    tr = transition(a=9)
    bottom = tr.decide(0.05, loads(500.0, 500.0), SLOPE_30, period_end=True)
    assert bottom.shifted == 0 and bottom.frequency == 0.01


def test_gaits_come_from_table3_and_the_start_gait():
    start = Gait(n=N, a=9, start=tuple(range(1, 10)), direction="l")
    tp = TransitionParams(enabled=True, gait_table=((4, (0, 1, 2, 3), "r"),))
    tr = GaitTransition(tp, start=start, epsilon=EPS, rest_length=L0, gravity=G)
    assert tr.table[9] == start
    assert tr.table[1] == Gait(n=N, a=1, start=(1,), direction="r")  # Table 3
    assert tr.table[5] == Gait(n=N, a=5, start=(2, 3, 4, 5, 6), direction="l")  # Table 3
    assert tr.table[4] == Gait(n=N, a=4, start=(0, 1, 2, 3), direction="r")  # gait_table


def test_bad_gait_sets_name_the_value():
    with pytest.raises(ParameterError, match=r"transition\.gaits.*outside \[1, N-1\]"):
        transition(a=2, gaits=(2, 10))
    with pytest.raises(ParameterError, match=r"gait\.a = 3.*\[2, 5, 8\]"):
        transition(a=3, gaits=(2, 5, 8))


allowed_sets = st.lists(st.integers(1, N - 1), min_size=1, max_size=N - 1, unique=True)


@settings(max_examples=150, deadline=None)
@given(
    allowed=allowed_sets,
    start_index=st.integers(0, N - 2),
    slope_deg=st.sampled_from([10.0, 30.0, 45.0, 60.0]),
    steps=st.lists(st.tuples(st.floats(0.0, 200.0), st.floats(0.0, 200.0), st.booleans()),
                   min_size=1, max_size=40),
    weights=st.tuples(st.floats(0.0, 4.0), st.floats(0.1, 4.0)),
    safety=st.floats(0.5, 1.0),
)
def test_decisions_keep_the_invariants(allowed, start_index, slope_deg, steps, weights, safety):
    """Any sequence of loads: f stays in [floor, f_max(a)], shifts only at period ends, to
    the adjacent allowed gait, under the conditions of eq. 12 and 14, keeping eq. 15."""
    allowed = sorted(allowed)
    a0 = allowed[start_index % len(allowed)]
    tr = transition(a=a0, gaits=tuple(allowed), weight_spike=weights[0],
                    weight_actuator=weights[1], safety_factor=safety)
    slope = math.radians(slope_deg)
    f = hand_f_max(a0, slope)
    floor = tr.params.frequency_floor
    for spike, actuator, period_end in steps:
        a_old = tr.gait.a
        load = loads(spike, actuator)
        updated = tr.frequency_update(f, load, slope)
        decision = tr.decide(f, load, slope, period_end)
        a_new = tr.gait.a
        assert floor <= decision.frequency <= hand_f_max(a_new, slope) * (1 + 1e-12)
        if decision.shifted == 0:
            assert a_new == a_old and decision.gait is None
            assert decision.frequency == updated
        else:
            assert period_end
            assert decision.gait == tr.gait
            position = allowed.index(a_old) + decision.shifted
            assert a_new == allowed[position]
            if decision.shifted < 0:
                assert updated >= hand_f_max(a_old, slope) * (1 - 1e-9)
            else:
                f_min = (N - a_new) / (N - a_old) * hand_f_max(a_new, slope)
                assert updated <= f_min
            if decision.frequency > floor:
                # eq. 15: the mean reference velocity (N - a) eps l0 f is unchanged
                assert (N - a_new) * decision.frequency == pytest.approx((N - a_old) * updated)
        f = decision.frequency


def loop_with_transition(load_measure: str):
    from mjworm.core.loop import ClosedLoop
    from mjworm.core.params import GaitParams, IntegrationParams

    sc = Scenario(worm=WormParams(n=4), gait=GaitParams(a=2, start=(1, 2), direction="r"),
                  transition=TransitionParams(enabled=True, load_measure=load_measure),
                  integration=IntegrationParams(dt=0.01, record_dt=0.01))
    return ClosedLoop(sc)


@pytest.mark.parametrize("load_measure", ["peak", "mean"])
def test_loop_measures_the_interval_loads_of_eq11(load_measure):
    loop = loop_with_transition(load_measure)
    x = loop.initial_positions()
    forces = [np.array([[10.0, -50.0, 20.0]]), np.array([[30.0, -10.0, 20.0]]),
              np.array([[-40.0, 0.0, 20.0]]), np.array([[0.0, 0.0, 20.0]])]
    spikes = [np.array([[0.0, 5.0, 1.0, 0.0]]), np.array([[60.0, 0.0, 0.0, 2.0]]),
              np.array([[0.0, 7.0, 0.0, 0.0]]), np.array([[0.0, 0.0, 0.0, 0.0]])]
    for u, spike in zip(forces, spikes, strict=True):
        loop.observe(0.0, x, spike, u)
    measured = loop.interval_loads(0)
    assert measured.spike_force == 60.0
    if load_measure == "peak":
        assert measured.actuator_force == 50.0  # peak |u_j|, of link 2
    else:
        assert measured.actuator_force == pytest.approx(20.0)  # interval means 0, -15, 20
