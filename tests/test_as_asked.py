"""Issue 25, "a result is what was asked, or an error", and "an interrupt ends the program
promptly" for the sweep's validation: nothing is rounded, widened or drawn blank silently."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mjworm import cli
from mjworm.errors import ParameterError, ScenarioError
from mjworm.sim import results, scenario
from mjworm.sim import run as runner
from mjworm.studies import sweep
from tests.test_promises import SHORT, assert_one_line, run_cli


@settings(max_examples=60, deadline=None)
@given(steps=st.integers(1, 10**6), dt=st.sampled_from([1e-3, 2e-4, 6.5e-4, 7e-4, 0.01]),
       offset=st.floats(0.01, 0.99))
def test_a_duration_between_two_steps_is_refused(steps, dt, offset) -> None:
    """Up to 10^6 steps a hundredth of a step is beyond the rounding tolerance (1e-9 of the
    step count, as for record_dt)."""
    sc = scenario.load("example1")
    sc = replace(sc, integration=replace(sc.integration, dt=dt, record_dt=dt),
                 duration=(steps + offset) * dt)
    with pytest.raises(ParameterError, match=r"^duration = .*multiple of integration.dt"):
        scenario.step_count(sc)
    exact = replace(sc, duration=steps * dt)  # a whole number of steps, within rounding
    assert scenario.step_count(exact) == steps


def test_the_cli_refuses_1_0005_s_at_1_ms() -> None:
    code, err = run_cli("run", "example1", *SHORT, "--set", "duration=1.0005")
    assert_one_line(code, err, "duration = 1.0005", "integration.dt = 0.001", "1.001")


def test_every_bundled_scenario_is_a_whole_number_of_steps() -> None:
    for name in scenario.list_tasks():
        sc = scenario.load(name)
        assert scenario.step_count(sc) * sc.integration.dt == pytest.approx(sc.duration)


def test_an_empty_gait_list_is_refused_where_a_user_writes_it(tmp_path) -> None:
    code, err = run_cli("run", "example3", *SHORT, "--set", "transition.gaits=[]")
    assert_one_line(code, err, "transition.gaits = []", "at least one gait", "leave it out")
    path = tmp_path / "s.toml"
    path.write_text("[transition]\nenabled = true\ngaits = []\n")
    with pytest.raises(ScenarioError, match=r"^transition.gaits = \[\]"):
        scenario.load(path)
    # what to_dict writes (an empty list for "all") still reads back, e.g. from a summary
    sc = scenario.load("example1")
    assert scenario.to_dict(sc)["transition"]["gaits"] == []
    assert scenario.from_dict(scenario.to_dict(sc)) == sc


def _nan_run(folder, how: str) -> None:
    with np.load(folder / "trajectory.npz") as data:
        arrays = {k: data[k] for k in data.files}
    if how == "all":
        for key in arrays:
            if key != "t":
                arrays[key] = np.full_like(arrays[key], np.nan, dtype=float)
    else:  # one value, in the middle of the run
        arrays["v"] = arrays["v"].astype(float)
        arrays["v"][len(arrays["v"]) // 2, 1] = np.nan
    np.savez(folder / "trajectory.npz", **arrays)


@pytest.fixture
def finished(body, tmp_path):
    """A finished 1 s run of the body's case, in its folder."""
    out = tmp_path / "run"
    assert run_cli("run", *body.run_args("duration=1"), "--out", str(out))[0] == 0
    return out


@pytest.mark.parametrize("how", ["all", "one"])
@pytest.mark.parametrize("command", ["plot", "render", "view"])
def test_a_trajectory_not_finite_is_refused_not_drawn_blank(finished, tmp_path, how,
                                                            command) -> None:
    _nan_run(finished, how)
    argv = {"plot": ["plot", str(finished)],
            "render": ["render", str(finished), str(tmp_path / "v.mp4")],
            "view": ["view", str(finished), "--port", "1"]}[command]
    if command == "view":
        pytest.importorskip("mujoco.studio", reason="needs MuJoCo Studio")
    code, err = run_cli(*argv)
    assert_one_line(code, err, "trajectory.npz", "not finite")
    assert not list(tmp_path.rglob("*.png")) and not (tmp_path / "v.mp4").exists()


def test_a_diverged_run_still_reads_back(body, tmp_path) -> None:
    """Samples after the last finite instant (a diverged run's) may be NaN; plot draws the
    finite ones."""
    out = tmp_path / "diverged"
    code, _ = run_cli("run", *body.run_args(*body.diverging, "duration=5"), "--out", str(out))
    assert code == cli.EXIT_FAILED
    summary, trajectory, _ = results.read_run(out)
    assert "error" in summary and 0 < summary["t_end"] < 5
    assert run_cli("plot", str(out))[0] == 0
    assert results.nonfinite_problem(trajectory, summary["t_end"], body=body.body) == ""
    assert results.nonfinite_problem(trajectory, math.nan, body=body.body) != ""


@pytest.mark.parametrize(("host", "words"), [
    ("999.1.1.1", ["--host 999.1.1.1", "not an address"]),
    ("no-such-host.invalid", ["--host no-such-host.invalid", "not an address"]),
    ("192.0.2.1", ["--host 192.0.2.1", "not an address of this machine"]),
])
def test_view_names_a_bad_host(host, words) -> None:
    code, err = run_cli("view", "example1", "--host", host)
    assert_one_line(code, err, *words)
    assert "in use" not in err


@pytest.mark.parametrize("host", ["", " ", "\t", "\n"])
def test_an_empty_or_blank_host_is_refused_not_every_network(host) -> None:
    """Issue 33: ``--host ''`` (an unset $HOST) listened on every interface."""
    from mjworm.cli import view
    from mjworm.errors import UsageError

    with pytest.raises(UsageError, match="must not be empty or blank.*0.0.0.0"):
        view.check_host(host)  # before: passed, and the viewer served every network


@pytest.mark.parametrize("host", ["", "  ", None, 8080])
def test_the_viewer_api_refuses_an_empty_host(host) -> None:
    pytest.importorskip("mujoco.studio")
    from mjworm.viz import viewer

    session = viewer.live_session(scenario.load("example1", ["duration=1"]))
    with pytest.raises(ParameterError, match="^host = "):
        viewer.serve_web(session, host=host, run_for=0.1)


def test_every_interface_written_out_is_still_allowed() -> None:
    from mjworm.cli import view

    view.check_host("0.0.0.0")


def test_a_bad_grid_value_is_found_before_the_product(monkeypatch) -> None:
    """A 300 x 300 grid whose bad value is last: no point is loaded before the report."""
    monkeypatch.setattr(sweep, "from_input", lambda *a: pytest.fail("expanded the product"))
    good = ",".join(f"{20 + 0.01 * i:.2f}" for i in range(300))
    bad = ",".join(f"{1 + 0.01 * i:.2f}" for i in range(299)) + ",-1"
    axes = [sweep.parse_grid(f"ramp.slope_deg={good}"), sweep.parse_grid(f"worm.mass={bad}")]
    with pytest.raises(ScenarioError, match=r"^worm.mass = -1.0: .*\(--grid worm.mass=-1\)"):
        sweep.grid_points("example1", axes)


@pytest.mark.parametrize(("grid", "key"), [
    (["worm.n=4,abc"], "worm.n"), (["transition.gaits=[]"], "transition.gaits"),
    (["worm.nn=3"], "worm.nn"), (["wrm.n=3"], "wrm.n"), (["gait.direction=l,x"],
                                                          "gait.direction"),
    (["integration.dt=1e-3,-1"], "integration.dt"), (["duration=1,abc"], "duration"),
])
def test_each_bad_grid_value_is_named(monkeypatch, grid, key) -> None:
    monkeypatch.setattr(sweep, "from_input", lambda *a: pytest.fail("expanded the product"))
    with pytest.raises(ScenarioError, match=rf"^{key} = "):
        sweep.grid_points("example1", [sweep.parse_grid(g) for g in grid])


def test_values_right_only_together_are_not_refused_early() -> None:
    """gait.a = 2 needs a start of two points: valid with the other axis, so only the
    product decides (and it refuses just the combinations that are wrong)."""
    axes = [sweep.parse_grid("gait.a=1,2"), sweep.parse_grid("gait.start=[1],[1,2]")]
    with pytest.raises(ScenarioError, match=r"grid point gait.a=1, gait.start=\[1,2\]"):
        sweep.grid_points("example1", axes)
    axes = [sweep.parse_grid("worm.n=4,7"), sweep.parse_grid("integration.dt=1e-3,5e-4")]
    points = sweep.grid_points("example1", axes, ["gait.a=1", "gait.start=[0]"])
    assert len(points) == 4


def test_simulate_refuses_a_bad_backend_before_any_work() -> None:
    with pytest.raises(ValueError, match="^backend = 'bullet'"):
        runner.simulate(scenario.load("example1"), "bullet")


# -- issue 33, class 8: folders read back are checked for consistency ------------------------

@pytest.fixture(scope="module")
def finished_run(tmp_path_factory):
    """A finished run folder (example1, N = 4, 0.5 s) and its files' bytes."""
    folder = tmp_path_factory.mktemp("finished")
    sc = scenario.load("example1", ["worm.n=4", "gait.start=[0]", "duration=0.5"])
    results.write_outputs(runner.simulate(sc, "ode"), folder)
    return folder


def _damaged_copy(source, target, *, summary=None, arrays=None):
    """A copy of the run folder ``source`` in ``target`` with summary fields and trajectory
    arrays replaced (a callable gets the old value)."""
    import json
    import shutil

    shutil.copytree(source, target)
    if summary:
        data = json.loads((target / "summary.json").read_text())
        data.update({k: v(data[k]) if callable(v) else v for k, v in summary.items()})
        (target / "summary.json").write_text(json.dumps(data))
    if arrays:
        with np.load(target / "trajectory.npz") as archive:
            data = {k: archive[k] for k in archive.files}
        data.update({k: v(data[k]) if callable(v) else v for k, v in arrays.items()})
        np.savez(target / "trajectory.npz", **data)
    return target


def _first(values: np.ndarray) -> np.ndarray:
    return values[:1]


INCONSISTENT_RUNS = {
    "t_end past the trajectory": ({"t_end": lambda t: t + 100.0}, None, "t_end"),
    "t_end negative": ({"t_end": -1.0}, None, "t_end"),
    "t_end before the last sample": ({"t_end": lambda t: t / 2}, None, "last sample"),
    "t_end past the last sample of a diverged run": (
        {"t_end": lambda t: t + 100.0, "error": "simulation diverged"}, None, "t_end"),
    "one sample": (None, "one", "1 sample"),
    "complex x": (None, {"x": lambda x: x + 1e-3j}, "real numbers"),
    "complex t": (None, {"t": lambda t: t + 0j}, "t "),
    "boolean spike_force": (None, {"spike_force": lambda f: f > 0}, "real numbers"),
}


@pytest.mark.parametrize("case", sorted(INCONSISTENT_RUNS))
def test_an_inconsistent_run_folder_is_refused_by_every_reader(case, finished_run, tmp_path,
                                                               capsys) -> None:
    """Issue 33: plot and render read a summary whose t_end lay 100 s past a 22 s trajectory,
    a negative t_end, a one-sample trajectory, a complex x (its imaginary part dropped)."""
    import warnings

    from mjworm.errors import UsageError
    from mjworm.viz import render

    summary, arrays, words = INCONSISTENT_RUNS[case]
    if arrays == "one":
        arrays = {k: _first for k in results.trajectory_fields()}
    folder = _damaged_copy(finished_run, tmp_path / "run", summary=summary, arrays=arrays)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a ComplexWarning is no answer
        with pytest.raises(UsageError, match=words.replace("(", r"\(")):
            results.read_run(folder)
        with pytest.raises(UsageError, match=words.replace("(", r"\(")):
            render.load_run(folder)  # what render and view read
    for argv in (["plot", str(folder), "--out", str(tmp_path / "figures")],
                 ["render", str(folder), str(tmp_path / "video.mp4")]):
        code, err = run_cli(*argv)
        assert_one_line(code, err, "trajectory.npz", words)
    assert not (tmp_path / "figures").exists() and not (tmp_path / "video.mp4").exists()


def test_the_consistent_run_folder_still_reads(finished_run) -> None:
    summary, trajectory, _ = results.read_run(finished_run)
    assert trajectory["t"][-1] == summary["t_end"] == pytest.approx(0.5)


@pytest.mark.parametrize("what", ["a file", "missing", "an empty folder", "a folder manifest",
                                  "a missing field file", "a folder for a field",
                                  "a complex field"])
def test_read_stream_raises_only_its_documented_errors(what, tmp_path) -> None:
    """Issue 33: read_stream of a file raised NotADirectoryError; the documented errors are
    FileNotFoundError (nothing there) and ValueError (not a readable stream)."""
    import json

    from mjworm.sim import recording

    sc = scenario.load("example1", ["worm.n=4", "gait.start=[0]", "duration=0.2"])
    stream = tmp_path / "trajectory.stream"
    runner.simulate(sc, "ode", stream_dir=stream)  # the stream is kept beside the result
    if not stream.is_dir():
        pytest.skip("the run assembled and removed its stream")
    manifest = stream / recording.STREAM_MANIFEST
    expected: type[Exception] = ValueError
    if what == "a file":
        stream = tmp_path / "file"
        stream.write_text("not a stream")
    elif what == "missing":
        stream, expected = tmp_path / "nothing", FileNotFoundError
    elif what == "an empty folder":
        stream, expected = tmp_path / "empty", FileNotFoundError
        stream.mkdir()
    elif what == "a folder manifest":
        manifest.unlink()
        manifest.mkdir()
    elif what == "a missing field file":
        (stream / "x.bin").unlink()
    elif what == "a folder for a field":
        (stream / "x.bin").unlink()
        (stream / "x.bin").mkdir()
    elif what == "a complex field":
        data = json.loads(manifest.read_text())
        data["fields"]["x"]["dtype"] = "complex128"
        manifest.write_text(json.dumps(data))
    with pytest.raises(expected) as caught:
        recording.read_stream(stream)
    assert type(caught.value) is expected, repr(caught.value)
