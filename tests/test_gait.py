"""Gait invariants (property tests over random N, a, A0 and direction) and eq. 12-15."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mjworm.core import gait as gaits
from mjworm.core.gait import Gait, WaveSchedule
from mjworm.errors import ParameterError

EPSILON = 0.4
L0 = 1.0


@st.composite
def gait_strategy(draw, max_n: int = 12, n: int | None = None) -> Gait:
    n = n if n is not None else draw(st.integers(2, max_n))
    a = draw(st.integers(1, n - 1))
    first = draw(st.integers(0, n - 1))
    direction = draw(st.sampled_from(["l", "r"]))
    return Gait(n=n, a=a, start=tuple((first + i) % n for i in range(a)), direction=direction)


def boundary_references(schedule: WaveSchedule, periods: int = 1):
    """The references just at every interval boundary, for one worm, over whole periods."""
    values = []
    for _ in range(periods * schedule.n):
        end = float(schedule.interval_end()[0])
        values.append(schedule.reference(end)[0][0])
        schedule.close_interval(0)
    return np.array(values)


@settings(max_examples=60, deadline=None)
@given(gait_strategy(), st.floats(0.01, 2.0))
def test_references_at_boundaries_take_only_three_values(gait: Gait, frequency: float) -> None:
    schedule = WaveSchedule([gait], [frequency], epsilon=EPSILON, rest_length=L0)
    values = boundary_references(schedule, periods=2)
    allowed = np.array([L0, L0 * (1 + EPSILON), L0 * (1 - EPSILON)])
    distance = np.min(np.abs(values[..., None] - allowed), axis=-1)
    assert np.all(distance < 1e-9)


@settings(max_examples=60, deadline=None)
@given(gait_strategy(), st.floats(0.01, 2.0))
def test_every_link_returns_to_rest_length_each_period(gait: Gait, frequency: float) -> None:
    schedule = WaveSchedule([gait], [frequency], epsilon=EPSILON, rest_length=L0)
    for _ in range(3):
        for _ in range(gait.n):
            schedule.close_interval(0)
        length, rate = schedule.reference(float(schedule.interval_start[0]))
        assert np.allclose(length, L0, atol=1e-12)
        assert np.allclose(rate, 0.0, atol=1e-12)


@settings(max_examples=80, deadline=None)
@given(gait_strategy())
def test_every_point_rests_exactly_a_intervals_per_period(gait: Gait) -> None:
    table = gait.rest_table()
    assert table.shape == (gait.n, gait.n)
    assert np.all(table.sum(axis=0) == gait.a)
    assert np.all(table.sum(axis=1) == gait.a)
    # The resting set moves by one segment per interval, as [22] recommends.
    step = -1 if gait.direction == "r" else 1
    assert np.array_equal(np.roll(table[0], step), table[1 % gait.n])


@settings(max_examples=60, deadline=None)
@given(gait_strategy(), st.floats(0.02, 1.0), st.floats(0.02, 1.0), st.data())
def test_references_are_c1_across_boundaries_with_frequency_changes(
        gait: Gait, f_before: float, f_after: float, data) -> None:
    schedule = WaveSchedule([gait], [f_before], epsilon=EPSILON, rest_length=L0)
    intervals = data.draw(st.integers(1, 2 * gait.n), label="intervals before the change")
    for _ in range(intervals - 1):
        schedule.close_interval(0)
    boundary = float(schedule.interval_end()[0])
    delta = 1e-7
    before, rate_before = (r[0] for r in schedule.reference(boundary - delta))
    at, rate_at = (r[0] for r in schedule.reference(boundary))
    # A gait change is allowed at a period boundary; draw one when we are at one.
    new_gait = None
    if int(schedule.interval[0]) == gait.n - 1:
        new_gait = data.draw(gait_strategy(n=gait.n), label="new gait")
    schedule.close_interval(0, frequency=f_after, gait=new_gait)
    after, rate_after = (r[0] for r in schedule.reference(boundary + delta))
    at_new, rate_at_new = (r[0] for r in schedule.reference(boundary))
    assert np.allclose(at, at_new, atol=1e-12)
    assert np.allclose(rate_at, 0.0, atol=1e-12) and np.allclose(rate_at_new, 0.0, atol=1e-12)
    # Value and derivative continuous: both one-sided changes vanish with delta.
    scale = EPSILON * L0 * gait.n * max(f_before, f_after)
    assert np.max(np.abs(after - before)) < 10 * scale * delta
    assert np.max(np.abs(rate_after - rate_before)) < 1e-3 * scale


@settings(max_examples=40, deadline=None)
@given(gait_strategy(), st.floats(0.05, 1.0), st.integers(1, 4))
def test_mean_velocity_under_perfect_tracking_is_eq13(gait: Gait, frequency: float,
                                                       periods: int) -> None:
    schedule = WaveSchedule([gait], [frequency], epsilon=EPSILON, rest_length=L0)
    for _ in range(periods * gait.n):
        schedule.close_interval(0)
    elapsed = float(schedule.interval_start[0])
    assert elapsed == pytest.approx(periods / frequency)
    displacement, _ = schedule.kinematics(elapsed)
    expected = gaits.mean_velocity(gait.n, gait.a, EPSILON, L0, frequency)
    assert np.allclose(displacement[0] / elapsed, expected, rtol=1e-12)


def test_reference_velocity_is_eq7_sin_squared() -> None:
    gait = Gait(n=5, a=2, start=(0, 1), direction="r")
    f = 0.3
    schedule = WaveSchedule([gait], [f], epsilon=EPSILON, rest_length=L0)
    moving = ~gait.resting(0)
    for tau in np.linspace(0, 1 / (gait.n * f), 7):
        _, velocity = schedule.kinematics(tau)
        expected = EPSILON * L0 * 2 * gait.n * f * math.sin(math.pi * f * gait.n * tau) ** 2
        assert np.allclose(velocity[0][moving], expected)
        assert np.allclose(velocity[0][~moving], 0.0)


def test_all_gaits_counts_and_mirror() -> None:
    for n in (2, 3, 4, 7, 10):
        for a in range(1, n):
            family = gaits.all_gaits(n, a)
            assert len({(g.start, g.direction) for g in family}) == 2 * n
            for g in family:
                assert g.mirror().mirror() == g
                assert g.mirror() in family
                assert np.array_equal(g.mirror().rest_table(), g.rest_table()[:, ::-1])


def test_paper_tables_are_valid_gaits() -> None:
    for n, table in gaits.PAPER_GAITS.items():
        assert sorted(table) == list(range(1, n))
        for a in table:
            g = gaits.paper_gait(n, a)
            assert g is not None and g.a == a
    assert gaits.paper_gait(5, 1) is None
    assert gaits.default_gait(5, 2).start == (0, 1)


def test_f_max_example1_is_the_papers_value() -> None:
    # Paper, Example 1: f_max = 0.147 Hz for N = 10, a = 1, 30 degrees.
    value = gaits.f_max(10, 1, 0.4, 1.0, math.radians(30.0), 9.806)
    assert value == pytest.approx(0.147, abs=5e-4)


def test_f_min_and_f_new_keep_the_mean_velocity() -> None:
    n, eps, l0, slope = 10, 0.4, 1.0, math.radians(30)
    for a in range(1, n - 1):
        f_max_slower = gaits.f_max(n, a + 1, eps, l0, slope)
        f_min = gaits.f_min(n, a, a + 1, f_max_slower)
        assert gaits.mean_velocity(n, a, eps, l0, f_min) == pytest.approx(
            gaits.mean_velocity(n, a + 1, eps, l0, f_max_slower))
        f_old = 0.1
        f_new = gaits.f_new(n, a, a + 1, f_old)
        assert gaits.mean_velocity(n, a + 1, eps, l0, f_new) == pytest.approx(
            gaits.mean_velocity(n, a, eps, l0, f_old))


def test_f_max_needs_an_uphill_slope() -> None:
    with pytest.raises(ParameterError, match="slope"):
        gaits.f_max(10, 1, 0.4, 1.0, 0.0)


@pytest.mark.parametrize("start, message", [((1, 3), "consecutive"), ((1,), "a = 2"),
                                             ((0, 10), "indices")])
def test_bad_start_sets_name_the_value(start, message) -> None:
    with pytest.raises(ParameterError, match=message) as info:
        Gait(n=10, a=2, start=start, direction="r")
    assert "gait.start" in str(info.value)


def test_start_set_wraps_around_and_is_put_in_wave_order() -> None:
    g = Gait(n=10, a=6, start=(0, 9, 8, 7, 6, 5), direction="l")
    assert g.start == (5, 6, 7, 8, 9, 0)
