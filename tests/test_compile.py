"""Compile time: measured apart from the simulation, announced once, and done ahead by
``mjworm compile`` (the warm-up of every bundled scenario that ``make setup`` runs)."""

from __future__ import annotations

import pytest
from numba import njit

from mjworm import cli
from mjworm.core.kernel import compile_clock
from mjworm.sim import run as runner
from mjworm.sim import scenario, warmup

SHORT = ["--backend", "ode", "--set", "duration=0.5", "--quiet"]


def test_the_clock_counts_a_compile_once_and_not_a_compiled_call() -> None:
    @njit(cache=False)
    def triple(x):
        return 3 * x

    started = []
    with compile_clock(lambda: started.append(True)) as clock:
        assert triple(2) == 6
    assert clock.seconds > 0 and started == [True]
    with compile_clock(lambda: started.append(False)) as again:
        assert triple(5) == 15  # compiled already: nothing to count, nothing announced
    assert again.seconds == 0.0 and started == [True]


def test_the_summary_holds_compile_and_simulation_time_after_the_wall_time() -> None:
    result = runner.simulate(scenario.load("example1", ["duration=0.5"]), "ode")
    summary = result.summary
    keys = list(summary)
    at = keys.index("wall_time_s")
    assert keys[at + 1:at + 3] == ["compile_time_s", "simulation_time_s"]
    assert summary["compile_time_s"] >= 0.0
    assert 0.0 <= summary["simulation_time_s"] <= summary["wall_time_s"]


def test_a_run_that_compiles_says_so_once_and_reports_it_apart(tmp_path, monkeypatch,
                                                              capsys) -> None:
    simulate = runner.simulate

    def compiling(sc, backend, **kwargs):
        assert kwargs["on_compile"] is not None
        kwargs["on_compile"]()  # as numba starts compiling the first kernel
        result = simulate(sc, backend, **kwargs)
        result.summary["compile_time_s"] = 12.3
        return result

    monkeypatch.setattr(runner, "simulate", compiling)
    argv = ["run", "example1", *SHORT[:-1], "--out", str(tmp_path / "out")]
    assert cli.main(argv) == 0
    captured = capsys.readouterr()
    notices = [line for line in captured.err.splitlines() if "compiling kernels once" in line]
    assert notices == [f"mjworm: compiling kernels once, about {cli.run.FIRST_COMPILE_S} s "
                       "(cached afterwards; `mjworm compile` does it ahead of time)"]
    first = captured.out.splitlines()[0]
    assert first.endswith("(and 12.3 s compiling kernels, once)"), first


def test_a_quiet_run_asks_for_no_notice(tmp_path, monkeypatch) -> None:
    simulate = runner.simulate
    seen = []

    def record(sc, backend, **kwargs):
        seen.append(kwargs["on_compile"])
        return simulate(sc, backend, **kwargs)

    monkeypatch.setattr(runner, "simulate", record)
    assert cli.main(["run", "example1", *SHORT, "--out", str(tmp_path / "out")]) == 0
    assert seen == [None]


def test_the_warm_up_is_short_and_changes_slope_at_once() -> None:
    sc = warmup.warmup_scenario("example3")
    assert sc.duration == warmup.WARMUP_DURATION
    assert [c.at_mean_distance for c in sc.ramp.changes] == [0.01, 0.02]
    assert [c.slope_deg for c in sc.ramp.changes] == [60.0, 30.0]


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["ode", "mujoco"])
def test_after_the_warm_up_a_whole_example_compiles_nothing(backend) -> None:
    """What ``mjworm compile`` compiles covers a full run (interval ends, shifts, both slope
    changes): the first ``mjworm run example3`` after ``make setup`` compiles no kernel."""
    warmup.compile_kernels([backend], names=["example3"])
    with compile_clock() as clock:
        result = runner.simulate(scenario.load("example3"), backend, record=False)
    assert len(result.summary["slope_changes"]) == 2 and len(result.summary["gait_changes"]) > 3
    assert clock.seconds == 0.0
    assert result.summary["compile_time_s"] == 0.0


def test_compile_numbers_each_step_before_it_runs(capsys) -> None:
    """``mjworm compile`` prints "kernel k of m" when a step starts (so a long compile is not
    silent) and what it took when it ends: k counts 1..m, m is every scenario on the engine
    plus the snake tasks' readings."""
    assert cli.main(["compile", "--backend", "ode"]) == 0
    lines = capsys.readouterr().out.splitlines()
    steps = [line for line in lines if line.lstrip().startswith("kernel ")]
    m = len(scenario.list_tasks()) + 1
    assert [line.split()[1:4] for line in steps] == [[str(k), "of", str(m)]
                                                    for k in range(1, m + 1)]
    assert all(line.rstrip().endswith("s in all") for line in steps)
    assert [line.split()[4] for line in steps[:-1]] == list(scenario.list_tasks())


def test_compile_kernels_calls_starting_before_report() -> None:
    calls: list[tuple] = []
    warmup.compile_kernels(["ode"], names=["example1"],
                           starting=lambda k, m, what: calls.append(("start", k, m)),
                           report=lambda text: calls.append(("done", text.split()[0])))
    assert calls == [("start", 1, 2), ("done", "compiled"), ("start", 2, 2), ("done", "compiled")]
