"""Parameter sweeps: grid parsing, validation before launch, dask = local, resume after Ctrl-C."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from mjworm.errors import ScenarioError
from mjworm.sim import run as runner
from mjworm.sim import scenario
from mjworm.studies import sweep

# Cheap runs: N = 4, 0.6 s each (3000 steps).
BASE = ("worm.n=4", "duration=0.6", "gait.start=[0]")
GRID = ("ramp.slope_deg=20,30.5", "gait.start=[0],[2]")
VOLATILE = ("wall_time_s", "compile_time_s", "simulation_time_s")  # the timings only


def _stable(rows):
    return [{k: v for k, v in row.items() if k not in VOLATILE} for row in rows]


def _base(body) -> tuple[str, ...]:
    """The overrides of every point of a body's sweep: its case's, 0.6 s."""
    return (*body.overrides, "duration=0.6")


@pytest.fixture(scope="module")
def local_sweep(body, tmp_path_factory):
    """The reference sweep of the body's case on the local process pool."""
    out = tmp_path_factory.mktemp("local")
    return sweep.run_sweep(body.task, GRID, out, base_overrides=_base(body),
                           backend=body.backend, executor="local", workers=2)


def test_split_values_respects_brackets_and_quotes():
    assert sweep.split_values("[0],[1, 2]") == ["[0]", "[1, 2]"]
    assert sweep.split_values('"a,b", c') == ['"a,b"', "c"]
    axis = sweep.parse_grid("transition.gaits=[2,5,8],[1,2]")
    assert axis.key == "transition.gaits"
    assert axis.values == ([2, 5, 8], [1, 2])


@pytest.mark.parametrize("option", ["ramp.slope_deg", "ramp.slope_deg=20,,30", "=1,2"])
def test_bad_grid_syntax_is_an_error(option):
    with pytest.raises(ScenarioError):
        sweep.parse_grid(option)


def test_every_point_is_validated_before_anything_runs(tmp_path):
    with pytest.raises(ScenarioError) as info:
        sweep.run_sweep("example1", ["worm.damping=5,6", "ramp.slope_deg=20,-30"], tmp_path,
                        base_overrides=BASE, backend="ode", workers=1)
    message = str(info.value)
    assert "ramp.slope_deg" in message and "-30" in message
    assert not (tmp_path / sweep.RUNS_DIR).exists()
    with pytest.raises(ScenarioError, match="worm.damping"):
        sweep.run_sweep("example1", ["worm.damping=5,x1"], tmp_path, base_overrides=BASE,
                        backend="ode")


def test_table_rows_hold_each_runs_summary(body, local_sweep):
    rows = local_sweep.rows
    assert [r["run"] for r in rows] == [0, 1, 2, 3]
    assert [(r["ramp.slope_deg"], r["gait.start"]) for r in rows] == [
        (20, "[0]"), (20, "[2]"), (30.5, "[0]"), (30.5, "[2]")]
    # an independent single run of the third point, recorded (a sweep's are not), gives the
    # same summary numbers: the distances, the maxima over every step, the gain, t_end
    sc = scenario.load(body.task, [*_base(body), "ramp.slope_deg=30.5", "gait.start=[0]"])
    summary = runner.simulate(sc, body.backend).summary
    row = rows[2]
    numbers = [k for k, v in summary.items() if k not in VOLATILE
               and isinstance(v, int | float) and not isinstance(v, bool)]
    assert {"mean_distance", "max_abs_actuator_force", "gain_max", "t_end"} <= set(numbers)
    np.testing.assert_equal({k: row[k] for k in numbers}, {k: summary[k] for k in numbers})
    assert row["scenario.ramp.slope_deg"] == 30.5 and row["scenario.worm.n"] == sc.worm.n
    assert row.get("gait_shifts", 0) == 0 and row["error"] is None
    with open(local_sweep.paths["csv"]) as handle:
        table = list(csv.DictReader(handle))
    assert len(table) == 4 and float(table[2]["head_distance"]) == row["head_distance"]


def test_parquet_table_matches_csv(local_sweep):
    pq = pytest.importorskip("pyarrow.parquet")
    table = pq.read_table(local_sweep.paths["parquet"]).to_pylist()
    np.testing.assert_equal(_stable(table), _stable(local_sweep.rows))


def test_dask_local_cluster_gives_the_same_table(body, local_sweep, tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        with distributed.Client(cluster) as client:
            result = sweep.run_sweep(body.task, GRID, tmp_path, base_overrides=_base(body),
                                     backend=body.backend, executor="dask", scheduler=client)
    assert result.ran == 4
    np.testing.assert_equal(_stable(result.rows), _stable(local_sweep.rows))


@pytest.mark.slow
def test_interrupted_sweep_resumes_with_identical_results(body, local_sweep, tmp_path):
    finished = []

    def interrupt_after_two(point, summary):
        finished.append(point.run_id)
        if len(finished) == 2:
            raise KeyboardInterrupt

    run = dict(base_overrides=_base(body), backend=body.backend)
    with pytest.raises(KeyboardInterrupt):
        sweep.run_sweep(body.task, GRID, tmp_path, **run, workers=1,
                        on_result=interrupt_after_two)
    kept = {p.stem: p.read_text() for p in (tmp_path / sweep.RUNS_DIR).glob("*.json")}
    assert sorted(kept) == sorted(finished)
    assert not (tmp_path / sweep.TABLE_CSV).exists()

    result = sweep.run_sweep(body.task, GRID, tmp_path, **run, workers=2)
    assert (result.resumed, result.ran) == (2, 2)
    for run_id, text in kept.items():  # finished runs were read back, not re-run
        assert (tmp_path / sweep.RUNS_DIR / f"{run_id}.json").read_text() == text
    np.testing.assert_equal(_stable(result.rows), _stable(local_sweep.rows))
    again = sweep.run_sweep(body.task, GRID, tmp_path, **run)
    assert (again.resumed, again.ran) == (4, 0)
    np.testing.assert_equal(again.rows, result.rows)
    assert Path(again.paths["csv"]).read_text() == Path(result.paths["csv"]).read_text()


@pytest.mark.slow
def test_ctrl_c_on_the_command_line_keeps_finished_runs(tmp_path):
    """SIGINT to a real ``mjworm sweep`` (and its pool) midway; the rerun completes the table."""
    command = [sys.executable, "-m", "mjworm", "sweep", "example1", "--backend", "ode",
               "--workers", "1", "--out", str(tmp_path), "--quiet"]
    for assignment in BASE:
        command += ["--set", assignment]
    # Runs long enough to interrupt one midway (the compiled loop does ~1e5-1e6 steps/s).
    slow = ["--set", "duration=300.0"]
    for option in GRID:
        command += ["--grid", option]
    process = subprocess.Popen(command + slow, start_new_session=True,
                               stderr=subprocess.PIPE, text=True)
    runs = tmp_path / sweep.RUNS_DIR
    give_up = time.monotonic() + 600  # a guard against a hang, not a speed requirement
    while not list(runs.glob("*.json")) and process.poll() is None \
            and time.monotonic() < give_up:
        time.sleep(0.05)
    os.killpg(process.pid, signal.SIGINT)
    _, stderr = process.communicate(timeout=600)
    finished = sorted(p.stem for p in runs.glob("*.json"))
    if process.returncode == 0:
        pytest.fail("the sweep finished before it could be interrupted")
    assert process.returncode == 130, stderr
    assert "resume" in stderr
    assert 1 <= len(finished) < 4
    records = [json.loads((runs / f"{r}.json").read_text()) for r in finished]
    assert all(not r["summary"].get("interrupted") for r in records)
    assert all(r["summary"]["t_end"] == pytest.approx(300.0) for r in records)
    resumed = subprocess.run(command + slow, capture_output=True, text=True, timeout=600)
    assert resumed.returncode == 0, resumed.stderr
    with open(tmp_path / sweep.TABLE_CSV) as handle:
        table = list(csv.DictReader(handle))
    assert len(table) == 4
    kept = {r["id"]: r["summary"]["head_distance"] for r in records}
    for row in table:
        if row["id"] in kept:
            assert float(row["head_distance"]) == kept[row["id"]]


def _children(pid: int) -> list[int]:
    """The process ids of ``pid``'s children (Linux)."""
    text = Path(f"/proc/{pid}/task/{pid}/children").read_text()
    return [int(word) for word in text.split()]


def _running(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return False
    return state not in ("Z", "X")


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("target", ["main process", "process group", "SIGTERM", "SIGKILL"])
def test_an_interrupted_sweep_stops_its_workers_and_exits(tmp_path, target):
    """Issue 33: SIGINT to ``mjworm sweep`` alone (as ``kill -INT``) left its workers
    computing their points to the end, and the sweep waited for them at exit (minutes).
    Now it ends its workers and exits with 130, keeping the runs that finished; with the
    signal to the whole group (a terminal's Ctrl-C) too."""
    command = [sys.executable, "-m", "mjworm", "sweep", "example1", "--backend", "ode",
               "--workers", "2", "--out", str(tmp_path), "--quiet",
               "--set", "worm.n=4", "--set", "gait.start=[0]",
               # a short point that finishes, and two that would run for hours
               "--grid", "duration=0.5,1e6,2e6"]
    process = subprocess.Popen(command, start_new_session=True, stderr=subprocess.PIPE,
                               text=True)
    runs = tmp_path / sweep.RUNS_DIR
    give_up = time.monotonic() + 600  # a guard against a hang, not a speed requirement
    while not list(runs.glob("*.json")) and process.poll() is None \
            and time.monotonic() < give_up:
        time.sleep(0.05)
    assert process.poll() is None, process.communicate()[1]
    workers = _children(process.pid)
    if target == "process group":
        os.killpg(process.pid, signal.SIGINT)
    else:
        process.send_signal(getattr(signal, target, signal.SIGINT))
    try:
        _, stderr = process.communicate(timeout=120)  # generous: it takes about a second
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)
        process.communicate()
        pytest.fail("the interrupted sweep was still running 120 s after the signal")
    if target == "SIGKILL":  # nothing to say, but its workers end with it
        assert process.returncode == -signal.SIGKILL
    else:
        assert process.returncode == 130, stderr
        assert "1 finished run(s) are kept" in stderr, stderr
    assert len(list(runs.glob("*.json"))) == 1
    give_up = time.monotonic() + 60
    while any(_running(pid) for pid in workers) and time.monotonic() < give_up:
        time.sleep(0.05)
    assert not [pid for pid in workers if _running(pid)], "a worker computes on"


@pytest.mark.parametrize("summary", [None, [], "text", 3])
def test_a_damaged_finished_record_is_run_again(summary, tmp_path) -> None:
    """Issue 33: a kept run whose summary is not a dict was read back, and the table then
    failed on it; it is run again instead."""
    axes = [sweep.parse_grid("ramp.slope_deg=20")]
    point = sweep.grid_points("example1", axes, BASE, "ode")[0]
    path = sweep.run_path(tmp_path, point)
    path.parent.mkdir(parents=True)
    path.write_text(json.dumps({"id": point.run_id, "summary": summary}))
    assert sweep.load_finished(tmp_path, point) is None
