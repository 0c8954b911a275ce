"""The promises of the errors page (docs/errors.md), class by class (issue 17).

Partial results describe one instant; a complete result is never replaced by a partial one;
a folder in use is locked; only a bare name is a bundled scenario; scores that are not numbers
rank nowhere; every output is checked before the first step; bad input is one line, exit 2.
"""

from __future__ import annotations

import io
import json
import os
import re
import signal
import zipfile
from contextlib import redirect_stderr, redirect_stdout
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from mjworm import cli
from mjworm.core.params import IntegrationParams
from mjworm.engines.mujoco import model as mjcf
from mjworm.errors import ParameterError, UsageError
from mjworm.sim import recording, results, scenario
from mjworm.sim import run as runner
from mjworm.studies import ranking
from mjworm.viz import video
from tests.bodies import BODIES, mean_advance

#: A short valid run of an N = 4 worm on the ODE engine: ``mjworm run example1 SHORT``.
SHORT = BODIES["line"].run_args()[1:]
#: A gain that grows past the stability limit of the explicit step within a fraction of a
#: second (the implicit step is stable at any gain a run reaches).
DIVERGING = BODIES["line"].diverging
DIVERGING_SET = tuple(item for override in DIVERGING for item in ("--set", override))


def run_cli(*argv: str) -> tuple[int, str]:
    """Exit code and stderr of ``mjworm ARGV`` run in this process."""
    err = io.StringIO()
    with redirect_stderr(err), redirect_stdout(io.StringIO()):
        code = cli.main(list(argv))
    return code, err.getvalue()


def assert_one_line(code: int, err: str, *words: str, exit_code: int = 2) -> None:
    assert code == exit_code, err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    for word in words:
        assert word in err, (word, err)


def interrupt_at(t_stop: float):
    """A progress callback that sends this process SIGINT once the run reaches ``t_stop``."""
    sent = []

    def progress(t: float) -> None:
        if t >= t_stop and not sent:
            sent.append(t)
            os.kill(os.getpid(), signal.SIGINT)

    return progress


# -- partial summaries describe one instant; the final state is always recorded ------------

def at_an_instant(summary: dict) -> list[str]:
    """The summary's keys that describe the state at its instant: the maxima up to it, the
    gain and the distances travelled (each body has its own)."""
    return [key for key in summary if key.startswith(("max", "gain")) or
            key.endswith("_distance")]


def test_an_interrupted_summary_describes_the_instant_it_stopped_at(body) -> None:
    sc = body.scenario("duration=20", "integration.record_dt=0.5")
    result = runner.simulate(sc, body.backend, progress=interrupt_at(3.3))
    assert result.interrupted
    s, tr = result.summary, result.trajectory
    t_end = s["t_end"]
    assert 3.3 <= t_end < 20.0 and tr["t"][-1] == t_end  # the stop itself is recorded
    assert np.all(np.diff(tr["t"]) > 0)
    assert s["mean_distance"] == pytest.approx(mean_advance(tr["x"]), rel=1e-12)
    assert s["gain_final"] == tr["gain"][-1] and s["gain_max"] >= s["gain_final"]
    # the maxima cover every step taken: those of a complete run of the same steps
    steps = round(t_end / sc.integration.dt)
    whole = runner.simulate(replace(sc, duration=steps * sc.integration.dt), body.backend,
                            record=False).summary
    assert at_an_instant(s) and {k: s[k] for k in at_an_instant(whole)} == {
        k: whole[k] for k in at_an_instant(whole)}


@pytest.mark.parametrize("record_dt, expected", [(0.3, [0, 0.3, 0.6, 0.9, 1.0]),
                                                 (5.0, [0.0, 1.0])])
def test_the_final_state_is_recorded_when_record_dt_does_not_divide_the_run(
        body, record_dt, expected) -> None:
    sc = body.scenario("duration=1", f"integration.record_dt={record_dt}")
    result = runner.simulate(sc, body.backend)
    t = result.trajectory["t"]
    assert np.allclose(t, expected)
    assert result.summary["t_end"] == pytest.approx(1.0)
    assert result.summary["mean_distance"] == pytest.approx(
        mean_advance(result.trajectory["x"]), rel=1e-12)


@pytest.mark.parametrize("dt, record_dt", [(2e-4, 3e-4), (2e-4, 0.0101), (1e-3, 0.0025)])
def test_a_record_dt_that_is_not_a_multiple_of_dt_is_an_error(dt, record_dt) -> None:
    with pytest.raises(ParameterError) as info:
        IntegrationParams(dt=dt, record_dt=record_dt)
    assert info.value.key == "integration.record_dt" and "multiple" in str(info.value)
    assert f"{dt:g}" in str(info.value)
    IntegrationParams(dt=dt, record_dt=round(record_dt / dt) * dt)  # a multiple is fine


@pytest.mark.parametrize("record_dt", [1.797693134862316e305, 1e13])
def test_a_record_dt_of_too_many_steps_is_an_error_naming_it(record_dt) -> None:
    # found by the fuzz test: record_dt / dt = inf could not be rounded (OverflowError)
    with pytest.raises(ParameterError) as info:
        IntegrationParams(dt=1e-3, record_dt=record_dt)
    assert info.value.key == "integration.record_dt" and "at most" in str(info.value)


def test_a_diverged_run_reports_its_last_finite_instant(body) -> None:
    sc = body.scenario(*body.diverging, "duration=3")
    result = runner.simulate(sc, body.backend, record=False)
    s = result.summary
    assert result.error and "diverged at t = " in result.error
    t_diverged = float(result.error.split("t = ")[1].split(" s")[0])
    assert 0 < s["t_end"] < t_diverged
    assert at_an_instant(s)
    for key in at_an_instant(s):
        assert np.isfinite(s[key]), key
    assert s["gain_max"] >= s["gain_final"] > 0


def test_a_diverged_sweep_point_fails_the_sweep(body, tmp_path) -> None:
    code, err = run_cli("sweep", *body.run_args("duration=1", *body.diverging),
                        "--grid", "ramp.slope_deg=30", "--workers", "1",
                        "--out", str(tmp_path / "sweep"))
    assert_one_line(code, err, "diverged", exit_code=1)
    row = next(iter((tmp_path / "sweep" / "sweep.csv").read_text().splitlines()[1:]))
    assert "diverged" in row


def test_a_full_disk_while_streaming_stops_the_run_with_a_summary(body, tmp_path,
                                                                   monkeypatch) -> None:
    real_open = open
    # bytes the disk takes in all before it is full: one and a half chunks of samples
    sample = runner.simulate(body.scenario("duration=0.1"), body.backend).trajectory
    row = sum(values[0].nbytes for values in sample.values())
    budget = [int(1.5 * recording.CHUNK_SAMPLES * row)]

    class Full(io.FileIO):
        def write(self, data) -> int:
            budget[0] -= len(data)
            if budget[0] < 0:
                raise OSError(28, "No space left on device")
            return super().write(data)

    def full_open(path, mode="r", *args, **kwargs):
        return Full(path, mode.replace("b", "")) if "b" in mode else real_open(
            path, mode, *args, **kwargs)

    monkeypatch.setattr(recording, "open", full_open, raising=False)
    out = tmp_path / "out"
    code, err = run_cli("run", *body.run_args("duration=20"), "--out", str(out))
    assert_one_line(code, err, "No space left", exit_code=1)
    summary = json.loads((out / "summary.json").read_text())
    trajectory = np.load(out / "trajectory.npz")
    assert "No space left" in summary["error"] and 0 < summary["t_end"] < 20
    assert set(trajectory.files) == set(sample)
    assert len(trajectory["t"]) >= 1 and all(
        len(trajectory[k]) == len(trajectory["t"]) for k in trajectory.files)


# -- a complete result is never replaced by a partial one; a folder in use is locked ------

def test_an_interrupted_forced_run_keeps_the_complete_result(body, tmp_path, monkeypatch
                                                            ) -> None:
    out = tmp_path / "out"
    assert run_cli("run", *body.run_args("duration=1"), "--out", str(out))[0] == 0
    before = {name: (out / name).read_bytes() for name in cli.RESULT_FILES}
    simulate = runner.simulate

    def interrupted(sc, backend, **kwargs):
        return simulate(sc, backend, **{**kwargs, "progress": interrupt_at(0.5)})

    monkeypatch.setattr(runner, "simulate", interrupted)
    code, err = run_cli("run", *body.run_args("duration=30"), "--out", str(out), "--force")
    assert_one_line(code, err, "interrupted", str(out / "partial"), exit_code=130)
    assert {name: (out / name).read_bytes() for name in cli.RESULT_FILES} == before
    partial, trajectory, _ = results.read_run(out / "partial")
    assert partial["interrupted"] and partial["t_end"] < 30
    assert trajectory["t"][-1] == partial["t_end"]
    assert not (out / cli.STREAM_NAME).exists()


def test_a_second_run_into_a_folder_in_use_is_refused(tmp_path) -> None:
    from mjworm.cli.options import lock_folder

    out = tmp_path / "busy"
    with lock_folder(out):  # as a running mjworm holds it
        code, err = run_cli("run", "example1", *SHORT, "--set", "duration=1", "--out",
                            str(out), "--force")
        assert_one_line(code, err, str(out), "another mjworm run")
        assert not (out / "summary.json").exists()
    assert run_cli("run", "example1", *SHORT, "--set", "duration=1", "--out", str(out))[0] == 0


# -- only a bare name is looked up among the bundled scenarios -----------------------------

@pytest.mark.parametrize("given", ["sc/example1", "/nonexistent/dir/example1",
                                   "./example1", "example1.toml", "sc/example1/"])
def test_a_path_never_falls_back_to_a_bundled_scenario(tmp_path, monkeypatch, given) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "sc").mkdir()
    (tmp_path / "sc" / "example1.toml").write_text("duration = 0.5\n")
    with pytest.raises(ParameterError) as info:
        scenario.resolve(given)
    assert info.value.key == "scenario"
    assert scenario.load("sc/example1.toml").duration == 0.5  # the file given by its path
    assert scenario.load("example1").duration == 40.0  # a bare name: the bundled one


@pytest.mark.parametrize("kind, reason", [("folder", "is a folder"),
                                          ("loop", "loop of symbolic links")])
def test_a_scenario_path_that_is_no_file_says_what_it_is(tmp_path, kind, reason) -> None:
    path = tmp_path / "x.toml"
    if kind == "folder":
        path.mkdir()
    else:
        path.symlink_to(tmp_path / "x.toml")
    with pytest.raises(ParameterError, match=reason):
        scenario.load(path)


def test_a_byte_order_mark_is_read_as_utf8(tmp_path) -> None:
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbfduration = 2.5\n")
    assert scenario.load(path).duration == 2.5


# -- bad values: one line that names the key and says what is wrong -----------------------

#: (overrides, key, words) of bad values on any body's scenario
EVERY_BODY_BAD_VALUES = [
    (["gait.frequency=nan"], "gait.frequency", ["finite"]),
    (["gait.frequency=-inf"], "gait.frequency", ["finite"]),
    (["duration=1e18"], "duration", ["steps"]),
    (["duration=1e300", "integration.dt=1e-5", "integration.record_dt=1e-5"], "duration",
     ["steps"]),
]
#: the same, of values the line worm's checks find (the transition, the spikes' mass)
LINE_BAD_VALUES = [
    (["transition.enabled=true", "transition.frequency_floor=1e6"],
     "transition.frequency_floor", ["integration.dt"]),
    (["transition.enabled=true", "transition.frequency_floor=2.0"],
     "transition.frequency_floor", ["f_max"]),
    (["worm.mass=1e-300"], "worm.mass", ["too small"]),
    (["worm.mass=1e-200", "worm.stiffness=1e5"], "worm.mass", ["too small"]),
    (["worm.n=4", "transition.enabled=true",
      'transition.gait_table=[{a=2,start=[0,1],direction="r"},{a=2,start=[1,2],direction="l"}]'],
     "transition.gait_table[1].a", ["repeats"]),
]


@pytest.mark.parametrize("task, overrides, key, words", [
    *[(case.task, *row) for case in BODIES.values() for row in EVERY_BODY_BAD_VALUES],
    *[("example1", *row) for row in LINE_BAD_VALUES]])
def test_bad_values_name_the_key(task, overrides, key, words) -> None:
    with pytest.raises(ParameterError) as info:
        scenario.load(task, overrides)
    message = str(info.value)
    assert info.value.key == key, message
    assert "must be a string" not in message and "dt < 0 s" not in message
    for word in words:
        assert word in message


def test_a_run_too_long_to_count_leaves_no_folder(body, tmp_path) -> None:
    out = tmp_path / "out"
    code, err = run_cli("run", *body.run_args("duration=1e18"), "--out", str(out))
    assert_one_line(code, err, "duration")
    assert not out.exists()


@pytest.mark.parametrize("rest_length", [1e300, 1e200, 1e12])
def test_a_model_too_large_for_mujoco_is_a_parameter_error(rest_length) -> None:
    sc = replace(scenario.load("example1"), worm=replace(scenario.load("example1").worm,
                                                         rest_length=rest_length))
    with pytest.raises(ParameterError) as info:
        mjcf.build_model(sc)
    assert info.value.key == "worm.rest_length"


# -- rank: scores that are not numbers rank nowhere ----------------------------------------

def test_scores_that_are_not_numbers_are_not_ranked() -> None:
    rank, tie_class = ranking.tie_ranks(np.array([np.nan, 2.0, 1.0, 1.0, np.inf]),
                                        np.zeros(5, dtype=int))
    assert rank.tolist() == [0, 3, 1, 1, 0]
    assert len({tie_class[0], tie_class[4], tie_class[1], tie_class[2]}) == 4
    assert tie_class[2] == tie_class[3]


def test_rank_refuses_all_zero_weights_and_an_empty_a_list() -> None:
    assert_one_line(*run_cli("rank", "--n", "4", "--weights", "0,0,0"), "weights")
    assert_one_line(*run_cli("rank", "--n", "4", "--a", ""), "--a")
    assert_one_line(*run_cli("rank", "--n", "4", "--a", " , "), "--a")


def test_rank_reports_a_diverged_run_in_one_line(tmp_path) -> None:
    code, err = run_cli("rank", "--n", "4", "--a", "1", *DIVERGING_SET, "--set",
                        "duration=5", "--out", str(tmp_path / "rank"), "--quiet")
    assert_one_line(code, err, "diverged", exit_code=1)
    assert not (tmp_path / "rank" / "ranking.csv").exists()


# -- every output is checked before the first step ------------------------------------------

@pytest.fixture
def no_work(monkeypatch):
    """Make every simulation and benchmark fail loudly: nothing may run."""
    def forbidden(*args, **kwargs):
        raise AssertionError("the work started before the outputs were checked")

    for target, name in ((runner, "simulate"), (runner, "run_loop"), (ranking, "rank"),
                         (ranking, "simulate_loads")):
        monkeypatch.setattr(target, name, forbidden)
    from mjworm.studies import bench, sweep
    monkeypatch.setattr(bench, "measure", forbidden)
    monkeypatch.setattr(sweep, "run_point", forbidden)


def test_outputs_are_checked_before_the_work(body, tmp_path, no_work) -> None:
    afile = tmp_path / "afile"
    afile.write_text("x")
    blocked = afile / "below"  # a folder that cannot be made: its parent is a file
    cases = [
        (["rank", "--n", "4", "--out", str(afile)], "--out"),
        (["rank", "--n", "4", "--out", str(blocked)], "--out"),
        (["sweep", body.task, "--grid", "ramp.slope_deg=20,30", "--out", str(afile)],
         "--out"),
        (["bench", "--out", str(blocked / "b.json")], "--out"),
        (["bench", "--out", str(tmp_path)], "--out"),
        (["run", *body.run_args(), "--out", str(tmp_path / "o"), "--video",
          str(blocked / "v.mp4")], "--video"),
        (["run", *body.run_args(), "--out", str(tmp_path / "o"), "--video",
          str(tmp_path / "v.txt")], "--video"),
        (["run", *body.run_args(), "--out", str(tmp_path / "o"), "--video",
          str(tmp_path)], "--video"),
        (["run", *body.run_args(), "--out", ""], "--out"),
        (["rank", "--n", "4", "--out", ""], "--out"),
    ]
    for argv, flag in cases:
        code, err = run_cli(*argv)
        assert code == 2 and "Traceback" not in err and flag in err, (argv, err)


def test_an_existing_video_is_named_as_the_video(body, tmp_path, no_work) -> None:
    existing = tmp_path / "v.mp4"
    existing.write_bytes(b"old")
    code, err = run_cli("run", *body.run_args(), "--out", str(tmp_path / "o"),
                        "--video", str(existing))
    assert_one_line(code, err, "--video", "--force")
    assert "--out" not in err and existing.read_bytes() == b"old"


def test_a_video_of_absurdly_many_frames_is_refused_before_the_run(body, tmp_path, no_work
                                                                    ) -> None:
    code, err = run_cli("run", *body.run_args("duration=300"), "--out",
                        str(tmp_path / "o"), "--video", str(tmp_path / "big.mp4"),
                        "--speed", "1e-9", "--fps", "1")
    assert_one_line(code, err, "frames", "3e+11")
    with pytest.raises(ParameterError, match="frames"):
        video.frame_times(0.0, 1e4, 60, 1e-3)


# -- files read back: summary.json, trajectory.npz -----------------------------------------

@pytest.fixture(scope="module")
def finished_run(body, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("finished") / "run"
    assert run_cli("run", *body.run_args("duration=1"), "--out", str(out))[0] == 0
    return out


def broken_copy(source: Path, target: Path, name: str, content: bytes) -> Path:
    target.mkdir()
    for file in cli.RESULT_FILES:
        (target / file).write_bytes((source / file).read_bytes())
    (target / name).write_bytes(content)
    return target


def _npz(**arrays) -> bytes:
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    return buffer.getvalue()


@pytest.mark.parametrize("name, make", [
    ("summary.json", lambda s, t: b'{"name": '),
    ("summary.json", lambda s, t: b"[]"),
    ("summary.json", lambda s, t: b"\xff\xfe"),
    ("summary.json", lambda s, t: re.sub(rb'"n": \d+', b'"n": 7', s)),  # another run's N
    ("trajectory.npz", lambda s, t: t[: len(t) // 2]),
    ("trajectory.npz", lambda s, t: b""),
    ("trajectory.npz", lambda s, t: _npz(t=np.arange(3.0))),
], ids=["truncated-json", "not-a-table", "not-utf8", "other-n", "truncated-npz", "empty-npz",
        "missing-arrays"])
def test_plot_and_render_report_a_bad_run_folder_in_one_line(finished_run, tmp_path, name,
                                                               make) -> None:
    source = {f: (finished_run / f).read_bytes() for f in cli.RESULT_FILES}
    folder = broken_copy(finished_run, tmp_path / "bad", name,
                         make(source["summary.json"], source["trajectory.npz"]))
    assert_one_line(*run_cli("plot", str(folder)), str(folder))
    assert_one_line(*run_cli("render", str(folder), str(tmp_path / "v.mp4")), str(folder))
    with pytest.raises(UsageError):
        results.read_run(folder)


def test_render_checks_its_outputs_and_times(finished_run, tmp_path) -> None:
    assert_one_line(*run_cli("render", str(finished_run)), "nothing to do")
    assert_one_line(*run_cli("render", str(finished_run), str(tmp_path / "v.txt")), "v.txt")
    assert_one_line(*run_cli("render", str(finished_run), "--still", "7", str(tmp_path / "a.png")),
                    "outside the run")
    assert_one_line(*run_cli("render", str(finished_run), "--still", "-1",
                             str(tmp_path / "a.png")), "outside the run")
    existing = tmp_path / "old.mp4"
    existing.write_bytes(b"old")
    assert_one_line(*run_cli("render", str(finished_run), str(existing)), "--force")
    assert existing.read_bytes() == b"old"


@pytest.mark.slow
def test_a_framebuffer_too_large_is_blamed_on_the_size(finished_run, tmp_path) -> None:
    code, err = run_cli("render", str(finished_run), "--still", "0.5", str(tmp_path / "a.png"),
                        "--width", "40000", "--height", "40000")
    assert_one_line(code, err, "framebuffer", "--width")
    assert "MUJOCO_GL" not in err


# -- the suite's environments ---------------------------------------------------------------

def test_suite_inputs_are_checked() -> None:
    from mjworm.suite import worm

    for kwargs, key in ((dict(time_limit=float("nan")), "time_limit"),
                        (dict(time_limit=0), "time_limit"),
                        (dict(environment_kwargs={"n_sub_steps": 0}), "n_sub_steps"),
                        (dict(environment_kwargs={"control_timestep": float("nan")}),
                         "control_timestep"),
                        (dict(overrides="worm.n=4"), "overrides")):
        with pytest.raises(ParameterError) as info:
            worm.example1(n=4, **kwargs)
        assert key in info.value.key
    env = worm.example1(n=4)
    env.reset()
    with pytest.raises(ValueError, match="real numbers"):
        env.step(np.full(3, 0.5 + 0.5j))


def test_a_zip_that_is_no_npz_is_reported(finished_run, tmp_path) -> None:
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        archive.writestr("t.npy", b"not an array")
    folder = broken_copy(finished_run, tmp_path / "zip", "trajectory.npz", buffer.getvalue())
    with pytest.raises(UsageError, match="trajectory.npz"):
        results.read_run(folder)

