"""Issue 25, "nothing written is lost": every subcommand checks what it writes before the
work, a partial result never replaces an earlier one, and a run interrupted any number of
times (also while it saves) leaves a readable result, quickly."""

from __future__ import annotations

import json
import os
import signal

import numpy as np
import pytest

from mjworm import cli
from mjworm.cli import run as run_command
from mjworm.sim import recording, results
from mjworm.sim import run as runner
from mjworm.viz import plots
from tests.bodies import BODIES
from tests.test_promises import assert_one_line, interrupt_at, run_cli

#: for a test whose promise does not involve the body: the line worm's case alone
LINE_ONLY = pytest.mark.parametrize("body", [BODIES["line"]], ids=["line"])


@pytest.fixture
def finished(body, tmp_path):
    """A finished 1 s run of the body's case, in its folder."""
    out = tmp_path / "run"
    assert run_cli("run", *body.run_args("duration=1"), "--out", str(out))[0] == 0
    return out


def _interrupted(monkeypatch, t_stop: float = 0.3) -> None:
    simulate = runner.simulate

    def interrupted(sc, backend, **kwargs):
        return simulate(sc, backend, **{**kwargs, "progress": interrupt_at(t_stop)})

    monkeypatch.setattr(runner, "simulate", interrupted)


@LINE_ONLY
def test_bench_refuses_to_replace_a_file_without_force(finished, monkeypatch) -> None:
    from mjworm.studies import bench
    monkeypatch.setattr(bench, "measure", lambda **kw: pytest.fail("measured before checking"))
    before = (finished / "summary.json").read_bytes()
    code, err = run_cli("bench", "--quick", "--out", str(finished / "summary.json"))
    assert_one_line(code, err, "--out", "summary.json", "--force")
    assert (finished / "summary.json").read_bytes() == before


@pytest.mark.parametrize("where", ["readonly", "file", "figure_folder"])
def test_plot_checks_where_it_writes(body, finished, tmp_path, monkeypatch, where) -> None:
    if where == "readonly":
        out = tmp_path / "ro"
        out.mkdir()
        out.chmod(0o500)
        if os.access(out, os.W_OK):  # root writes anywhere: the probe is refused instead
            from mjworm.cli import options

            def refused(*args, **kwargs):
                raise PermissionError(13, "Permission denied")

            monkeypatch.setattr(options.tempfile, "NamedTemporaryFile", refused)
    elif where == "file":
        out = tmp_path / "afile"
        out.write_text("x")
    else:
        out = tmp_path / "figs"
        (out / plots.figure_names(body.scenario())[2]).mkdir(parents=True)
    code, err = run_cli("plot", str(finished), "--out", str(out))
    assert_one_line(code, err, "--out", str(out))
    assert not [p for p in tmp_path.rglob("*.png") if p.is_file()]


def test_a_second_partial_result_does_not_replace_the_first(body, finished, monkeypatch
                                                           ) -> None:
    _interrupted(monkeypatch)
    args = ("run", *body.run_args("duration=30"), "--out", str(finished), "--force")
    assert run_cli(*args)[0] == cli.EXIT_INTERRUPTED
    first = (finished / "partial" / "summary.json").read_bytes()
    code, err = run_cli(*args)
    assert_one_line(code, err, "interrupted", str(finished / "partial-2"), exit_code=130)
    assert (finished / "partial" / "summary.json").read_bytes() == first


@pytest.mark.parametrize("previous", [False, True], ids=["fresh", "forced"])
def test_a_second_interrupt_while_saving_leaves_a_readable_result(body, finished, tmp_path,
                                                                  monkeypatch, previous) -> None:
    """Ctrl-C while trajectory.npz is assembled: summary.json and the stream are kept, the
    message names the stream, and plot reads the folder."""
    _interrupted(monkeypatch)
    write = results.write_outputs

    def interrupted_write(result, target):
        os.kill(os.getpid(), signal.SIGINT)  # the second Ctrl-C, during the assembly
        return write(result, target)

    monkeypatch.setattr(results, "write_outputs", interrupted_write)
    out = finished if previous else tmp_path / "fresh"
    before = (finished / "summary.json").read_bytes()
    code, err = run_cli("run", *body.run_args("duration=30"), "--out", str(out), "--force")
    where = out / "partial" if previous else out
    assert_one_line(code, err, "interrupted", str(where / cli.STREAM_NAME), exit_code=130)
    summary = json.loads((where / "summary.json").read_text())
    samples = recording.read_stream(where / cli.STREAM_NAME)
    assert summary["interrupted"] and samples["t"][-1] == summary["t_end"]
    assert (finished / "summary.json").read_bytes() == before
    read_summary, trajectory, _ = results.read_run(where)
    assert np.array_equal(trajectory["x"], samples["x"])
    assert run_cli("plot", str(where))[0] == 0


def test_a_completed_run_interrupted_while_saving_keeps_the_old_result(body, finished,
                                                                      monkeypatch) -> None:
    write = results.write_outputs

    def interrupted_write(result, target):
        os.kill(os.getpid(), signal.SIGTERM)
        return write(result, target)

    monkeypatch.setattr(results, "write_outputs", interrupted_write)
    before = {name: (finished / name).read_bytes() for name in cli.RESULT_FILES}
    code, err = run_cli("run", *body.run_args("duration=0.5"), "--out", str(finished),
                        "--force")
    assert_one_line(code, err, "while saving", str(finished / "partial"), exit_code=130)
    assert {name: (finished / name).read_bytes() for name in cli.RESULT_FILES} == before
    assert results.read_run(finished / "partial")[0]["t_end"] == pytest.approx(0.5)


def test_a_long_interrupted_run_does_not_assemble_its_samples(body, tmp_path, monkeypatch
                                                             ) -> None:
    """Above PROMPT_ASSEMBLY_BYTES the samples stay streamed: nothing is compressed."""
    _interrupted(monkeypatch)
    monkeypatch.setattr(run_command, "PROMPT_ASSEMBLY_BYTES", 0)
    monkeypatch.setattr(results, "write_outputs", lambda *a: pytest.fail("assembled"))
    out = tmp_path / "out"
    code, err = run_cli("run", *body.run_args("duration=30"), "--out", str(out))
    assert_one_line(code, err, "not assembled", str(out / cli.STREAM_NAME), exit_code=130)
    summary, trajectory, _ = results.read_run(out)
    assert summary["interrupted"] and trajectory["t"][-1] == summary["t_end"]
    assert np.all(np.diff(trajectory["t"]) > 0)
    # the stream counts as a result: a new run refuses to replace it without --force
    assert run_cli("run", *body.run_args(), "--out", str(out))[0] == 2


def test_a_result_kept_as_a_stream_is_not_replaced_even_with_force(body, tmp_path,
                                                                   monkeypatch) -> None:
    _interrupted(monkeypatch)
    monkeypatch.setattr(run_command, "PROMPT_ASSEMBLY_BYTES", 0)
    out = tmp_path / "out"
    assert run_cli("run", *body.run_args("duration=30"), "--out", str(out))[0] \
        == cli.EXIT_INTERRUPTED
    before = recording.read_stream(out / cli.STREAM_NAME)["x"].copy()
    code, err = run_cli("run", *body.run_args(), "--out", str(out), "--force")
    assert_one_line(code, err, "--out", str(out / cli.STREAM_NAME), "another --out")
    np.testing.assert_array_equal(recording.read_stream(out / cli.STREAM_NAME)["x"], before)


def test_run_plots_checks_its_figures_before_the_run(body, tmp_path, monkeypatch) -> None:
    out = tmp_path / "out"
    figure = plots.figure_names(body.scenario())[0]
    (out / figure).mkdir(parents=True)
    monkeypatch.setattr(runner, "simulate", lambda *a, **k: pytest.fail("ran first"))
    code, err = run_cli("run", *body.run_args(), "--out", str(out), "--plots")
    assert_one_line(code, err, "--out", figure, "is a folder")


def test_sigterm_ends_a_long_run_at_once_with_its_samples_in_place(body, tmp_path) -> None:
    """A real SIGTERM to a run whose stream is over the assembly bound (set to 0 here): the
    process exits 130 with summary.json beside trajectory.stream/, and names it."""
    import subprocess
    import sys
    import time

    out = tmp_path / "out"
    code = ("import sys; from mjworm.cli import run; run.PROMPT_ASSEMBLY_BYTES = 0; "
            "from mjworm import cli; sys.exit(cli.main(sys.argv[1:]))")
    process = subprocess.Popen(
        [sys.executable, "-c", code, "run", *body.endless_run_args()[0], "--out", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    limit = time.monotonic() + 300  # a guard against a hung child only
    while time.monotonic() < limit and process.poll() is None:
        try:
            if len(recording.read_stream(out / cli.STREAM_NAME)["t"]) >= 600:
                break
        except (FileNotFoundError, ValueError):
            pass
        time.sleep(0.05)
    process.send_signal(signal.SIGTERM)
    _, err = process.communicate(timeout=300)
    assert process.returncode == cli.EXIT_INTERRUPTED, err
    assert "Traceback" not in err and str(out / cli.STREAM_NAME) in err.strip().splitlines()[-1]
    summary, trajectory, _ = results.read_run(out)
    assert summary["interrupted"] and summary["trajectory"] == cli.STREAM_NAME
    assert trajectory["t"][-1] == summary["t_end"] and len(trajectory["t"]) >= 600
    assert np.all(np.diff(trajectory["t"]) > 0)
    assert not (out / "trajectory.npz").exists()


def test_train_checks_its_folder_before_the_learning(tmp_path, monkeypatch) -> None:
    from mjworm.cli import options
    from mjworm.suite import train

    monkeypatch.setattr(train, "train", lambda *a, **k: pytest.fail("learned first"))

    def refused(*args, **kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(options.tempfile, "NamedTemporaryFile", refused)
    code, err = run_cli("train", "gait", "--out", str(tmp_path / "t"), "--timesteps", "10")
    assert_one_line(code, err, "--out", "cannot write there")


def test_an_interrupt_while_drawing_keeps_the_result_and_says_so(body, tmp_path,
                                                                 monkeypatch) -> None:
    def interrupted(result, out):
        os.kill(os.getpid(), signal.SIGTERM)
        return []

    monkeypatch.setattr(plots, "plot_run", interrupted)
    out = tmp_path / "out"
    code, err = run_cli("run", *body.run_args("duration=0.5"), "--out", str(out), "--plots")
    assert_one_line(code, err, "interrupted while drawing", str(out), exit_code=130)
    assert results.read_run(out)[0]["t_end"] == pytest.approx(0.5)


@LINE_ONLY
def test_a_long_trajectory_is_plotted_from_a_subset(finished, tmp_path, monkeypatch) -> None:
    """More than MAX_PLOT_SAMPLES samples: every k-th one and the last are drawn."""
    drawn = []
    original = plots._positions

    def spy(t, trajectory, summary, scenario, title):
        drawn.append(np.array(t))
        return original(t, trajectory, summary, scenario, title)

    monkeypatch.setattr(plots, "_positions", spy)
    monkeypatch.setattr(plots, "MAX_PLOT_SAMPLES", 7)
    summary, trajectory, scenario = results.read_run(finished)
    plots.plot_arrays(trajectory, summary, scenario, tmp_path / "figs")
    t = trajectory["t"]
    assert 7 <= len(drawn[0]) <= 8 and drawn[0][0] == t[0] and drawn[0][-1] == t[-1]
    assert set(drawn[0]) <= set(t)
