"""The benchmark's plumbing (its numbers are measured by `mjworm bench`, never asserted)."""

from __future__ import annotations

from mjworm import cli
from mjworm.studies import bench


def test_measurement_rate_is_work_over_the_best_repeat() -> None:
    m = bench.Measurement("x", "steps", 1000, seconds=[0.5, 0.25, 1.0])
    assert m.best == 0.25 and m.rate == 4000.0


def test_timers_time_real_work() -> None:
    sc = bench._scenario(0.01)
    for timer in (bench.raw_step_rate(sc, 50), bench.closed_loop(sc, "ode"),
                  bench.batch_loop(sc, "ode", worms=3), bench.plain_loop(0.01)):
        assert timer() > 0.0


def test_results_format_as_tables() -> None:
    measurements = {"raw": {"unit": "steps", "rate": 3e5, "best_s": 1.0, "seconds": [1.0]},
                    "e2e": {"unit": "runs", "rate": 2.0, "best_s": 0.5, "seconds": [0.5]}}
    results = {"machine": {"cpus": 2}, "measurements": measurements,
               "ratios": {"a / b": 0.66},
               "scaling": {"steps_per_s_by_n": {4: {"ODE": 1e6, "dt": 2e-4}},
                           "worm_steps_per_s_by_batch": {10: {"ODE": 4e6}}}}
    text = bench.format_results(results)
    assert "300,000  steps/s" in text and "0.50  s per run" in text and "0.66" in text


def test_bad_repeats_is_a_usage_error(capsys) -> None:
    assert cli.main(["bench", "--repeats", "0"]) == 2
    assert "argument --repeats: '0': must be an integer >= 1" in capsys.readouterr().err
