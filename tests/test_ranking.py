"""Gait ranking (eq. 8-9): the weighting against hand-computed values, windows, mirror ties."""

from __future__ import annotations

import csv
import json
import types

import numpy as np
import pytest

from mjworm import cli
from mjworm.core import gait
from mjworm.errors import ParameterError
from mjworm.studies import ranking
from mjworm.studies.ranking import RankingParams, WindowMaxima


def test_load_weight_by_hand():
    maxima = WindowMaxima(gain=np.array([10.0, 20.0]),
                          spike=np.array([[1.0, 2.0, 0.0], [3.0, 0.0, 1.0]]),
                          actuator=np.array([[1.0, -2.0], [2.0, 0.5]]))
    # w1 k^2 + w2 sum F^2 + w3 sum u^2 with w = 1, 4, 4
    expected = [100 + 4 * (1 + 4) + 4 * (1 + 4), 400 + 4 * (9 + 1) + 4 * (4 + 0.25)]
    np.testing.assert_allclose(ranking.load_weight(maxima), expected, rtol=1e-15)
    other = RankingParams(weight_gain=2.0, weight_spike=0.0, weight_actuator=1.0)
    np.testing.assert_allclose(ranking.load_weight(maxima, other), [205.0, 804.25],
                               rtol=1e-15)


def test_scaled_weights_by_hand():
    # two groups (a = 1 and a = 2); each scales by its own minimum
    w_t = np.array([2.0, 4.0, 10.0, 5.0])
    w_s = np.array([3.0, 3.0, 6.0, 12.0])
    t_sc, s_sc, total = ranking.scaled_weights(w_t, w_s, np.array([1, 1, 2, 2]))
    np.testing.assert_allclose(t_sc, [1.0, 2.0, 2.0, 1.0])
    np.testing.assert_allclose(s_sc, [1.0, 1.0, 1.0, 2.0])
    # (T + S)/2 + T/S + S/T
    np.testing.assert_allclose(total, [3.0, 1.5 + 2.5, 1.5 + 2.5, 1.5 + 2.5])


def test_tie_ranks_share_the_rank_within_tolerance():
    values = np.array([3.0, 3.0 * (1 + 1e-12), 2.0, 5.0, 1.0, 1.0 + 1e-3])
    groups = np.array([1, 1, 1, 1, 2, 2])
    rank, tie_class = ranking.tie_ranks(values, groups, rtol=1e-8)
    assert rank.tolist() == [2, 2, 1, 4, 1, 2]
    assert tie_class[0] == tie_class[1] and len(set(tie_class.tolist())) == 5


def test_windows_follow_each_gaits_period():
    """Transient (0, T_b], stationary [t_end - T_b, t_end], per worm, on a synthetic signal."""
    periods = np.array([1.0, 2.0])
    hook = ranking.WindowedLoads(periods, t_end=4.0, n=2)
    for t in np.arange(1, 9) * 0.5:
        gain = np.array([t, 10.0 - t])
        loop = types.SimpleNamespace(gain=gain)
        spike = np.array([[t, 0.0], [0.0, 8.0 - t]])
        hook(t, None, loop, spike, np.array([[-t], [t]]))
    transient, stationary = hook.maxima("transient"), hook.maxima("stationary")
    np.testing.assert_allclose(transient.gain, [1.0, 9.5])
    np.testing.assert_allclose(stationary.gain, [4.0, 8.0])
    np.testing.assert_allclose(transient.spike, [[1.0, 0.0], [0.0, 7.5]])
    np.testing.assert_allclose(stationary.spike, [[4.0, 0.0], [0.0, 6.0]])
    np.testing.assert_allclose(transient.actuator, [[1.0], [2.0]])


def test_bad_ranking_input_names_the_value():
    with pytest.raises(ParameterError, match="ranking.actuator_load"):
        RankingParams(actuator_load="signed")
    with pytest.raises(ParameterError, match="--a"):
        ranking.gaits_to_rank(4, [4])
    with pytest.raises(ParameterError, match="transition.enabled"):
        ranking.ranking_scenario(4, ["transition.enabled=true"])
    with pytest.raises(ParameterError, match="--n"):
        ranking.ranking_scenario(4, ["worm.n=5"])
    sc = ranking.ranking_scenario(4, ["duration=1"])
    with pytest.raises(ParameterError, match="duration"):
        ranking.rank(sc, [1])


@pytest.fixture(scope="module")
def mirror_batch():
    """N = 5, a = 2: all 10 gaits, 6 s (about 2 periods), with the default |u| load."""
    sc = ranking.ranking_scenario(5, ["duration=6"])
    return ranking.simulate_loads(sc, ranking.gaits_to_rank(5, [2]))


def test_mirror_pairs_have_identical_loads(mirror_batch):
    """The head-tail mirror image swaps point i with N-1-i and tension with compression."""
    index = {g: i for i, g in enumerate(mirror_batch.gaits)}
    for window in (mirror_batch.transient, mirror_batch.stationary):
        for i, g in enumerate(mirror_batch.gaits):
            j = index[g.mirror()]
            assert window.gain[i] == pytest.approx(window.gain[j], rel=1e-10, abs=0)
            np.testing.assert_allclose(window.spike[i], window.spike[j][::-1], rtol=1e-10,
                                       atol=1e-9)
            np.testing.assert_allclose(window.actuator[i], window.actuator[j][::-1],
                                       rtol=1e-10)
            # and the pair is not trivially alike: other gaits differ
            k = (i + 1) % len(mirror_batch.gaits)
            if mirror_batch.gaits[k] != g.mirror():
                assert abs(window.gain[i] - window.gain[k]) > 1e-6 * window.gain[i] \
                    or not np.allclose(window.spike[i], window.spike[k])


def test_mirror_pairs_tie_and_signed_loads_break_the_tie(mirror_batch):
    rows, discrepancy = ranking.rank_loads(mirror_batch)
    assert discrepancy < 1e-10
    assert all(row["mirror_tied"] for row in rows)
    assert all(len(row["tied_with"]) >= 1 for row in rows)
    assert sorted({row["rank"] for row in rows}) == [1, 3, 5, 7, 9]
    sc = ranking.ranking_scenario(5, ["duration=6"])
    signed = ranking.rank(sc, [2], params=RankingParams(actuator_load="tension"))
    assert not any(row["mirror_tied"] for row in signed.rows)


@pytest.fixture(scope="module")
def rank_n4(tmp_path_factory):
    """``mjworm rank --n 4`` at 20 s (the ranks at 20 s equal those at 40 s for N = 4)."""
    out = tmp_path_factory.mktemp("rank4")
    code = cli.main(["rank", "--n", "4", "--set", "duration=20", "--backend", "ode",
                     "--out", str(out), "--quiet"])
    assert code == 0
    return out


def test_rank_n4_writes_the_whole_table(rank_n4):
    with open(rank_n4 / "ranking.csv") as handle:
        table = list(csv.DictReader(handle))
    assert len(table) == 3 * 8
    for column in ("a", "start", "direction", "W_T", "W_S", "W_tot", "rank", "tied_with"):
        assert column in table[0]
    data = json.loads((rank_n4 / "ranking.json").read_text())
    assert len(data["rows"]) == 24 and data["n"] == 4
    for a in (1, 2, 3):
        rows = [r for r in data["rows"] if r["a"] == a]
        assert len(rows) == 8
        assert min(r["W_T_sc"] for r in rows) == 1.0 and min(r["W_S_sc"] for r in rows) == 1.0
        assert all(r["W_tot"] >= 3.0 for r in rows)  # x/2 + 1/x + ... >= 3 when both >= 1
        best = [r for r in rows if r["rank"] == 1]
        assert len(best) == 2  # a mirror pair, tied
        assert gait.Gait(n=4, a=a, start=tuple(best[0]["start"]),
                         direction=best[0]["direction"]).mirror().label == best[1]["label"]


def test_rank_n4_against_table_1(rank_n4, capsys):
    """Report how many of Table 1's gaits the ranking reproduces (a mirror tie counts)."""
    data = json.loads((rank_n4 / "ranking.json").read_text())
    comparison = {c["a"]: c for c in data["comparison"]}
    with capsys.disabled():
        print(f"\nN=4 ranking (20 s): reproduces {data['paper_matches']} of "
              f"{data['paper_compared']} of Table 1; paper's ranks "
              f"{[comparison[a]['paper_rank'] for a in (1, 2, 3)]}")
    assert data["paper_compared"] == 3
    assert data["paper_matches"] == sum(1 for c in comparison.values() if c["match"])
    # Table 1, a = 3: A0 = {3,0,1}, dir = r (regression floor: it is reproduced, with its
    # mirror {2,3,0}, l)
    assert comparison[3]["match"]
    assert sorted(comparison[3]["best"]) == sorted(["A0={3,0,1}, dir=r", "A0={2,3,0}, dir=l"])


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["ode", "mujoco"])
def test_idle_span_runs_compiled_with_the_same_maxima(backend, monkeypatch):
    """Between the windows the ranking runs compiled; the maxima equal per-step stepping."""
    sc = ranking.ranking_scenario(5, ["duration=8"])
    family = ranking.gaits_to_rank(5, [1, 3])
    compiled = ranking.simulate_loads(sc, family, backend)
    monkeypatch.delattr(ranking.WindowedLoads, "idle_span")
    stepwise = ranking.simulate_loads(sc, family, backend)
    for window in ("transient", "stationary"):
        a, b = getattr(compiled, window), getattr(stepwise, window)
        for field in ("gain", "spike", "actuator"):
            np.testing.assert_allclose(getattr(a, field), getattr(b, field), rtol=1e-12,
                                       atol=1e-12)


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["ode", "mujoco"])
def test_threads_do_not_change_the_loads(backend):
    """Shards in threads are the same worms as one batch: the maxima agree to rounding."""
    sc = ranking.ranking_scenario(4, ["duration=5"])
    family = ranking.gaits_to_rank(4, [1, 2])
    one = ranking.simulate_loads(sc, family, backend, threads=1)
    three = ranking.simulate_loads(sc, family, backend, threads=3)
    for window in ("transient", "stationary"):
        a, b = getattr(one, window), getattr(three, window)
        for field in ("gain", "spike", "actuator"):
            np.testing.assert_allclose(getattr(a, field), getattr(b, field), rtol=1e-12,
                                       atol=1e-12)
